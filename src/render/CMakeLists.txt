lf_add_library(render
  SOURCES footprint.cpp frame_cost.cpp geometry.cpp kernel.cpp reference.cpp render.cpp render_tiles.cpp scheme.cpp
  DEPS lf::common Threads::Threads)
# The kernels' inner loops vectorise at -O3 (GCC's -O2 cost model leaves them scalar).
target_compile_options(lf_render PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O3>)
