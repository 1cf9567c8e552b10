// lfgen: builds light field datasets.
#include "cli/cli.h"
#include "lfgen/commands.h"

namespace {

constexpr const char* kUsage =
    R"(usage: lfgen <command> [options]

Builds light field datasets (docs/dataset-format.md).

commands:
  synth     ray trace a procedural scene into a dataset (with a ground truth for any view)
  import    build a dataset from a folder of real camera images on a grid
  split     split a dataset by camera range into parts for several servers
  depth     estimate a dataset's depth maps from its images and store them with it

Run 'lfgen <command> --help' for a command's options.
)";

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::pair<std::string, lf::cli::Subcommand>> commands = {
      {"synth", lf::lfgen::synth},
      {"import", lf::lfgen::import},
      {"split", lf::lfgen::split},
      {"depth", lf::lfgen::depth}};
  return lf::cli::run_subcommands("lfgen", kUsage, argc, argv, commands);
}
