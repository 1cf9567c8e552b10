lf_add_library(cli
  SOURCES cli/cli.cpp
  DEPS lf::common Boost::headers Boost::program_options spdlog::spdlog)
target_include_directories(lf_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

lf_add_program(lfgen SOURCES lfgen/main.cpp lfgen/synth.cpp lfgen/import.cpp lfgen/split.cpp
  lfgen/depth.cpp
  DEPS lf::cli lf::acquire)
lf_add_program(lfrender SOURCES lfrender/main.cpp
  DEPS lf::cli lf::dataset lf::scene lf::codec)
lf_add_program(lfserver SOURCES lfserver/main.cpp
  DEPS lf::cli lf::server lf::auth)
lf_add_program(lfmodel SOURCES lfmodel/main.cpp lfmodel/calibrate.cpp lfmodel/compare.cpp lfmodel/parameters.cpp lfmodel/predict.cpp lfmodel/report.cpp
  DEPS lf::cli lf::client lf::model nlohmann_json::nlohmann_json)
lf_add_program(lfrelay SOURCES lfrelay/main.cpp
  DEPS lf::cli lf::common lf::asio)
