// Table 4: scene complexity. One fixed view of scenes of 10, 1,000 and 100,000 primitives,
// rendered from a light field of each scene and ray traced directly: the light field's time
// depends on the output size only, the ray tracer's grows with the scene.
#include <algorithm>

#include "common/image_metrics.h"
#include "common/progress.h"
#include "common/stats.h"
#include "dataset/decoded.h"
#include "lfbench/render_bench.h"
#include "render/render.h"
#include "scene/acquire.h"
#include "scene/scene_json.h"

namespace lf::bench {

Table complexity_table(const RenderBenchSettings& settings) {
  const std::vector<int> counts = {10, 1000, 100000};
  // Small camera grids and images: only one view is rendered, and generating a 100,000-primitive
  // light field must stay quick; the light field's cost does not depend on either.
  const int cameras = settings.quick ? 4 : 8, image = settings.quick ? 16 : 128,
            size = settings.quick ? 16 : 256;
  const Vec3 view{-0.649806, -0.375056, 4};
  Table table("Scene complexity: one view (" + std::to_string(size) + "x" + std::to_string(size) +
                  ", thesis viewpoint (-0.65, -0.38, 4)), one core; light fields of " +
                  std::to_string(cameras) + "x" + std::to_string(cameras) + " cameras at " +
                  std::to_string(image) + "x" + std::to_string(image) + " px",
              {"primitives", "scene_build_ms", "ray_traced_ms", "light_field_ms",
               "ray_traced_over_light_field", "psnr_db"});
  Progress progress("scene complexity", counts.size(), settings.progress);
  for (const int count : counts) {
    SynthParams params;
    params.cameras = {cameras, cameras};
    params.image_size = {image, image};
    params.primitives = count;
    params.samples_per_axis = 1;
    params.tile_size = 0;
    params.encoding = Encoding::kRaw;
    const Dataset dataset =
        cached_synthetic_dataset(settings, "complexity-" + std::to_string(count), params);
    const SlabGeometry& g = dataset.geometry();
    const Viewer viewer =
        default_viewer(g, eye_from_thesis_viewpoint(g, view.x, view.y, view.z), size, size);
    const DecodedLightField decoded = decode_all(dataset, settings.threads);
    const LightFieldView light_field = decoded.view();
    RenderOptions options;
    options.background = dataset.spec().background;
    Image frame;
    const auto lf_ms = time_frames(settings.warmup, std::max(settings.repeats, 3),
                                   [&] { render(light_field, viewer, options, frame); });

    const SceneSpec scene_spec = synthetic_source(dataset.spec().provenance)->scene;
    std::optional<Scene> scene;
    const auto build_ms = time_frames(0, 1, [&] { scene.emplace(scene_spec); });
    Image truth;
    const auto rt_ms = time_frames(0, settings.quick ? 1 : 3, [&] {
      truth = ground_truth_view(*scene, g, viewer, dataset.spec().background, 1, 1);
    });
    const double lf = summarize(lf_ms).median, rt = summarize(rt_ms).median;
    table.add_row({std::to_string(count), fixed(build_ms[0], 1), fixed(rt, 2), fixed(lf, 3),
                   fixed(rt / lf, 1), fixed(compare_images(frame, truth).psnr_db, 2)});
    progress.advance();
  }
  progress.finish();
  return table;
}

}  // namespace lf::bench
