lf_add_library(render
  SOURCES footprint.cpp geometry.cpp kernel.cpp reference.cpp render.cpp scheme.cpp
  DEPS lf::common Threads::Threads)
