// Table 1: for each scheme, instruction set level and output size, the fast path's time per frame
// over the thesis's viewpoints against its error to the ray-traced ground truth, with the bytes it
// moves as a fraction of memory-copy bandwidth and its speed-up over the double-precision
// reference. The levels are timed in turn at each viewpoint, so that they share the machine's
// moments; the reference, the same at every level, is timed once. Beside the render, the view's
// footprint (the tiles an on-demand client fetches for it) computed row by row and by the
// per-pixel walk, each also as a fraction of the render's time at the same level (empty for the
// depth-corrected scheme, which has none; its rows need a dataset with depth maps).
#include <spdlog/spdlog.h>

#include <algorithm>

#include "common/image_metrics.h"
#include "common/progress.h"
#include "common/stats.h"
#include "dataset/decoded.h"
#include "lfbench/metrics.h"
#include "lfbench/render_bench.h"
#include "render/footprint.h"
#include "render/frame_cost.h"
#include "render/render.h"
#include "render/simd.h"

namespace lf::bench {

namespace {

// The runtime table's cells that the front compares, by position.
constexpr std::size_t kSizeColumn = 1, kMsColumn = 4, kPsnrColumn = 7, kParetoColumn = 21,
                      kLevelColumn = 22;

// Marks "yes" in the pareto column of each row that no other row of its size and level beats:
// none is as fast or faster and as accurate or more, and strictly one of the two. (Rows of other
// sizes are other frames against other truths, so they do not compete.)
void mark_pareto_front(std::vector<std::vector<std::string>>& rows) {
  const auto same_frames = [](const std::vector<std::string>& a,
                              const std::vector<std::string>& b) {
    return a[kSizeColumn] == b[kSizeColumn] && a[kLevelColumn] == b[kLevelColumn];
  };
  for (std::vector<std::string>& row : rows) {
    const double ms = std::stod(row[kMsColumn]), psnr = std::stod(row[kPsnrColumn]);
    bool beaten = false;
    for (const std::vector<std::string>& other : rows) {
      if (&other == &row || !same_frames(row, other)) continue;
      const double other_ms = std::stod(other[kMsColumn]),
                   other_psnr = std::stod(other[kPsnrColumn]);
      beaten =
          beaten || (other_ms <= ms && other_psnr >= psnr && (other_ms < ms || other_psnr > psnr));
    }
    row[kParetoColumn] = beaten ? "" : "yes";
  }
}

}  // namespace

Table runtime_table(const RenderBenchSettings& settings, const Dataset& dataset,
                    double memcpy_gbps) {
  const DecodedLightField decoded = decode_all(dataset, settings.threads);
  const LightFieldView light_field = decoded.view();
  const SlabGeometry& g = dataset.geometry();
  const std::vector<Vec3> path = thesis_path(settings.views);
  Table table("Run time against error: " + dataset.name() + ", " + std::to_string(path.size()) +
                  " viewpoints of the thesis's path, one core",
              {"scheme",
               "size",
               "views",
               "frames",
               "ms_median",
               "ms_p95",
               "mpixel_per_s",
               "psnr_db",
               "max_error",
               "samples_per_pixel",
               "mb_per_frame",
               "effective_gb_per_s",
               "memcpy_gb_per_s",
               "fraction_of_memcpy",
               "reference_ms_median",
               "speedup_vs_reference",
               "reference_psnr_db",
               "footprint_ms",
               "footprint_per_render",
               "walk_ms",
               "walk_per_render",
               "pareto",
               "simd"});
  // The dataset's tiles, or the default tile size for a dataset stored whole.
  const int tile_size = dataset.tiled() ? dataset.tile_grid().tile_size() : kDefaultTileSize;

  Progress progress("run time against error",
                    settings.sizes.size() * (1 + settings.schemes.size()) * path.size(),
                    settings.progress);
  // Rows scheme by scheme, level by level, each through the sizes: the order the plot draws its
  // lines in. (The level is the last column, so that columns read by position keep theirs.)
  std::vector<std::vector<Viewer>> viewers_by_size;
  std::vector<std::vector<Image>> truths_by_size;
  for (const int size : settings.sizes) {
    std::vector<Viewer>& viewers = viewers_by_size.emplace_back();
    std::vector<Image>& truths = truths_by_size.emplace_back();
    for (const Vec3 v : path) {
      viewers.push_back(default_viewer(g, eye_from_thesis_viewpoint(g, v.x, v.y, v.z), size, size));
      truths.push_back(cached_ground_truth(settings, dataset, viewers.back()));
      progress.advance();
    }
  }
  const std::vector<SimdLevel>& levels = settings.simd_levels;
  std::vector<std::vector<std::string>> all_rows;
  for (const Scheme scheme : settings.schemes) {
    if (needs_depth(scheme) && !dataset.has_depth()) {
      spdlog::warn("{} has no depth maps: no {} rows", dataset.name(), to_string(scheme));
      continue;
    }
    // The depth-corrected scheme has no footprint (its samples follow the depth maps).
    const bool has_footprint = !needs_depth(scheme);
    // Each level's rows through the sizes, added level by level once the scheme is done.
    std::vector<std::vector<std::vector<std::string>>> rows_by_level(levels.size());
    for (std::size_t size_index = 0; size_index < settings.sizes.size(); ++size_index) {
      const int size = settings.sizes[size_index];
      const std::vector<Viewer>& viewers = viewers_by_size[size_index];
      const std::vector<Image>& truths = truths_by_size[size_index];
      RenderOptions options;
      options.scheme = scheme;
      options.background = dataset.spec().background;
      options.threads = 1;
      struct LevelFigures {
        std::vector<double> ms, psnr, footprint_ms, walk_ms;
        int max_error = 0;
      };
      std::vector<LevelFigures> by_level(levels.size());
      std::vector<double> reference_ms, reference_psnr;
      double bytes = 0, samples = 0, pixels = 0;
      Image frame, reference;
      Footprint footprint, walked;
      for (std::size_t i = 0; i < viewers.size(); ++i) {
        const Viewer& viewer = viewers[i];
        for (std::size_t k = 0; k < levels.size(); ++k) {
          set_simd_level(levels[k]);
          LevelFigures& figures = by_level[k];
          const auto ms = time_frames(settings.warmup, settings.repeats,
                                      [&] { render(light_field, viewer, options, frame); });
          figures.ms.insert(figures.ms.end(), ms.begin(), ms.end());
          if (has_footprint) {
            const auto fp_ms = time_frames(settings.warmup, settings.repeats, [&] {
              compute_footprint(g, viewer, scheme, tile_size, footprint);
            });
            figures.footprint_ms.insert(figures.footprint_ms.end(), fp_ms.begin(), fp_ms.end());
            const auto walk_ms = time_frames(settings.warmup, settings.repeats, [&] {
              walk_footprint(g, viewer, scheme, tile_size, walked);
            });
            figures.walk_ms.insert(figures.walk_ms.end(), walk_ms.begin(), walk_ms.end());
            if (footprint.tiles() != walked.tiles()) {
              throw Error("the footprint differs from the per-pixel walk's");
            }
          }
          const ImageError error = compare_images(frame, truths[i]);
          figures.psnr.push_back(error.psnr_db);
          figures.max_error = std::max(figures.max_error, error.max_abs);
        }
        const auto ref = time_frames(0, settings.reference_repeats, [&] {
          render_reference(light_field, viewer, options, reference);
        });
        reference_ms.insert(reference_ms.end(), ref.begin(), ref.end());
        reference_psnr.push_back(compare_images(reference, truths[i]).psnr_db);
        const FrameCost cost = frame_cost(g, viewer, scheme);
        bytes += static_cast<double>(frame_bytes(cost));
        samples += static_cast<double>(cost.samples);
        pixels += static_cast<double>(cost.pixels);
        progress.advance();
      }
      const double n = static_cast<double>(viewers.size());
      const Summary ref = summarize(reference_ms);
      for (std::size_t k = 0; k < levels.size(); ++k) {
        const LevelFigures& figures = by_level[k];
        const Summary fast = summarize(figures.ms);
        const auto cell = [&](const std::vector<double>& ms, bool per_render) {
          if (!has_footprint) return std::string();
          const double median = summarize(ms).median;
          return fixed(per_render ? median / fast.median : median, 3);
        };
        const double gbps = gigabytes_per_second(bytes / n, fast.median);
        rows_by_level[k].push_back(
            {to_string(scheme),
             std::to_string(size),
             std::to_string(viewers.size()),
             std::to_string(fast.count),
             fixed(fast.median, 3),
             fixed(fast.p95, 3),
             fixed(megapixels_per_second(static_cast<std::uint64_t>(size) * size, fast.median), 1),
             fixed(summarize(figures.psnr).mean, 2),
             std::to_string(figures.max_error),
             fixed(samples / pixels, 2),
             fixed(bytes / n / 1e6, 3),
             fixed(gbps, 2),
             fixed(memcpy_gbps, 2),
             fixed(gbps / memcpy_gbps, 3),
             fixed(ref.median, 3),
             fixed(speedup(ref.median, fast.median), 2),
             fixed(summarize(reference_psnr).mean, 2),
             cell(figures.footprint_ms, false),
             cell(figures.footprint_ms, true),
             cell(figures.walk_ms, false),
             cell(figures.walk_ms, true),
             "",  // pareto: below, once every scheme's row is in
             to_string(levels[k])});
      }
    }
    for (auto& rows : rows_by_level) {
      for (auto& row : rows) all_rows.push_back(std::move(row));
    }
  }
  mark_pareto_front(all_rows);
  for (auto& row : all_rows) table.add_row(std::move(row));
  set_simd_level(best_simd_level());
  progress.finish();
  return table;
}

}  // namespace lf::bench
