// Table 1b: what a focal plane costs. Per scheme and output size, over the thesis's viewpoints:
// the render on the slab's own plane, on the dataset's recommended plane (refocused: each camera
// its own image taps), and auto-focused (the search, then the render on the plane it chose), each
// timed in turn at every viewpoint so that they share the machine's moments, with its error to
// the ray-traced ground truth and the footprint an on-demand client computes for it.
#include "common/image_metrics.h"
#include "common/progress.h"
#include "common/stats.h"
#include "dataset/decoded.h"
#include "lfbench/render_bench.h"
#include "render/focus.h"
#include "render/footprint.h"
#include "render/render.h"

namespace lf::bench {

Table focus_table(const RenderBenchSettings& settings, const Dataset& dataset) {
  const DecodedLightField decoded = decode_all(dataset, settings.threads);
  const LightFieldView light_field = decoded.view();
  const SlabGeometry& g = dataset.geometry();
  const std::vector<Vec3> path = thesis_path(settings.views);
  const std::optional<double> recommended = dataset.spec().recommended_focal_depth();
  // A dataset that recommends nothing is refocused on a plane a tenth of D farther.
  const double disparity =
      focal_disparity_from_depth(g, recommended.value_or(1.1 * g.focal_distance));
  Table table(
      "Focal planes: " + dataset.name() + ", " + std::to_string(path.size()) +
          " viewpoints of the thesis's path, one core; refocused on depth " +
          fixed(focal_depth_from_disparity(g, disparity), 4) + " (disparity " +
          fixed(disparity, 4) + ")",
      {"scheme", "size", "frames", "plane_ms", "plane_psnr_db", "refocused_ms",
       "refocused_per_plane", "refocused_psnr_db", "auto_focus_ms", "auto_ms", "auto_per_plane",
       "auto_disparity_mean", "auto_psnr_db", "plane_footprint_ms", "refocused_footprint_ms"});
  const int tile_size = dataset.tiled() ? dataset.tile_grid().tile_size() : kDefaultTileSize;
  const FocusOptions focus_options{.range = focus_range(g, dataset.spec().focus)};
  // The plane schemes only: the depth-corrected one has no focal plane.
  std::vector<Scheme> schemes;
  for (const Scheme scheme : settings.schemes) {
    if (!needs_depth(scheme)) schemes.push_back(scheme);
  }
  Progress progress("focal planes", settings.sizes.size() * schemes.size() * path.size(),
                    settings.progress);
  for (const Scheme scheme : schemes) {
    for (const int size : settings.sizes) {
      RenderOptions options;
      options.scheme = scheme;
      options.background = dataset.spec().background;
      std::vector<double> plane_ms, refocused_ms, focus_ms, auto_ms, plane_fp, refocused_fp;
      std::vector<double> plane_psnr, refocused_psnr, auto_psnr, chosen;
      Image frame;
      Footprint footprint;
      for (const Vec3 v : path) {
        Viewer viewer = default_viewer(g, eye_from_thesis_viewpoint(g, v.x, v.y, v.z), size, size);
        const Image truth = cached_ground_truth(settings, dataset, viewer);
        const auto timed = [&](std::vector<double>& into, auto&& work) {
          const auto ms = time_frames(settings.warmup, settings.repeats, work);
          into.insert(into.end(), ms.begin(), ms.end());
        };
        timed(plane_ms, [&] { render(light_field, viewer, options, frame); });
        plane_psnr.push_back(compare_images(frame, truth).psnr_db);
        timed(plane_fp, [&] { compute_footprint(g, viewer, scheme, tile_size, footprint); });

        Viewer refocused = viewer;
        refocused.focal_disparity = disparity;
        timed(refocused_ms, [&] { render(light_field, refocused, options, frame); });
        refocused_psnr.push_back(compare_images(frame, truth).psnr_db);
        timed(refocused_fp, [&] { compute_footprint(g, refocused, scheme, tile_size, footprint); });

        Viewer focused = viewer;
        timed(focus_ms, [&] {
          focused.focal_disparity = auto_focus(light_field, viewer, focus_options).disparity;
        });
        timed(auto_ms, [&] {
          focused.focal_disparity = auto_focus(light_field, viewer, focus_options).disparity;
          render(light_field, focused, options, frame);
        });
        chosen.push_back(focused.focal_disparity);
        auto_psnr.push_back(compare_images(frame, truth).psnr_db);
        progress.advance();
      }
      const double plane = summarize(plane_ms).median;
      const double refocused = summarize(refocused_ms).median;
      const double automatic = summarize(auto_ms).median;
      table.add_row({to_string(scheme), std::to_string(size), std::to_string(plane_ms.size()),
                     fixed(plane, 3), fixed(summarize(plane_psnr).mean, 2), fixed(refocused, 3),
                     fixed(refocused / plane, 2), fixed(summarize(refocused_psnr).mean, 2),
                     fixed(summarize(focus_ms).median, 3), fixed(automatic, 3),
                     fixed(automatic / plane, 2), fixed(summarize(chosen).mean, 3),
                     fixed(summarize(auto_psnr).mean, 2), fixed(summarize(plane_fp).median, 3),
                     fixed(summarize(refocused_fp).median, 3)});
    }
  }
  progress.finish();
  return table;
}

}  // namespace lf::bench
