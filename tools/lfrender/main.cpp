// lfrender: renders one novel view of a dataset to an image file, optionally with the
// ray-traced ground truth of the same view and an error heat map between the two. A view may be
// that of one of the dataset's own cameras (--camera), to score a capture against its own
// photographs.
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <optional>

#include "cli/cli.h"
#include "codec/image_file.h"
#include "common/image_metrics.h"
#include "common/parallel.h"
#include "common/parse.h"
#include "dataset/dataset.h"
#include "dataset/decoded.h"
#include "render/focus.h"
#include "render/footprint.h"
#include "render/render.h"
#include "scene/acquire.h"
#include "scene/scene_json.h"

namespace po = boost::program_options;

namespace lf {
namespace {

struct CameraIndex {
  int j = 0, k = 0;
};

// "j,k", each within the dataset's camera grid.
CameraIndex parse_camera(const std::string& text, const SlabGeometry& g) {
  const std::vector<std::string> parts = parse_list(text);
  if (parts.size() != 2) throw cli::UsageError("--camera takes j,k, not '" + text + "'");
  const auto in_range = [&](const std::string& part, int count, const char* axis) {
    try {
      return static_cast<int>(parse_int(part, 0, count - 1));
    } catch (const Error& e) {
      throw Error("--camera " + text + ": " + axis + " must be in 0.." + std::to_string(count - 1) +
                  " (the dataset has " + std::to_string(g.cameras_u) + "x" +
                  std::to_string(g.cameras_v) + " cameras): " + e.what());
    }
  };
  return {in_range(parts[0], g.cameras_u, "j"), in_range(parts[1], g.cameras_v, "k")};
}

double elapsed_ms(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since)
      .count();
}

int lfrender_main(int argc, const char* const* argv) {
  po::options_description options(
      "lfrender --dataset DIR [options]\n\n"
      "Renders a novel view of a light field to PNG or JPEG. The viewpoint is the thesis's\n"
      "(Vx,Vy,Vz) by default (docs/geometry.md), a world-space eye with --eye, or the view a\n"
      "camera of the dataset recorded with --camera j,k (camera (0,0) is the bottom left one;\n"
      "the image is then compared with that camera's stored image).\n\noptions");
  auto add = options.add_options();
  add("help,h", "show this help");
  add("dataset,d", po::value<std::string>()->required(), "dataset directory");
  add("output,o", po::value<std::string>()->default_value("view.png"),
      "output image (.png or .jpg)");
  add("scheme,s", po::value<std::string>()->default_value("uv-bilinear"),
      "nearest, uv-bilinear, st-bilinear, quadrilinear, depth-corrected (or a-e); "
      "depth-corrected needs the dataset's depth maps (lfgen depth)");
  add("size", po::value<std::string>(), "output size W or WxH (default: the dataset's image size)");
  add("view", po::value<std::string>()->default_value("0,0,4"), "thesis-style viewpoint Vx,Vy,Vz");
  add("eye", po::value<std::string>(), "eye position x,y,z in scene units (overrides --view)");
  add("camera", po::value<std::string>(),
      "render the view camera j,k recorded (its position, field of view and size)");
  add("look-at", po::value<std::string>(), "look-at point x,y,z (default: the focal-plane centre)");
  add("up", po::value<std::string>()->default_value("0,1,0"), "up vector");
  add("fov", po::value<double>(),
      "vertical field of view, degrees (default: the focal rectangle fills the view)");
  add("focus", po::value<std::string>()->default_value("plane"),
      "focal plane: plane (the dataset's own), recommended (the one its manifest gives), auto "
      "(where the cameras agree best, chosen for this view), depth=F (the plane z = -F, scene "
      "units; inf for parallel rays) or disparity=D (pixels a point on it moves between "
      "neighbouring cameras)");
  add("reference", "use the double-precision reference renderer");
  add("ground-truth", po::value<std::string>(),
      "also ray trace the same view into this file (synthetic datasets)");
  add("diff", po::value<std::string>(),
      "write an error heat map against the ground truth, and print PSNR");
  add("samples", po::value<int>(),
      "ground truth samples per pixel per axis (default: the dataset's)");
  add("quality", po::value<int>()->default_value(95), "JPEG quality of .jpg outputs");
  cli::add_threads_option(options, 1, "render threads");
  cli::add_log_level_option(options);
  po::variables_map vm;
  if (!cli::parse(argc, argv, options, vm)) return 0;
  cli::setup_logging(vm);

  const Dataset dataset = Dataset::open(vm["dataset"].as<std::string>());
  const SlabGeometry& g = dataset.geometry();
  const Scheme scheme = parse_scheme(vm["scheme"].as<std::string>());
  if (needs_depth(scheme) && !dataset.has_depth()) {
    throw Error("dataset " + dataset.name() + " has no depth maps, which the " + to_string(scheme) +
                " scheme needs (lfgen depth " + dataset.path().string() + " estimates them)");
  }
  FocusSpec focus;
  try {
    focus = parse_focus(vm["focus"].as<std::string>());
  } catch (const Error& e) {
    throw cli::UsageError(std::string("--focus: ") + e.what());
  }
  Size2 size{g.image_width, g.image_height};
  if (vm.count("size")) size = parse_size(vm["size"].as<std::string>());
  std::optional<CameraIndex> camera;
  Vec3 eye;
  Viewer viewer;
  if (vm.count("camera")) {
    // A camera's view has its own position, window and size: a second description of any of them
    // could only contradict it.
    for (const char* flag : {"eye", "look-at", "fov", "size"}) {
      if (vm.count(flag))
        throw cli::UsageError(std::string("--") + flag + " does not go with --camera");
    }
    for (const char* flag : {"view", "up"}) {
      if (!vm[flag].defaulted())
        throw cli::UsageError(std::string("--") + flag + " does not go with --camera");
    }
    camera = parse_camera(vm["camera"].as<std::string>(), g);
    eye = g.camera_position(camera->j, camera->k);
    viewer = camera_viewer(g, eye);
    size = {viewer.width, viewer.height};
  } else {
    if (vm.count("eye")) {
      eye = parse_vec3(vm["eye"].as<std::string>());
    } else {
      const Vec3 v = parse_vec3(vm["view"].as<std::string>());
      eye = eye_from_thesis_viewpoint(g, v.x, v.y, v.z);
    }
    viewer = default_viewer(g, eye, size.width, size.height);
    if (vm.count("look-at")) viewer.look_at = parse_vec3(vm["look-at"].as<std::string>());
    viewer.up = parse_vec3(vm["up"].as<std::string>());
    viewer.fov_y_degrees = vm.count("fov") ? vm["fov"].as<double>() : fitting_fov_degrees(g, eye);
  }
  validate(g, viewer);

  RenderOptions render_options;
  render_options.scheme = scheme;
  render_options.background = dataset.spec().background;
  render_options.threads = cli::threads(vm);

  const auto load_start = std::chrono::steady_clock::now();
  const DecodedLightField light_field = decode_all(dataset, hardware_threads());
  spdlog::info("loaded {} ({}) in {:.1f} ms", dataset.name(), describe(dataset),
               elapsed_ms(load_start));

  if (focus.kind == FocusSpec::Kind::kAuto) {
    const auto focus_start = std::chrono::steady_clock::now();
    const FocusResult chosen =
        auto_focus(light_field.view(), viewer, {.range = focus_range(g, dataset.spec().focus)});
    viewer.focal_disparity = chosen.disparity;
    spdlog::info("auto-focus: {} pixels sampled in {:.3f} ms", chosen.pixels,
                 elapsed_ms(focus_start));
  } else {
    viewer.focal_disparity = focal_disparity_of(focus, g, dataset.spec().recommended_focal_depth());
  }
  validate(g, viewer);
  if (focus.kind != FocusSpec::Kind::kSlabPlane) {
    spdlog::info("focal plane: disparity {:.4g} pixels per camera step, depth {:.6g}",
                 viewer.focal_disparity, focal_depth_from_disparity(g, viewer.focal_disparity));
  }

  // What an on-demand client would fetch for this view: the depth-corrected scheme's tiles (of
  // the images and of the depth maps alike) are those any maps within the dataset's disparity
  // range could make it read.
  Footprint footprint;
  if (needs_depth(scheme)) {
    compute_depth_footprint(g, viewer, dataset.depth_disparity_range(),
                            dataset.tile_grid().tile_size(), footprint);
  } else {
    compute_footprint(g, viewer, scheme, dataset.tile_grid().tile_size(), footprint);
  }
  Image frame;
  const auto render_start = std::chrono::steady_clock::now();
  if (vm.count("reference")) {
    render_reference(light_field.view(), viewer, render_options, frame);
  } else {
    render(light_field.view(), viewer, render_options, frame);
  }
  const double render_ms = elapsed_ms(render_start);
  const Vec3 tv = thesis_viewpoint_from_eye(g, eye);
  spdlog::info(
      "rendered {}x{} {} at eye ({:.4g}, {:.4g}, {:.4g}) = view ({:.4g}, {:.4g}, {:.4g}) in {:.2f} "
      "ms{}",
      size.width, size.height, to_string(scheme), eye.x, eye.y, eye.z, tv.x, tv.y, tv.z, render_ms,
      vm.count("reference") ? " (reference)" : "");
  spdlog::info("footprint: {} of {} images, {} of {} tiles{}", footprint.image_count(),
               g.camera_count(), footprint.tile_count(),
               g.camera_count() * footprint.grid().count(),
               needs_depth(scheme) ? " (and as many depth tiles)" : "");
  const int quality = vm["quality"].as<int>();
  write_image_file(vm["output"].as<std::string>(), frame, quality);
  if (camera) {
    // At a camera's own centre every scheme should give back its stored image: anything else is
    // the renderer's error, not the light field's.
    const Image& stored =
        light_field.images[static_cast<std::size_t>(g.camera_index(camera->j, camera->k))];
    const ImageError error = compare_images(frame, stored);
    spdlog::info(
        "against camera ({}, {})'s stored image: PSNR {:.2f} dB, max error {}, mean error "
        "{:.2f}",
        camera->j, camera->k, error.psnr_db, error.max_abs, error.mean_abs);
  }
  // One machine-readable line on stdout; the log above is for people.
  std::string result = "scheme=" + to_string(scheme) + " size=" + std::to_string(size.width) + "x" +
                       std::to_string(size.height) +
                       " render_ms=" + fmt::format("{:.3f}", render_ms) +
                       " images=" + std::to_string(footprint.image_count()) +
                       " tiles=" + std::to_string(footprint.tile_count());
  if (camera) result += " camera=" + std::to_string(camera->j) + "," + std::to_string(camera->k);
  result += fmt::format(" focal_disparity={:.6g}", viewer.focal_disparity);

  if (vm.count("ground-truth") || vm.count("diff")) {
    const auto source = synthetic_source(dataset.spec().provenance);
    if (!source)
      throw Error(dataset.name() + " is not a synthetic dataset: it has no scene to ray trace");
    const int samples = vm.count("samples") ? vm["samples"].as<int>() : source->samples_per_axis;
    if (samples < 1 || samples > 8) throw cli::UsageError("--samples must be in 1..8");
    const auto trace_start = std::chrono::steady_clock::now();
    const Scene scene(source->scene);
    const Image truth =
        ground_truth_view(scene, g, viewer, dataset.spec().background, samples, hardware_threads());
    spdlog::info("ray traced the ground truth ({} primitives, {} samples per pixel) in {:.1f} ms",
                 scene.primitive_count(), samples * samples, elapsed_ms(trace_start));
    if (vm.count("ground-truth"))
      write_image_file(vm["ground-truth"].as<std::string>(), truth, quality);
    const ImageError error = compare_images(frame, truth);
    spdlog::info("against the ground truth: PSNR {:.2f} dB, max error {}, mean error {:.2f}",
                 error.psnr_db, error.max_abs, error.mean_abs);
    if (vm.count("diff"))
      write_image_file(vm["diff"].as<std::string>(), error_heat_map(frame, truth), quality);
    result += fmt::format(" psnr_db={:.2f} max_error={}", error.psnr_db, error.max_abs);
  }
  std::cout << result << "\n";
  return 0;
}

}  // namespace
}  // namespace lf

int main(int argc, char** argv) {
  return lf::cli::run("lfrender", [&] { return lf::lfrender_main(argc, argv); });
}
