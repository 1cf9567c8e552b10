// The inputs lfbench render measures on: the thesis's viewpoints, cached synthetic datasets and
// cached ground truths.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>

#include "acquire/import.h"
#include "codec/image_file.h"
#include "common/crc32.h"
#include "common/error.h"
#include "common/file_io.h"
#include "common/progress.h"
#include "lfbench/render_bench.h"
#include "scene/acquire.h"
#include "scene/scene_json.h"

namespace lf::bench {

namespace fs = std::filesystem;

std::vector<Vec3> thesis_path(int count) {
  static const std::vector<Vec3> path = {
      {0, 0, 4},
      {-0.649806, -0.375056, 4},
      {-0.649806, -0.388139, 4},
      {-0.675972, -0.357611, 4},
      {-0.702139, -0.361972, 4},
      {-0.767556, -0.379417, 4},
      {-0.815528, -0.388139, 4},
      {-0.828611, -0.388139, 4},
      {-0.872222, -0.383778, 4},
      {-0.894028, -0.375056, 4},
      {-0.920195, -0.357611, 4},
  };
  if (count < 1 || count > static_cast<int>(path.size())) {
    throw Error("the thesis's path has 1.." + std::to_string(path.size()) + " viewpoints, not " +
                std::to_string(count));
  }
  return {path.begin(), path.begin() + count};
}

SynthParams runtime_dataset_params(bool quick) {
  SynthParams p;
  if (quick) {
    p.cameras = {4, 4};
    p.image_size = {32, 32};
    p.primitives = 20;
    p.samples_per_axis = 1;
    p.tile_size = 16;
  }
  return p;
}

ImportOptions real_import_options(const RenderBenchSettings& s) {
  if (!fs::exists(s.real_config))
    throw Error("no import settings for the real data: " + s.real_config.string() + " is missing");
  ImportOptions o;
  try {
    o = import_options_from_json(nlohmann::json::parse(read_text_file(s.real_config)), o);
  } catch (const nlohmann::json::exception& e) {
    throw Error(s.real_config.string() + ": not valid JSON: " + e.what());
  } catch (const Error& e) {
    throw Error(s.real_config.string() + ": " + e.what());
  }
  o.folder = s.real_data;
  return o;
}

Dataset cached_synthetic_dataset(const RenderBenchSettings& settings, const std::string& name,
                                 const SynthParams& params) {
  SynthPlan plan = plan_synthetic_dataset(params);
  const fs::path directory = settings.cache_dir / "datasets" / name;
  if (fs::exists(directory / kManifestFile)) {
    try {
      Dataset dataset = Dataset::open(directory, Verify::kStructure);
      if (matches(dataset, plan)) return dataset;
      spdlog::info("{} was made with other parameters; regenerating it", directory.string());
    } catch (const Error& e) {
      spdlog::warn("cannot reuse {} ({}); regenerating it", directory.string(), e.what());
    }
  }
  const SlabGeometry& g = plan.spec.geometry;
  spdlog::info("generating {}: {}x{} cameras, {}x{} px, {} primitives", directory.string(),
               g.cameras_u, g.cameras_v, g.image_width, g.image_height, plan.scene.primitives);
  plan.spec.provenance["command"] = settings.command;
  fs::create_directories(directory.parent_path());
  Progress progress("dataset " + name, static_cast<std::uint64_t>(g.camera_count()),
                    settings.progress);
  write_synthetic_dataset(plan, directory, true, settings.threads, &progress);
  return Dataset::open(directory, Verify::kStructure);
}

Image cached_ground_truth(const RenderBenchSettings& settings, const Dataset& dataset,
                          const Viewer& viewer) {
  const auto source = synthetic_source(dataset.spec().provenance);
  if (!source)
    throw Error(dataset.path().string() +
                " is not a synthetic dataset: no ground truth can be traced");
  const SlabGeometry& g = dataset.geometry();
  const Rgb8 bg = dataset.spec().background;
  // Everything the traced image depends on, at full precision: the key of the cache entry.
  char geometry[512], view[512];
  std::snprintf(geometry, sizeof geometry,
                "geometry %d %d %.17g %.17g %.17g %d %d %.17g %.17g background %d %d %d",
                g.cameras_u, g.cameras_v, g.camera_spacing_u, g.camera_spacing_v, g.focal_distance,
                g.image_width, g.image_height, g.pixel_pitch_s, g.pixel_pitch_t, bg.r, bg.g, bg.b);
  std::snprintf(
      view, sizeof view,
      "viewer %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %d %d %.17g %.17g",
      viewer.eye.x, viewer.eye.y, viewer.eye.z, viewer.look_at.x, viewer.look_at.y,
      viewer.look_at.z, viewer.up.x, viewer.up.y, viewer.up.z, viewer.fov_y_degrees, viewer.width,
      viewer.height, viewer.shift_x, viewer.shift_y);
  const std::string key = "scene " + to_json(source->scene).dump() + " samples " +
                          std::to_string(source->samples_per_axis) + " " + geometry + " " + view +
                          "\n";
  char name[64];
  std::snprintf(name, sizeof name, "truth-%08x-%dx%d",
                crc32({reinterpret_cast<const std::uint8_t*>(key.data()), key.size()}),
                viewer.width, viewer.height);
  const fs::path dir = settings.cache_dir / "truth";
  const fs::path image_path = dir / (std::string(name) + ".png"),
                 key_path = dir / (std::string(name) + ".key");
  if (fs::exists(image_path) && fs::exists(key_path) && read_text_file(key_path) == key) {
    return read_image_file(image_path);
  }
  const Scene scene(source->scene);
  Image truth = ground_truth_view(scene, g, viewer, bg, source->samples_per_axis, settings.threads);
  fs::create_directories(dir);
  write_image_file(image_path, truth);
  write_file_atomic(key_path, key);
  return truth;
}

}  // namespace lf::bench
