lf_add_library(server
  SOURCES connection.cpp handlers.cpp image_cache.cpp loop.cpp server.cpp tcp_session.cpp
  DEPS lf::convert lf::dataset lf::render lf::protocol lf::codec lf::common lf::asio spdlog::spdlog)
