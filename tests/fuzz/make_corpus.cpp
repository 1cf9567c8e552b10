// Writes the fuzzing corpus: one valid frame of every message type, and a pipelined sequence.
// Run by hand when the protocol changes: make_fuzz_corpus tests/fuzz/corpus
#include <cstdio>
#include <fstream>
#include <string>

#include "../protocol/sample_messages.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_fuzz_corpus DIR\n");
    return 2;
  }
  using namespace lf::protocol;
  std::vector<std::uint8_t> all;
  std::uint32_t id = 1;
  for (const Message& m : every_message()) {
    const auto frame = encode_frame(id++, m);
    std::ofstream(std::string(argv[1]) + "/" + name_of(type_of(m)), std::ios::binary)
        .write(reinterpret_cast<const char*>(frame.data()),
               static_cast<std::streamsize>(frame.size()));
    all.insert(all.end(), frame.begin(), frame.end());
  }
  std::ofstream(std::string(argv[1]) + "/PIPELINED", std::ios::binary)
      .write(reinterpret_cast<const char*>(all.data()), static_cast<std::streamsize>(all.size()));
  return 0;
}
