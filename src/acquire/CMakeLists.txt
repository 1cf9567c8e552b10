lf_add_library(acquire
  SOURCES file_pattern.cpp grid_fit.cpp hci.cpp import.cpp synth.cpp
  DEPS lf::dataset lf::scene lf::codec lf::common)
