lf_add_test(server SOURCES access_test.cpp server_test.cpp robustness_test.cpp limits_test.cpp http_test.cpp tile_store_test.cpp partition_test.cpp room_test.cpp
  DEPS lf::testing_server lf::auth lf::server lf::asio lf::convert lf::protocol lf::dataset lf::render lf::codec)
add_dependencies(test_server lfserver)
