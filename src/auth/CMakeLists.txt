lf_add_library(auth
  SOURCES access_token.cpp
  DEPS lf::common
  PRIVATE_DEPS OpenSSL::Crypto nlohmann_json::nlohmann_json)
