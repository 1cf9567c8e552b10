lf_add_test(tools SOURCES tools_test.cpp DEPS lf::dataset lf::codec)
add_dependencies(test_tools lfgen lfrender)
lf_add_test(cli SOURCES cli_test.cpp DEPS lf::cli)
