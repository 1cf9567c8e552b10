// lfmodel: the cost model (src/model/cost_model.h) as a tool.
//   calibrate  measures the parameters on this machine and link, against a running lfserver
//   predict    prints what-if tables like the thesis's Tables 5.10-5.13
//   compare    puts a load-generator run (frames.csv) beside the model's prediction
//   report     turns a performance study's runs into docs/results.md's tables and plots
#include <cstring>
#include <iostream>

#include "cli/cli.h"
#include "lfmodel/lfmodel.h"

int main(int argc, char** argv) {
  static constexpr const char* kUsage =
      "usage: lfmodel <command> [options]\n\n"
      "The cost model of the three transmission models (docs/results.md).\n\n"
      "commands:\n"
      "  calibrate   measure the parameters against a running lfserver\n"
      "  predict     what-if tables per model, resolution, bandwidth and client count\n"
      "  compare     model against a load-generator run (frames.csv)\n"
      "  report      a performance study's tables and plots (scripts/study)\n\n"
      "Run 'lfmodel <command> --help' for a command's options.\n";
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    std::cout << kUsage;
    return argc < 2 ? lf::cli::kExitUsage : 0;
  }
  const std::string command = argv[1];
  if (command == "calibrate")
    return lf::cli::run("lfmodel calibrate",
                        [&] { return lf::lfmodel::calibrate(argc - 1, argv + 1); });
  if (command == "predict")
    return lf::cli::run("lfmodel predict",
                        [&] { return lf::lfmodel::predict(argc - 1, argv + 1); });
  if (command == "compare")
    return lf::cli::run("lfmodel compare",
                        [&] { return lf::lfmodel::compare(argc - 1, argv + 1); });
  if (command == "report")
    return lf::cli::run("lfmodel report", [&] { return lf::lfmodel::report(argc - 1, argv + 1); });
  std::cerr << "lfmodel: unknown command '" << command << "' (see lfmodel --help)\n";
  return lf::cli::kExitUsage;
}
