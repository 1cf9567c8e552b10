#include "acquire/synth.h"

#include <algorithm>

#include "common/error.h"
#include "common/parallel.h"
#include "scene/acquire.h"
#include "scene/scene_json.h"

namespace lf {

SynthPlan plan_synthetic_dataset(const SynthParams& p) {
  if (p.samples_per_axis < 1 || p.samples_per_axis > 8)
    throw Error("samples per axis must be in 1..8");
  if (!(p.grid_extent > 0) || !(p.focal_extent > 0))
    throw Error("grid and focal extents must be positive");
  SynthPlan plan;
  DatasetSpec& spec = plan.spec;
  SlabGeometry& g = spec.geometry;
  g.cameras_u = p.cameras.width;
  g.cameras_v = p.cameras.height;
  g.camera_spacing_u = 2 * p.grid_extent / (p.cameras.width - 1);
  g.camera_spacing_v = 2 * p.grid_extent / (p.cameras.height - 1);
  g.focal_distance = p.focal_distance;
  g.image_width = p.image_size.width;
  g.image_height = p.image_size.height;
  g.pixel_pitch_s = 2 * p.focal_extent / p.image_size.width;
  g.pixel_pitch_t = 2 * p.focal_extent / p.image_size.height;
  spec.encoding = p.encoding;
  spec.jpeg_quality = p.jpeg_quality;
  spec.subsampling = p.subsampling;
  spec.tile_size = p.tile_size;
  spec.background = p.background;
  spec.depth = p.depth;
  validate(spec);

  plan.scene.seed = p.seed;
  plan.scene.primitives = p.primitives;
  plan.scene.focal_distance = g.focal_distance;
  plan.scene.extent = p.focal_extent;
  // Objects stay within 40% of the focal extent of the focal plane, and never reach the cameras.
  plan.scene.depth = std::min(0.4 * p.focal_extent, 0.5 * g.focal_distance);
  validate(plan.scene);
  plan.samples_per_axis = p.samples_per_axis;
  spec.provenance = {{"generator", "lfgen synth"},
                     {"scene", to_json(plan.scene)},
                     {"samples_per_axis", plan.samples_per_axis}};
  if (spec.depth) {
    spec.provenance["depth"] =
        "exact: the first surface the ray through each pixel's centre meets, ray traced";
  }
  return plan;
}

bool matches(const Dataset& dataset, const SynthPlan& plan) {
  const DatasetSpec& have = dataset.spec();
  const DatasetSpec& want = plan.spec;
  const SlabGeometry &a = have.geometry, &b = want.geometry;
  const bool same_geometry =
      a.cameras_u == b.cameras_u && a.cameras_v == b.cameras_v &&
      a.camera_spacing_u == b.camera_spacing_u && a.camera_spacing_v == b.camera_spacing_v &&
      a.focal_distance == b.focal_distance && a.image_width == b.image_width &&
      a.image_height == b.image_height && a.pixel_pitch_s == b.pixel_pitch_s &&
      a.pixel_pitch_t == b.pixel_pitch_t;
  const bool same_storage =
      have.encoding == want.encoding && have.tile_size == want.tile_size &&
      have.background == want.background && have.depth == want.depth &&
      (have.encoding == Encoding::kRaw ||
       (have.jpeg_quality == want.jpeg_quality && have.subsampling == want.subsampling));
  const auto source = synthetic_source(have.provenance);
  return same_geometry && same_storage && source && to_json(source->scene) == to_json(plan.scene) &&
         source->samples_per_axis == plan.samples_per_axis;
}

void write_synthetic_dataset(const SynthPlan& plan, const std::filesystem::path& directory,
                             bool replace, int threads, Progress* progress,
                             const std::function<bool()>& stop) {
  const Scene scene(plan.scene);
  const SlabGeometry& g = plan.spec.geometry;
  DatasetSpec spec = plan.spec;
  spec.focus = measure_scene_focus(scene, g);
  DatasetWriter writer(directory, spec, replace);
  parallel_for(g.camera_count(), std::max(1, threads), [&](int camera) {
    if (stop && stop()) throw Error("interrupted; no dataset was written");
    const int j = camera % g.cameras_u, k = camera / g.cameras_u;
    writer.add_image(camera, acquire_camera_image(scene, g, j, k, plan.samples_per_axis));
    if (spec.depth) writer.add_depth(camera, acquire_camera_depth(scene, g, j, k));
    if (progress != nullptr) progress->advance();
  });
  if (progress != nullptr) progress->finish();
  writer.commit();
}

}  // namespace lf
