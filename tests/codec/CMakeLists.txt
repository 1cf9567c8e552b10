lf_add_test(codec SOURCES codec_test.cpp DEPS lf::codec)
