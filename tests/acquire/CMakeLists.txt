lf_add_test(acquire SOURCES depth_estimate_test.cpp file_pattern_test.cpp grid_fit_test.cpp import_test.cpp numbered_import_test.cpp
  synth_test.cpp
  DEPS lf::acquire)
