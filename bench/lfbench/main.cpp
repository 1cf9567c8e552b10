// lfbench: measures the system and writes what it measured as tables (CSV) and plots.
#include "cli/cli.h"
#include "lfbench/commands.h"

namespace {

constexpr const char* kUsage = R"(usage: lfbench <command> [options]

Measures lightfield-serve and writes the figures as CSV tables and plots (docs/results.md).

commands:
  render    renderer speed and accuracy: run time against error per scheme and size, real-data
            leave-out error, JPEG settings, scene complexity
  server    the server on loopback: on-demand tile fetches against nginx serving the same files
            to wrk, remote renders per second and per core, CPU time per request
  floor-server
            the least server lfbench server's fetch load can run against (it starts it itself)

Run 'lfbench <command> --help' for a command's options.
)";

}  // namespace

int main(int argc, char** argv) {
  return lf::cli::run_subcommands("lfbench", kUsage, argc, argv,
                                  {{"render", lf::lfbench::render},
                                   {"server", lf::lfbench::server},
                                   {"floor-server", lf::lfbench::floor_server}});
}
