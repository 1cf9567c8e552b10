lf_add_library(acquire
  SOURCES depth_error.cpp depth_estimate.cpp file_pattern.cpp grid_fit.cpp hci.cpp import.cpp synth.cpp
  DEPS lf::dataset lf::scene lf::codec lf::common)
# The plane sweep's inner loops vectorise at -O3 (GCC's -O2 cost model leaves them scalar).
set_source_files_properties(depth_estimate.cpp PROPERTIES COMPILE_OPTIONS
  $<$<NOT:$<CONFIG:Debug>>:-O3>)
