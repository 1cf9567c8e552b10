lf_add_library(codec
  SOURCES depth_tile.cpp jpeg.cpp png.cpp image_file.cpp pfm.cpp
  DEPS lf::common
  PRIVATE_DEPS PkgConfig::TURBOJPEG PNG::PNG ZLIB::ZLIB)
