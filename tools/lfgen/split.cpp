// lfgen split: a dataset split by camera range into parts for several servers
// (docs/dataset-format.md, "Parts"; docs/operations.md, "Partitioning a dataset over servers").
#include <spdlog/spdlog.h>

#include "cli/cli.h"
#include "common/progress.h"
#include "dataset/dataset.h"
#include "lfgen/commands.h"

namespace lf::lfgen {

namespace po = boost::program_options;
namespace fs = std::filesystem;

int split(int argc, const char* const* argv) {
  return cli::run("lfgen split", [&] {
    po::options_description options(
        "lfgen split DATASET --parts N --output DIR [options]\n\n"
        "Splits a dataset by camera range into N parts, DIR/NAME.part-I-of-N for I = 1..N, each\n"
        "an ordinary dataset directory holding the stored tiles of its cameras (and their depth\n"
        "maps when the dataset has them), copied byte for byte (no re-encoding), and written\n"
        "atomically. Part I holds the cameras with index\n"
        "k*U + j in [floor((I-1)*C/N), floor(I*C/N)) of the C = U*V cameras; when N <= V the\n"
        "bounds are rounded down to whole rows of U cameras. lfserver --partition-map says which\n"
        "servers hold which part.\n\noptions");
    auto add = options.add_options();
    add("help,h", "show this help");
    add("dataset", po::value<std::string>()->required(), "the whole dataset to split");
    add("parts,n", po::value<int>()->required(), "number of parts N (2..C)");
    add("output,o", po::value<std::string>()->required(), "directory to write the parts in");
    add("part", po::value<int>(), "write only part I (1..N)");
    add("force", "replace parts that exist");
    cli::add_quiet_option(options);
    cli::add_log_level_option(options);
    po::positional_options_description positional;
    positional.add("dataset", 1);
    po::variables_map vm;
    if (!cli::parse(argc, argv, options, vm, &positional)) return 0;
    cli::setup_logging(vm);

    const fs::path source = vm["dataset"].as<std::string>();
    const int parts = vm["parts"].as<int>();
    const Dataset whole = Dataset::open(source);
    if (whole.is_part()) {
      throw Error("dataset " + source.string() + " is already a part (cameras " +
                  std::to_string(whole.part().first) + ".." + std::to_string(whole.part().end - 1) +
                  "); split the whole dataset");
    }
    const SlabGeometry& g = whole.geometry();
    const int cameras = g.camera_count();
    if (parts < 2 || parts > cameras) {
      throw cli::UsageError("--parts must be 2.." + std::to_string(cameras) + " (the " +
                            std::to_string(g.cameras_u) + "x" + std::to_string(g.cameras_v) +
                            " cameras)");
    }
    int first = 1, last = parts;
    if (vm.count("part")) {
      first = last = vm["part"].as<int>();
      if (first < 1 || first > parts)
        throw cli::UsageError("--part must be 1.." + std::to_string(parts));
    }
    const fs::path output = vm["output"].as<std::string>();
    std::error_code ec;
    fs::create_directories(output, ec);
    if (ec) throw Error("cannot create " + output.string() + ": " + ec.message());

    const auto part_path = [&](int i) {
      return output /
             (whole.name() + ".part-" + std::to_string(i) + "-of-" + std::to_string(parts));
    };
    // Every existing part refused before any is written, so a refusal writes nothing.
    std::uint64_t total = 0;
    for (int i = first; i <= last; ++i) {
      if (!vm.count("force") && fs::exists(part_path(i)))
        throw Error(part_path(i).string() + " already exists (use --force to replace it)");
      total += static_cast<std::uint64_t>(split_range(g, parts, i).count());
    }
    Progress progress("lfgen split", total, !cli::quiet(vm));
    cli::stop_on_signals();
    for (int i = first; i <= last; ++i) {
      const CameraRange range = split_range(g, parts, i);
      const fs::path part = part_path(i);
      spdlog::info("part {} of {}: cameras {}..{} ({} of {}) -> {}", i, parts, range.first,
                   range.end - 1, range.count(), cameras, part.string());
      write_dataset_part(whole, range, part, vm.count("force") > 0, [&] {
        if (cli::interrupted())
          throw Error("interrupted; part " + part.string() + " was not written");
        progress.advance();
      });
    }
    progress.finish();
    spdlog::info("wrote {} part{} of {} ({}) in {}", last - first + 1, first == last ? "" : "s",
                 whole.name(), describe(whole), output.string());
    return 0;
  });
}

}  // namespace lf::lfgen
