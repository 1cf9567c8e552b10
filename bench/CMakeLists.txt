# Benchmarks: lfbench and the small library of its arithmetic and tables that the tests cover.
add_library(lf_bench STATIC lfbench/metrics.cpp lfbench/syscalls.cpp lfbench/table.cpp lfbench/web_baseline.cpp)
add_library(lf::bench ALIAS lf_bench)
target_include_directories(lf_bench PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lf_bench PUBLIC lf::render lf::common PRIVATE lf::warnings)

lf_add_program(lfbench
  SOURCES lfbench/main.cpp lfbench/render_command.cpp lfbench/bench_inputs.cpp lfbench/runtime_table.cpp
          lfbench/real_data_table.cpp lfbench/focus_table.cpp lfbench/jpeg_table.cpp lfbench/complexity_table.cpp lfbench/plot.cpp
          lfbench/server_command.cpp lfbench/servers.cpp lfbench/load.cpp lfbench/fetch_load.cpp lfbench/render_load.cpp lfbench/transport_load.cpp
          lfbench/frame_table.cpp lfbench/floor_server.cpp lfbench/depth_table.cpp
  DEPS lf::bench lf::cli lf::acquire lf::codec lf::client)
# The frame table times libjpeg's entropy coder alone, through libjpeg's own API (jpeglib.h).
find_package(JPEG REQUIRED)
target_link_libraries(lfbench PRIVATE JPEG::JPEG)
# The fetch table's floor server waits with io_uring too where liburing is (install-deps --bench).
find_package(PkgConfig QUIET)
if(PKG_CONFIG_FOUND)
  pkg_check_modules(LIBURING QUIET IMPORTED_TARGET liburing)
endif()
if(LIBURING_FOUND)
  target_compile_definitions(lfbench PRIVATE LF_HAVE_LIBURING)
  target_link_libraries(lfbench PRIVATE PkgConfig::LIBURING)
endif()
