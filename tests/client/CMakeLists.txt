lf_add_test(client SOURCES http_tiles_test.cpp path_test.cpp predict_test.cpp tile_cache_test.cpp models_test.cpp loadgen_test.cpp tls_test.cpp
  DEPS lf::testing_server lf::client lf::auth lf::dataset lf::render)
add_dependencies(test_client lfserver lfloadgen)
