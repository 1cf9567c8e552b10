lf_add_test(tools SOURCES tools_test.cpp DEPS lf::dataset lf::codec)
add_dependencies(test_tools lfgen lfrender)
lf_add_test(cli SOURCES cli_test.cpp DEPS lf::cli)
# lfgen depth's test, once lfgen has the command (tools/CMakeLists.txt).
get_target_property(LF_LFGEN_DEFINITIONS lfgen COMPILE_DEFINITIONS)
if("LF_LFGEN_DEPTH=1" IN_LIST LF_LFGEN_DEFINITIONS)
  lf_add_test(lfgen_depth SOURCES lfgen_depth_test.cpp DEPS lf::dataset)
  add_dependencies(test_lfgen_depth lfgen)
endif()
