lf_add_library(cli
  SOURCES cli/cli.cpp
  DEPS lf::common Boost::program_options spdlog::spdlog)
target_include_directories(lf_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

lf_add_program(lfgen SOURCES lfgen/main.cpp lfgen/synth.cpp lfgen/import.cpp
  DEPS lf::cli lf::acquire)
lf_add_program(lfrender SOURCES lfrender/main.cpp
  DEPS lf::cli lf::dataset lf::scene lf::codec)
