lf_add_library(dataset
  SOURCES dataset.cpp dataset_writer.cpp decoded.cpp depth_tile.cpp manifest.cpp pack_file.cpp
  DEPS lf::render lf::codec lf::common nlohmann_json::nlohmann_json
  PRIVATE_DEPS ZLIB::ZLIB)
