lf_add_test(protocol SOURCES protocol_test.cpp frame_reader_test.cpp documented_frames_test.cpp DEPS lf::protocol)
target_compile_definitions(test_protocol PRIVATE LF_FUZZ_CORPUS="${PROJECT_SOURCE_DIR}/tests/fuzz/corpus")
