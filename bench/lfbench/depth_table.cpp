// Table 4b: depth from the images (acquire/depth_estimate.h) against the exact depth of synthetic
// datasets. Per dataset and variant of the estimator: its time on all threads, and the disparity
// error as the HCI benchmark scores it (mean absolute, RMS, BadPix(0.07)), over all pixels and
// separately near depth discontinuities and away from them.
#include <chrono>

#include "acquire/depth_error.h"
#include "acquire/depth_estimate.h"
#include "common/error.h"
#include "common/progress.h"
#include "dataset/decoded.h"
#include "lfbench/render_bench.h"

namespace lf::bench {

namespace {

// The second scene: a denser cloud of smaller objects on a smaller grid, so more of its pixels lie
// near a discontinuity.
SynthParams dense_dataset_params(bool quick) {
  SynthParams p;
  p.cameras = quick ? Size2{4, 4} : Size2{9, 9};
  p.image_size = quick ? Size2{32, 32} : Size2{192, 192};
  p.primitives = quick ? 60 : 2000;
  p.seed = 7;
  p.samples_per_axis = quick ? 1 : 2;
  p.tile_size = quick ? 16 : 64;
  return p;
}

// Every camera's exact depth map: what lfgen synth stores, the ray tracer's first surface
// through each pixel centre.
std::vector<std::vector<float>> exact_depth_maps(const Dataset& dataset) {
  if (!dataset.has_depth())
    throw Error(dataset.path().string() + " has no depth maps: it has no exact depth to score");
  std::vector<std::vector<float>> maps(static_cast<std::size_t>(dataset.geometry().camera_count()));
  for (std::size_t c = 0; c < maps.size(); ++c) dataset.decode_depth(static_cast<int>(c), maps[c]);
  return maps;
}

struct Variant {
  const char* name;
  void (*apply)(DepthEstimateOptions&);
};

const Variant kVariants[] = {
    {"default", [](DepthEstimateOptions&) {}},
    {"no refinement", [](DepthEstimateOptions& o) { o.refine = false; }},
    {"all neighbours", [](DepthEstimateOptions& o) { o.occlusion_aware = false; }},
    {"8 nearest", [](DepthEstimateOptions& o) { o.neighbourhood = 1; }},
};

void add_rows(const RenderBenchSettings& settings, const Dataset& dataset, Table& table) {
  const SlabGeometry& g = dataset.geometry();
  const DecodedLightField decoded = decode_all(dataset, settings.threads);
  const std::vector<std::vector<float>> exact = exact_depth_maps(dataset);
  const int variants = settings.quick ? 1 : static_cast<int>(std::size(kVariants));
  for (int v = 0; v < variants; ++v) {
    DepthEstimateOptions options = default_depth_estimate_options(g, dataset.spec().focus);
    kVariants[v].apply(options);
    Progress progress(std::string("depth, ") + dataset.name() + ", " + kVariants[v].name,
                      static_cast<std::uint64_t>(g.camera_count()), settings.progress);
    const auto start = std::chrono::steady_clock::now();
    const std::vector<std::vector<float>> estimate =
        estimate_depth_maps(decoded.view(), options, settings.threads, &progress);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    progress.finish();
    DisparityError e;
    for (std::size_t c = 0; c < exact.size(); ++c) e.add(disparity_error(g, estimate[c], exact[c]));
    const double edge_share =
        e.all.pixels ? static_cast<double>(e.near_edges.pixels) / static_cast<double>(e.all.pixels)
                     : 0.0;
    table.add_row(
        {dataset.name(), std::to_string(g.cameras_u) + "x" + std::to_string(g.cameras_v),
         std::to_string(g.image_width) + "x" + std::to_string(g.image_height), kVariants[v].name,
         std::to_string(options.planes),
         fixed(options.range.min_disparity, 2) + ".." + fixed(options.range.max_disparity, 2),
         std::to_string(settings.threads), fixed(seconds, 2),
         fixed(1000 * seconds / g.camera_count(), 1), fixed(e.all.mean_abs(), 4),
         fixed(e.all.rms(), 4), fixed(e.all.bad_fraction(), 4), fixed(edge_share, 3),
         fixed(e.near_edges.mean_abs(), 4), fixed(e.near_edges.bad_fraction(), 4),
         fixed(e.away_from_edges.mean_abs(), 4), fixed(e.away_from_edges.bad_fraction(), 4)});
  }
}

}  // namespace

Table depth_table(const RenderBenchSettings& settings, const Dataset& dataset) {
  Table table(
      "Depth estimation against the exact depth: disparity error in pixels per camera step over "
      "pixels with finite depth (BadPix: the fraction off by more than 0.07), near "
      "discontinuities (within 2 px of a jump of 0.5 px) and away from them",
      {"dataset", "cameras", "image", "variant", "planes", "disparities", "threads", "estimate_s",
       "ms_per_camera", "mean_abs_px", "rms_px", "badpix", "near_edge_share", "near_mean_abs_px",
       "near_badpix", "away_mean_abs_px", "away_badpix"});
  add_rows(settings, dataset, table);
  const Dataset dense = cached_synthetic_dataset(settings, settings.quick ? "quick-dense" : "dense",
                                                 dense_dataset_params(settings.quick));
  add_rows(settings, dense, table);
  return table;
}

}  // namespace lf::bench
