lf_add_test(bench SOURCES metrics_test.cpp syscalls_test.cpp table_test.cpp web_baseline_test.cpp lfbench_test.cpp
  DEPS lf::bench lf::codec)
add_dependencies(test_bench lfbench lfserver)
