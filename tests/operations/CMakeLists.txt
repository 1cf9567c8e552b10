lf_add_test(operations SOURCES operations_test.cpp
  DEPS lf::testing_server lf::protocol lf::common lf::asio spdlog::spdlog)
add_dependencies(test_operations lfserver lfloadgen lfgen lfrender lfmodel lfbench lfrelay viewer_files)
