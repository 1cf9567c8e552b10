// Table 2: real images, where no ray tracer gives a ground truth. A light field built from every
// second view of the folder (in both directions) is rendered at each left-out camera's position,
// as that camera saw the focal rectangle (camera_viewer), and scored against its photograph: on
// the capture's own focal plane, on the single plane that scores best for the scheme (found by a
// sweep: an oracle, the most any fixed plane can give), and auto-focused per view
// (render/focus.h); and by the depth-corrected scheme through depth maps estimated from the kept
// views alone (acquire/depth_estimate.h).
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "acquire/depth_estimate.h"
#include "acquire/import.h"
#include "common/error.h"
#include "common/file_io.h"
#include "common/image_metrics.h"
#include "common/progress.h"
#include "common/stats.h"
#include "lfbench/render_bench.h"
#include "render/depth_map.h"
#include "render/focus.h"
#include "render/render.h"

namespace lf::bench {

namespace fs = std::filesystem;

std::optional<RealDataTables> real_data_tables(const RenderBenchSettings& settings) {
  if (!fs::exists(settings.real_data)) return std::nullopt;
  const ImportScan scan = scan_folder(real_import_options(settings));
  const DatasetSpec full = import_spec(scan, read_view(scan.views[0]));
  const SlabGeometry& g = full.geometry;
  Progress loading("real data: reading views", scan.views.size(), settings.progress);
  const std::vector<Image> photos = read_views(scan, settings.threads, &loading);

  RealDataTables out{
      Table("Grid fit of the recorded camera positions: " + settings.real_data.filename().string(),
            {"views", "cameras", "spacing_u", "spacing_v", "angle_degrees", "rms_residual",
             "max_residual", "rms_residual_spacings", "max_residual_spacings", "worst_file"}),
      Table("", {})};
  if (scan.fit) {
    const GridFit& f = *scan.fit;
    out.fit.add_row({std::to_string(scan.views.size()),
                     std::to_string(g.cameras_u) + "x" + std::to_string(g.cameras_v),
                     fixed(f.spacing_j, 4), fixed(f.spacing_k, 4), fixed(f.angle_degrees, 3),
                     fixed(f.rms_residual, 4), fixed(f.max_residual, 4),
                     fixed(f.rms_residual / f.mean_spacing(), 4),
                     fixed(f.max_residual / f.mean_spacing(), 4),
                     scan.views[f.worst].file.filename().string()});
  }
  if (g.cameras_u % 2 == 0 || g.cameras_v % 2 == 0) {
    // The kept grid must keep the full grid's centre, where the focal rectangle is centred.
    out.leave_out = Table("Leave-out error on real images: skipped, every second view of a " +
                              std::to_string(g.cameras_u) + "x" + std::to_string(g.cameras_v) +
                              " grid is not centred (needs odd counts)",
                          {"scheme", "positions", "views"});
    return out;
  }

  // The kept light field: views with even j and k, twice the spacing, the same focal plane.
  SlabGeometry kept = g;
  kept.cameras_u = (g.cameras_u + 1) / 2;
  kept.cameras_v = (g.cameras_v + 1) / 2;
  kept.camera_spacing_u = 2 * g.camera_spacing_u;
  kept.camera_spacing_v = 2 * g.camera_spacing_v;
  LightFieldView light_field{kept, {}};
  for (int k = 0; k < g.cameras_v; k += 2) {
    for (int j = 0; j < g.cameras_u; j += 2)
      light_field.images.push_back(
          photos[static_cast<std::size_t>(g.camera_index(j, k))].pixels.data());
  }
  std::vector<int> left_out;
  for (int c = 0; c < g.camera_count(); ++c) {
    if ((c % g.cameras_u) % 2 != 0 || (c / g.cameras_u) % 2 != 0) left_out.push_back(c);
  }

  // Where each left-out camera stood: its place on the fitted grid, or its recorded position
  // (through the fit), clamped onto the kept grid's extent, outside which no ray has a value.
  struct Placement {
    std::string name;
    std::vector<Vec3> eyes;
    int clamped = 0;
  };
  std::vector<Placement> placements(1);
  placements[0].name = "grid";
  for (const int c : left_out)
    placements[0].eyes.push_back(g.camera_position(c % g.cameras_u, c / g.cameras_u));
  if (full.provenance.contains("recorded_positions")) {
    Placement recorded{"recorded", {}, 0};
    const auto& positions = full.provenance["recorded_positions"];
    for (const int c : left_out) {
      const auto& p = positions[static_cast<std::size_t>(c)];
      const double u = p[2].get<double>(), v = p[3].get<double>();
      const double cu = std::clamp(u, kept.u0(), -kept.u0()),
                   cv = std::clamp(v, kept.v0(), -kept.v0());
      if (cu != u || cv != v) ++recorded.clamped;
      recorded.eyes.push_back({cu, cv, 0});
    }
    placements.push_back(recorded);
  }

  out.leave_out =
      Table("Leave-out error on real images: " + settings.real_data.filename().string() + ", " +
                std::to_string(g.cameras_u) + "x" + std::to_string(g.cameras_v) +
                " views, every second kept (" + std::to_string(kept.cameras_u) + "x" +
                std::to_string(kept.cameras_v) + "), " + std::to_string(left_out.size()) +
                " rendered at the left-out cameras",
            {"scheme", "positions", "focus", "disparity_mean", "views", "clamped", "psnr_mean_db",
             "psnr_min_db", "psnr_max_db", "mean_abs_error", "max_error", "ms_median",
             "focus_ms_median"});
  const FocusOptions focus_options{.range = focus_range(kept, full.focus)};
  std::vector<Scheme> plane_schemes;
  bool depth_corrected = false;
  for (const Scheme scheme : settings.schemes) {
    if (needs_depth(scheme)) {
      depth_corrected = true;
    } else {
      plane_schemes.push_back(scheme);
    }
  }

  // Per scheme, the mean PSNR at the grid positions on each of a sweep of planes over
  // auto-focus's range; the best stands for what a single plane can do. Planes are tried nearest
  // the capture's first, so that of equally good ones (a nearest (s,t) axis ignores shifts under
  // half a pixel) the capture's own is kept.
  constexpr int kSweep = 41;
  std::vector<double> sweep;
  for (int i = 0; i < kSweep; ++i) {
    sweep.push_back(focus_options.range.min_disparity +
                    (focus_options.range.max_disparity - focus_options.range.min_disparity) * i /
                        (kSweep - 1));
  }
  sweep.push_back(0);
  std::stable_sort(sweep.begin(), sweep.end(),
                   [](double a, double b) { return std::abs(a) < std::abs(b); });
  Progress sweeping("real data: sweeping focal planes", plane_schemes.size() * sweep.size(),
                    settings.progress);
  Image frame;
  std::map<Scheme, double> best_disparity;
  for (const Scheme scheme : plane_schemes) {
    double best_psnr = -1;
    for (const double disparity : sweep) {
      double sum = 0;
      for (std::size_t n = 0; n < left_out.size(); ++n) {
        Viewer viewer = camera_viewer(kept, placements[0].eyes[n]);
        viewer.focal_disparity = disparity;
        render(light_field, viewer, {.scheme = scheme, .background = full.background}, frame);
        sum += compare_images(frame, photos[static_cast<std::size_t>(left_out[n])]).psnr_db;
      }
      const double mean = sum / static_cast<double>(left_out.size());
      if (mean > best_psnr + 1e-9) {
        best_psnr = mean;
        best_disparity[scheme] = disparity;
      }
      sweeping.advance();
    }
  }
  sweeping.finish();

  const char* const focus_modes[] = {"plane", "best", "auto"};
  Progress progress(
      "real data: leave-out renders",
      (plane_schemes.size() * 3 + (depth_corrected ? 1 : 0)) * placements.size() * left_out.size(),
      settings.progress);
  // One row of the table: what the renders of each left-out view scored.
  struct Scores {
    std::vector<double> psnr, mean_abs, ms, focus_ms, disparities;
    int max_error = 0;
    void add(const Image& frame, const Image& photo, double render_ms) {
      const ImageError e = compare_images(frame, photo);
      psnr.push_back(e.psnr_db);
      mean_abs.push_back(e.mean_abs);
      ms.push_back(render_ms);
      max_error = std::max(max_error, e.max_abs);
    }
  };
  const auto add_row = [&](Scheme scheme, const Placement& placement, const std::string& focus,
                           const Scores& s) {
    const Summary p = summarize(s.psnr);
    out.leave_out.add_row({to_string(scheme), placement.name, focus,
                           s.disparities.empty() ? "" : fixed(summarize(s.disparities).mean, 3),
                           std::to_string(left_out.size()), std::to_string(placement.clamped),
                           fixed(p.mean, 2), fixed(p.min, 2), fixed(p.max, 2),
                           fixed(summarize(s.mean_abs).mean, 2), std::to_string(s.max_error),
                           fixed(summarize(s.ms).median, 3),
                           s.focus_ms.empty() ? "" : fixed(summarize(s.focus_ms).median, 3)});
  };
  for (const Scheme scheme : plane_schemes) {
    for (const Placement& placement : placements) {
      for (const std::string focus : focus_modes) {
        RenderOptions options;
        options.scheme = scheme;
        options.background = full.background;
        Scores scores;
        for (std::size_t n = 0; n < left_out.size(); ++n) {
          Viewer viewer = camera_viewer(kept, placement.eyes[n]);
          if (focus == "best") viewer.focal_disparity = best_disparity[scheme];
          if (focus == "auto") {
            const auto chosen = time_frames(0, 1, [&] {
              viewer.focal_disparity = auto_focus(light_field, viewer, focus_options).disparity;
            });
            scores.focus_ms.push_back(chosen[0]);
          }
          scores.disparities.push_back(viewer.focal_disparity);
          const auto times =
              time_frames(0, 1, [&] { render(light_field, viewer, options, frame); });
          scores.add(frame, photos[static_cast<std::size_t>(left_out[n])], times[0]);
          progress.advance();
        }
        add_row(scheme, placement, focus, scores);
      }
    }
  }
  if (depth_corrected) {
    // Depth maps of the kept views estimated from those views alone, as lfgen depth would; the
    // estimate's time (all threads) per view in the focus column.
    const DepthEstimateOptions depth_options = default_depth_estimate_options(kept, full.focus);
    Progress estimating("real data: estimating depth",
                        static_cast<std::uint64_t>(kept.camera_count()), settings.progress);
    std::vector<std::vector<float>> disparities;
    const auto estimate_ms = time_frames(0, 1, [&] {
      for (const std::vector<float>& depth :
           estimate_depth_maps(light_field, depth_options, settings.threads, &estimating)) {
        disparities.push_back(disparity_map_from_depth(kept, depth));
      }
    });
    estimating.finish();
    LightFieldView with_depth = light_field;
    for (const std::vector<float>& map : disparities) with_depth.disparities.push_back(map.data());
    const RenderOptions options{.scheme = Scheme::kDepthCorrected, .background = full.background};
    for (const Placement& placement : placements) {
      Scores scores;
      for (std::size_t n = 0; n < left_out.size(); ++n) {
        const Viewer viewer = camera_viewer(kept, placement.eyes[n]);
        const auto times = time_frames(0, 1, [&] { render(with_depth, viewer, options, frame); });
        scores.add(frame, photos[static_cast<std::size_t>(left_out[n])], times[0]);
        scores.focus_ms.push_back(estimate_ms[0] / static_cast<double>(left_out.size()));
        progress.advance();
      }
      add_row(Scheme::kDepthCorrected, placement, "estimated depth", scores);
    }
  }
  progress.finish();
  return out;
}

}  // namespace lf::bench
