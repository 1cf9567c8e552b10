lf_add_library(common
  SOURCES crc32.cpp file_io.cpp image_metrics.cpp ini_file.cpp machine.cpp mapped_file.cpp parse.cpp
          process.cpp progress.cpp stats.cpp
  DEPS Threads::Threads
  PRIVATE_DEPS ZLIB::ZLIB)
