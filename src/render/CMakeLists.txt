lf_add_library(render
  SOURCES depth_footprint.cpp footprint.cpp frame_cost.cpp geometry.cpp kernel.cpp loops.cpp
          loops_portable.cpp depth_map.cpp focus.cpp reference.cpp render.cpp render_tiles.cpp scheme.cpp simd.cpp
  DEPS lf::common Threads::Threads)
# The kernels' inner loops vectorise at -O3 (GCC's -O2 cost model leaves them scalar).
target_compile_options(lf_render PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O3>)

# The vector loops, on x86-64: one file per instruction set, compiled with that set's flags and
# chosen at run time (loops.h), so the rest of the program runs on any x86-64. No -mfma: with
# -ffp-contract=off the taps' float arithmetic is then the same operations at every level (the
# renderer and the footprint must agree bit for bit). GCC prefers 256-bit vectors for AVX-512
# unless told otherwise, and the taps' loop is faster 512 bits wide.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  target_sources(lf_render PRIVATE loops_avx2.cpp loops_avx512.cpp)
  target_compile_definitions(lf_render PRIVATE LF_RENDER_X86=1)
  set_source_files_properties(loops_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2")
  set_source_files_properties(loops_avx512.cpp PROPERTIES COMPILE_OPTIONS
    "-mavx512f;-mavx512bw;-mavx512vl;-mavx512dq;-mavx512vbmi;-mprefer-vector-width=512")
else()
  target_compile_definitions(lf_render PRIVATE LF_RENDER_X86=0)
endif()
