lf_add_library(dataset
  SOURCES dataset.cpp dataset_writer.cpp decoded.cpp manifest.cpp pack_file.cpp
  DEPS lf::render lf::codec lf::common nlohmann_json::nlohmann_json)
