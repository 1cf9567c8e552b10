// lfgen synth: synthetic acquisition. Every camera image is ray traced from the procedural
// scene, on all cores, and written to a new dataset atomically.
#include <spdlog/spdlog.h>

#include <csignal>
#include <iostream>

#include "cli/cli.h"
#include "common/parallel.h"
#include "common/parse.h"
#include "common/progress.h"
#include "dataset/dataset.h"
#include "lfgen/commands.h"
#include "scene/acquire.h"
#include "scene/scene_json.h"

namespace lf::lfgen {

namespace po = boost::program_options;

namespace {

// SIGINT and SIGTERM stop the workers; the writer's destructor then removes the staging
// directory, so an interrupted run leaves nothing behind.
volatile std::sig_atomic_t g_interrupted = 0;
extern "C" void on_signal(int) { g_interrupted = 1; }

}  // namespace

int synth(int argc, const char* const* argv) {
  return cli::run("lfgen synth", [&] {
    po::options_description options("lfgen synth [options] --output DIR\n\n"
                                    "Ray traces the procedural scene into a light field dataset.\n\noptions");
    options.add_options()
        ("help,h", "show this help")
        ("output,o", po::value<std::string>()->required(), "dataset directory to create")
        ("force", "replace the output if it exists")
        ("cameras", po::value<std::string>()->default_value("16x16"), "camera grid UxV")
        ("size", po::value<std::string>()->default_value("256"), "image size S or SxT, pixels")
        ("primitives", po::value<int>()->default_value(200), "scene complexity: spheres and boxes (1..2000000)")
        ("seed", po::value<std::uint64_t>()->default_value(1), "scene seed")
        ("grid-extent", po::value<double>()->default_value(1.0), "camera grid half-width and half-height")
        ("focal-distance", po::value<double>()->default_value(4.0), "distance D from camera plane to focal plane")
        ("focal-extent", po::value<double>()->default_value(1.0), "focal rectangle half-width and half-height")
        ("encoding", po::value<std::string>()->default_value("jpeg"), "raw or jpeg")
        ("quality", po::value<int>()->default_value(90), "JPEG quality (1..100)")
        ("subsampling", po::value<std::string>()->default_value("420"), "JPEG chroma subsampling: 420 or 444")
        ("tile-size", po::value<int>()->default_value(64), "store images as independently decodable tiles of this size; 0: whole images")
        ("samples", po::value<int>()->default_value(2), "supersampling: samples per pixel along each axis (1..8)")
        ("background", po::value<std::string>()->default_value("0,0,0"), "colour of rays outside the slab")
        ("threads", po::value<int>()->default_value(hardware_threads()), "worker threads")
        ("quiet,q", "no progress line")
        ("log-level", po::value<std::string>()->default_value("info"), "trace, debug, info, warn, error, off");
    po::variables_map vm;
    if (!cli::parse(argc, argv, options, vm)) return 0;
    cli::setup_logging(vm["log-level"].as<std::string>());

    const Size2 cameras = parse_size(vm["cameras"].as<std::string>());
    const Size2 size = parse_size(vm["size"].as<std::string>());
    const double grid_extent = vm["grid-extent"].as<double>();
    const double focal_extent = vm["focal-extent"].as<double>();
    const int samples = vm["samples"].as<int>();
    if (samples < 1 || samples > 8) throw cli::UsageError("--samples must be in 1..8");
    if (!(grid_extent > 0) || !(focal_extent > 0)) throw cli::UsageError("extents must be positive");

    DatasetSpec spec;
    SlabGeometry& g = spec.geometry;
    g.cameras_u = cameras.width;
    g.cameras_v = cameras.height;
    g.camera_spacing_u = 2 * grid_extent / (cameras.width - 1);
    g.camera_spacing_v = 2 * grid_extent / (cameras.height - 1);
    g.focal_distance = vm["focal-distance"].as<double>();
    g.image_width = size.width;
    g.image_height = size.height;
    g.pixel_pitch_s = 2 * focal_extent / size.width;
    g.pixel_pitch_t = 2 * focal_extent / size.height;
    spec.encoding = parse_encoding(vm["encoding"].as<std::string>());
    spec.jpeg_quality = vm["quality"].as<int>();
    spec.subsampling = parse_chroma_subsampling(vm["subsampling"].as<std::string>());
    spec.tile_size = vm["tile-size"].as<int>();
    const auto bg = parse_rgb(vm["background"].as<std::string>());
    spec.background = {bg[0], bg[1], bg[2]};
    validate(spec);

    SceneSpec scene_spec;
    scene_spec.seed = vm["seed"].as<std::uint64_t>();
    scene_spec.primitives = vm["primitives"].as<int>();
    scene_spec.focal_distance = g.focal_distance;
    scene_spec.extent = focal_extent;
    scene_spec.depth = std::min(0.4 * focal_extent, 0.5 * g.focal_distance);
    spec.provenance = {{"generator", "lfgen synth"},
                       {"created", cli::utc_timestamp()},
                       {"command", cli::command_line(argc, argv)},
                       {"scene", to_json(scene_spec)},
                       {"samples_per_axis", samples}};

    const std::string output = vm["output"].as<std::string>();
    const int threads = std::max(1, vm["threads"].as<int>());
    spdlog::info("building scene: {} primitives, seed {}", scene_spec.primitives, scene_spec.seed);
    const Scene scene(scene_spec);
    spdlog::info("tracing {}x{} cameras at {}x{} px, {} samples per pixel, {} threads -> {}", g.cameras_u,
                 g.cameras_v, g.image_width, g.image_height, samples * samples, threads, output);

    DatasetWriter writer(output, spec, vm.count("force") > 0);
    Progress progress("lfgen synth", static_cast<std::uint64_t>(g.camera_count()), vm.count("quiet") == 0);
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    parallel_for(g.camera_count(), threads, [&](int camera) {
      if (g_interrupted) throw Error("interrupted; no dataset was written");
      const int j = camera % g.cameras_u, k = camera / g.cameras_u;
      writer.add_image(camera, acquire_camera_image(scene, g, j, k, samples));
      progress.advance();
    });
    progress.finish();
    writer.commit();
    spdlog::info("wrote {}", output);
    return 0;
  });
}

}  // namespace lf::lfgen
