// lfgen depth: a dataset's depth maps estimated from its images (acquire/depth_estimate.h) and
// written with them, the stored images copied byte for byte, atomically; with a progress line and
// a clean stop on SIGINT/SIGTERM (docs/dataset-format.md, "Estimated depth").
#include <spdlog/spdlog.h>

#include <chrono>

#include "acquire/depth_estimate.h"
#include "cli/cli.h"
#include "common/error.h"
#include "common/parallel.h"
#include "common/parse.h"
#include "common/progress.h"
#include "dataset/dataset.h"
#include "dataset/decoded.h"
#include "lfgen/commands.h"

namespace lf::lfgen {

namespace po = boost::program_options;
namespace fs = std::filesystem;

namespace {

// "MIN,MAX", two finite disparities.
FocusRange parse_disparity_range(const std::string& text) {
  const std::vector<std::string> parts = parse_list(text);
  if (parts.size() != 2)
    throw cli::UsageError("--disparity-range must be MIN,MAX (pixels per camera step), not '" +
                          text + "'");
  try {
    return {parse_double(parts[0]), parse_double(parts[1])};
  } catch (const Error& e) {
    throw cli::UsageError(std::string("--disparity-range: ") + e.what());
  }
}

// What the manifest's provenance says of the estimate, so that a reader can judge and redo it.
nlohmann::json provenance_of(const DepthEstimateOptions& o, const std::string& command,
                             double seconds, int threads) {
  return {
      {"generator", "lfgen depth"},
      {"created", cli::utc_timestamp()},
      {"command", command},
      {"method",
       "plane sweep in disparity over each camera's grid neighbours, truncated colour "
       "differences, the least of the half-neighbourhoods, window sums, winner takes all with "
       "parabola refinement"},
      {"options",
       {{"disparity_range", {o.range.min_disparity, o.range.max_disparity}},
        {"planes", o.planes},
        {"neighbourhood", o.neighbourhood},
        {"window", o.window},
        {"truncation", o.truncation},
        {"occlusion_aware", o.occlusion_aware},
        {"refine", o.refine}}},
      {"seconds", seconds},
      {"threads", threads},
  };
}

}  // namespace

int depth(int argc, const char* const* argv) {
  return cli::run("lfgen depth", [&] {
    po::options_description options(
        "lfgen depth DATASET [options]\n\n"
        "Estimates every camera's depth map from the dataset's images and writes the dataset\n"
        "with them: to --output, or replacing DATASET in place, atomically either way; the\n"
        "stored images are copied byte for byte. Per camera, a plane sweep in disparity over its\n"
        "grid neighbours in the eight directions at 1, 2, 4, ... steps: truncated colour\n"
        "differences, the least cost of the neighbours left, right, below and above (a point\n"
        "hidden on one side is matched on the other), summed over a window, the best plane\n"
        "refined by a parabola, then a colour-weighted median (docs/dataset-format.md,\n"
        "\"Estimated depth\"). The sweep covers the manifest's focus.depth_range widened by a\n"
        "tenth, or +-2% of the image width without one, and never beyond du/ds (infinitely far).\n"
        "A dataset that has depth maps already is refused unless --force.\n\noptions");
    auto add = options.add_options();
    add("help,h", "show this help");
    add("dataset", po::value<std::string>()->required(), "the dataset to estimate depth for");
    add("output,o", po::value<std::string>(),
        "dataset directory to write (default: replace DATASET in place)");
    add("force", "replace depth maps the dataset has, and an existing --output");
    add("planes", po::value<int>(),
        "candidate disparities over the range, 3..1024 (default: one per 1/8 px, 16..128)");
    add("disparity-range", po::value<std::string>(),
        "MIN,MAX: the disparities swept, pixels per camera step along s (default: from the "
        "manifest's depth range)");
    add("neighbourhood", po::value<int>(),
        "farthest neighbour in grid steps (1, 2, 4, ... up to it), 1..64 (default 4)");
    add("window", po::value<int>(), "cost window radius in pixels, 0..16 (default 2)");
    add("no-refine", "skip the colour-weighted median after the sweep");
    cli::add_threads_option(options, hardware_threads(), "worker threads (cameras at a time)");
    cli::add_quiet_option(options);
    cli::add_log_level_option(options);
    po::positional_options_description positional;
    positional.add("dataset", 1);
    po::variables_map vm;
    if (!cli::parse(argc, argv, options, vm, &positional)) return 0;
    cli::setup_logging(vm);

    const fs::path source_path = vm["dataset"].as<std::string>();
    const Dataset source = Dataset::open(source_path);
    if (source.is_part()) {
      throw Error("dataset " + source_path.string() +
                  " is a part: its cameras' neighbours are in other parts; estimate the whole "
                  "dataset's depth, then split it");
    }
    const bool force = vm.count("force") > 0;
    if (source.has_depth() && !force) {
      throw Error("dataset " + source_path.string() +
                  " already has depth maps (use --force to replace them with estimates)");
    }
    const bool in_place = !vm.count("output");
    const fs::path output = in_place ? source_path : fs::path(vm["output"].as<std::string>());
    if (!in_place && fs::exists(output) && !force)
      throw Error(output.string() + " already exists (use --force to replace it)");

    const SlabGeometry& g = source.geometry();
    DepthEstimateOptions o = default_depth_estimate_options(g, source.spec().focus);
    if (vm.count("disparity-range"))
      o.range = parse_disparity_range(vm["disparity-range"].as<std::string>());
    if (vm.count("planes")) o.planes = vm["planes"].as<int>();
    if (vm.count("neighbourhood")) o.neighbourhood = vm["neighbourhood"].as<int>();
    if (vm.count("window")) o.window = vm["window"].as<int>();
    if (vm.count("no-refine")) o.refine = false;
    try {
      validate(g, o);
    } catch (const Error& e) {
      throw cli::UsageError(e.what());
    }

    const int threads = cli::threads(vm);
    spdlog::info(
        "{}: {}x{} cameras at {}x{} px; sweeping disparities {:.3f}..{:.3f} in {} planes, "
        "neighbours up to {} steps, window {}, {} threads",
        source.name(), g.cameras_u, g.cameras_v, g.image_width, g.image_height,
        o.range.min_disparity, o.range.max_disparity, o.planes, o.neighbourhood, 2 * o.window + 1,
        threads);
    cli::stop_on_signals();
    const DecodedLightField decoded = decode_all(source, threads);
    Progress progress("lfgen depth", static_cast<std::uint64_t>(g.camera_count()), !cli::quiet(vm));
    const auto start = std::chrono::steady_clock::now();
    const std::vector<std::vector<float>> maps =
        estimate_depth_maps(decoded.view(), o, threads, &progress, cli::interrupted);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    progress.finish();

    // The same dataset with depth: its spec and provenance, and a note of the estimate.
    DatasetSpec spec = source.spec();
    spec.depth = true;
    spec.provenance["depth_estimate"] =
        provenance_of(o, "lfgen " + cli::command_line(argc, argv), seconds, threads);
    DatasetWriter writer(output, spec, in_place || force);
    for (int camera = 0; camera < g.camera_count(); ++camera) {
      if (cli::interrupted()) throw Error("interrupted; " + output.string() + " was not written");
      writer.add_stored_image(source, camera);
      writer.add_depth(camera, maps[static_cast<std::size_t>(camera)]);
    }
    writer.commit();
    spdlog::info("wrote {} with estimated depth maps ({:.1f} s)", output.string(), seconds);
    return 0;
  });
}

}  // namespace lf::lfgen
