// lfbench: measures the system and writes what it measured as tables (CSV) and plots.
#include <cstring>
#include <iostream>
#include <string>

#include "cli/cli.h"
#include "lfbench/commands.h"

namespace {

constexpr const char* kUsage = R"(usage: lfbench <command> [options]

Measures lightfield-serve and writes the figures as CSV tables and plots (docs/results.md).

commands:
  render    renderer speed and accuracy: run time against error per scheme and size, real-data
            leave-out error, JPEG settings, scene complexity

Run 'lfbench <command> --help' for a command's options.
)";

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    std::cout << kUsage;
    return argc < 2 ? lf::cli::kExitUsage : 0;
  }
  const std::string command = argv[1];
  if (command == "render") return lf::lfbench::render(argc - 1, argv + 1);
  std::cerr << "lfbench: unknown command '" << command << "' (see lfbench --help)\n";
  return lf::cli::kExitUsage;
}
