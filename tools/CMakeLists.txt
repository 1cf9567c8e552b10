lf_add_library(cli
  SOURCES cli/cli.cpp
  DEPS lf::common Boost::headers Boost::program_options spdlog::spdlog)
target_include_directories(lf_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

lf_add_program(lfgen SOURCES lfgen/main.cpp lfgen/synth.cpp lfgen/import.cpp lfgen/split.cpp
  DEPS lf::cli lf::acquire)
# lfgen depth writes depth maps into datasets (DatasetWriter::add_depth, from the depth-store
# branch): left out of lfgen until that API is merged. Delete this test once it is.
file(READ ${PROJECT_SOURCE_DIR}/src/dataset/dataset.h LF_DATASET_HEADER)
if(LF_DATASET_HEADER MATCHES "add_depth")
  target_sources(lfgen PRIVATE lfgen/depth.cpp)
  target_compile_definitions(lfgen PRIVATE LF_LFGEN_DEPTH=1)
else()
  message(STATUS "lfgen depth left out: src/dataset/dataset.h has no DatasetWriter::add_depth yet")
endif()
lf_add_program(lfrender SOURCES lfrender/main.cpp
  DEPS lf::cli lf::dataset lf::scene lf::codec)
lf_add_program(lfserver SOURCES lfserver/main.cpp
  DEPS lf::cli lf::server lf::auth)
lf_add_program(lfmodel SOURCES lfmodel/main.cpp lfmodel/calibrate.cpp lfmodel/compare.cpp lfmodel/parameters.cpp lfmodel/predict.cpp lfmodel/report.cpp
  DEPS lf::cli lf::client lf::model nlohmann_json::nlohmann_json)
lf_add_program(lfrelay SOURCES lfrelay/main.cpp
  DEPS lf::cli lf::common lf::asio)
