lf_add_library(protocol
  SOURCES frame_reader.cpp messages.cpp
  DEPS lf::common)
