lf_add_test(common
  SOURCES crc32_test.cpp file_io_test.cpp image_metrics_test.cpp ini_file_test.cpp machine_test.cpp
          parse_test.cpp process_test.cpp stats_test.cpp histogram_test.cpp
  DEPS lf::common)
