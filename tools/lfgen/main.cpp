// lfgen: builds light field datasets.
#include <cstring>
#include <iostream>
#include <string>

#include "cli/cli.h"
#include "lfgen/commands.h"

namespace {

constexpr const char* kUsage = R"(usage: lfgen <command> [options]

Builds light field datasets (docs/dataset-format.md).

commands:
  synth     ray trace a procedural scene into a dataset (with a ground truth for any view)
  import    build a dataset from a folder of real camera images on a grid

Run 'lfgen <command> --help' for a command's options.
)";

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    std::cout << kUsage;
    return argc < 2 ? lf::cli::kExitUsage : 0;
  }
  const std::string command = argv[1];
  if (command == "synth") return lf::lfgen::synth(argc - 1, argv + 1);
  if (command == "import") return lf::lfgen::import(argc - 1, argv + 1);
  std::cerr << "lfgen: unknown command '" << command << "' (see lfgen --help)\n";
  return lf::cli::kExitUsage;
}
