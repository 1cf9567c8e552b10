// lfgen synth: synthetic acquisition (acquire/synth.h) from the command line, with a progress
// line and a clean stop on SIGINT/SIGTERM.
#include <spdlog/spdlog.h>

#include <iostream>

#include "acquire/synth.h"
#include "cli/cli.h"
#include "common/parallel.h"
#include "common/parse.h"
#include "common/progress.h"
#include "lfgen/commands.h"

namespace lf::lfgen {

namespace po = boost::program_options;

int synth(int argc, const char* const* argv) {
  return cli::run("lfgen synth", [&] {
    po::options_description options(
        "lfgen synth [options] --output DIR\n\n"
        "Ray traces the procedural scene into a light field dataset: every camera's image and,\n"
        "unless --no-depth, its exact depth map (the first surface each pixel's centre ray meets;\n"
        "docs/dataset-format.md, \"Depth maps\").\n\noptions");
    auto add = options.add_options();
    add("help,h", "show this help");
    add("output,o", po::value<std::string>()->required(), "dataset directory to create");
    add("force", "replace the output if it exists");
    add("cameras", po::value<std::string>()->default_value("16x16"), "camera grid UxV");
    add("size", po::value<std::string>()->default_value("256"), "image size S or SxT, pixels");
    add("primitives", po::value<int>()->default_value(200),
        "scene complexity: spheres and boxes (1..2000000)");
    add("seed", po::value<std::uint64_t>()->default_value(1), "scene seed");
    add("grid-extent", po::value<double>()->default_value(1.0),
        "camera grid half-width and half-height");
    add("focal-distance", po::value<double>()->default_value(4.0),
        "distance D from camera plane to focal plane");
    add("focal-extent", po::value<double>()->default_value(1.0),
        "focal rectangle half-width and half-height");
    add("encoding", po::value<std::string>()->default_value("jpeg"), "raw or jpeg");
    add("quality", po::value<int>()->default_value(90), "JPEG quality (1..100)");
    add("subsampling", po::value<std::string>()->default_value("420"),
        "JPEG chroma subsampling: 420 or 444");
    add("tile-size", po::value<int>()->default_value(64),
        "store images as independently decodable tiles of this size; 0: whole images");
    add("samples", po::value<int>()->default_value(2),
        "supersampling: samples per pixel along each axis (1..8)");
    add("background", po::value<std::string>()->default_value("0,0,0"),
        "colour of rays outside the slab");
    add("no-depth", "store no depth maps (depth.pack), only the images");
    cli::add_threads_option(options, hardware_threads(), "worker threads");
    cli::add_quiet_option(options);
    cli::add_log_level_option(options);
    po::variables_map vm;
    if (!cli::parse(argc, argv, options, vm)) return 0;
    cli::setup_logging(vm);

    SynthParams params;
    params.cameras = parse_size(vm["cameras"].as<std::string>());
    params.image_size = parse_size(vm["size"].as<std::string>());
    params.primitives = vm["primitives"].as<int>();
    params.seed = vm["seed"].as<std::uint64_t>();
    params.grid_extent = vm["grid-extent"].as<double>();
    params.focal_distance = vm["focal-distance"].as<double>();
    params.focal_extent = vm["focal-extent"].as<double>();
    params.encoding = parse_encoding(vm["encoding"].as<std::string>());
    params.jpeg_quality = vm["quality"].as<int>();
    params.subsampling = parse_chroma_subsampling(vm["subsampling"].as<std::string>());
    params.tile_size = vm["tile-size"].as<int>();
    params.samples_per_axis = vm["samples"].as<int>();
    if (params.samples_per_axis < 1 || params.samples_per_axis > 8)
      throw cli::UsageError("--samples must be in 1..8");
    if (!(params.grid_extent > 0) || !(params.focal_extent > 0))
      throw cli::UsageError("extents must be positive");
    const auto bg = parse_rgb(vm["background"].as<std::string>());
    params.background = {bg[0], bg[1], bg[2]};
    params.depth = vm.count("no-depth") == 0;
    SynthPlan plan = plan_synthetic_dataset(params);
    plan.spec.provenance["created"] = cli::utc_timestamp();
    plan.spec.provenance["command"] = "lfgen " + cli::command_line(argc, argv);

    const SlabGeometry& g = plan.spec.geometry;
    const std::string output = vm["output"].as<std::string>();
    const int threads = cli::threads(vm);
    spdlog::info("building scene: {} primitives, seed {}", plan.scene.primitives, plan.scene.seed);
    spdlog::info("tracing {}x{} cameras at {}x{} px, {} samples per pixel{}, {} threads -> {}",
                 g.cameras_u, g.cameras_v, g.image_width, g.image_height,
                 plan.samples_per_axis * plan.samples_per_axis,
                 plan.spec.depth ? " and exact depth maps" : "", threads, output);
    Progress progress("lfgen synth", static_cast<std::uint64_t>(g.camera_count()), !cli::quiet(vm));
    cli::stop_on_signals();
    write_synthetic_dataset(plan, output, vm.count("force") > 0, threads, &progress,
                            cli::interrupted);
    spdlog::info("wrote {}: {}", output, describe(Dataset::open(output, Verify::kStructure)));
    return 0;
  });
}

}  // namespace lf::lfgen
