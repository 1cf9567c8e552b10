lf_add_test(auth SOURCES access_token_test.cpp DEPS lf::auth OpenSSL::Crypto)
