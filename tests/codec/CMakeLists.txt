lf_add_test(codec SOURCES codec_test.cpp pfm_test.cpp DEPS lf::codec)
