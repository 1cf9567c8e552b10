lf_add_library(protocol
  SOURCES messages.cpp
  DEPS lf::common)
