# The corpus writer, built with everything else; the fuzzer itself only with clang and
# LF_FUZZ=ON (scripts/test builds it in build-fuzz and runs it for a bounded time).
add_executable(make_fuzz_corpus make_corpus.cpp)
target_link_libraries(make_fuzz_corpus PRIVATE lf::protocol lf::warnings)

if(LF_FUZZ)
  add_executable(protocol_fuzzer protocol_fuzzer.cpp)
  target_link_libraries(protocol_fuzzer PRIVATE lf::protocol)
  target_link_options(protocol_fuzzer PRIVATE -fsanitize=fuzzer)
endif()
