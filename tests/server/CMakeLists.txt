lf_add_test(server SOURCES harness.cpp server_test.cpp robustness_test.cpp
  DEPS lf::protocol lf::dataset lf::render lf::codec)
add_dependencies(test_server lfserver)
