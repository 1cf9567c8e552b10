// Internal to lfbench render: the settings every table shares, the datasets and ground truths they
// are measured on (generated once into a cache and reused), and one function per table.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "acquire/import.h"
#include "acquire/synth.h"
#include "common/image.h"
#include "dataset/dataset.h"
#include "lfbench/table.h"
#include "render/geometry.h"
#include "render/scheme.h"
#include "render/simd.h"

namespace lf::bench {

struct RenderBenchSettings {
  std::filesystem::path out_dir;    // CSVs and the plot
  std::filesystem::path cache_dir;  // generated datasets and ground truths, reused when present
  bool quick = false;  // tiny inputs and single frames: a smoke test, not a measurement
  bool progress = true;
  int threads = 1;  // for dataset generation and ray tracing; renders use one core
  std::vector<Scheme> schemes;
  std::vector<int> sizes;  // square output sizes of the run-time table
  // The run-time table's instruction set levels, each forced in turn (ascending, all available on
  // this processor); the other tables run the processor's best.
  std::vector<SimdLevel> simd_levels = {best_simd_level()};
  int views = 11;                     // viewpoints of the thesis's recorded path
  int warmup = 2;                     // untimed frames per view before timing
  int repeats = 10;                   // timed frames per view
  int reference_repeats = 1;          // timed reference frames per view
  std::filesystem::path dataset;      // table 1's synthetic dataset; empty: generated
  std::filesystem::path real_data;    // a folder of real camera images
  std::filesystem::path real_config;  // its import settings (lfgen import --config)
  std::string command;                // the command line, for the reports
};

// The default synthetic dataset of `lfgen synth` (and scripts/demo), or a tiny one for --quick.
SynthParams runtime_dataset_params(bool quick);

// The import settings of the real data (its config file) for its folder. Throws lf::Error naming
// the config when it is missing or malformed.
ImportOptions real_import_options(const RenderBenchSettings& settings);

// The thesis's recorded navigation path (its section 4.3), as (Vx, Vy, Vz).
std::vector<Vec3> thesis_path(int count);

// The synthetic dataset `name` in the cache made from `params`: reused when it matches them,
// generated (all threads, with a progress line) otherwise.
Dataset cached_synthetic_dataset(const RenderBenchSettings& settings, const std::string& name,
                                 const SynthParams& params);

// The ray-traced ground truth of `viewer` for a synthetic dataset, cached as PNG under a name
// derived from everything it depends on.
Image cached_ground_truth(const RenderBenchSettings& settings, const Dataset& dataset,
                          const Viewer& viewer);

// Milliseconds of each of `repeats` calls of `frame` after `warmup` untimed ones.
template <class Frame>
std::vector<double> time_frames(int warmup, int repeats, Frame&& frame);

// Table 1: run time against error per scheme, instruction set level and output size, with bandwidth
// and speed-up.
Table runtime_table(const RenderBenchSettings& settings, const Dataset& dataset,
                    double memcpy_gbps);
// Table 1b: the slab's plane, a refocused plane and auto-focus, per scheme and size: time, the
// ratios to the slab's plane, error and footprint time.
Table focus_table(const RenderBenchSettings& settings, const Dataset& dataset);
// Table 2: leave-out error on real images, and the grid fit of their recorded positions; empty
// when the folder is absent.
struct RealDataTables {
  Table fit;
  Table leave_out;
};
std::optional<RealDataTables> real_data_tables(const RenderBenchSettings& settings);
// Table 3: JPEG quality and subsampling against bytes, time and PSNR.
Table jpeg_table(const RenderBenchSettings& settings);
// Table 3b: remote JPEG frames' render and encode time per size, from RGB8 or from the
// renderer's YCbCr planes, accurate and fast DCT, with PSNR against the raw frame and the entropy
// coder's time alone.
Table frame_table(const RenderBenchSettings& settings, const Dataset& dataset);
// Table 4: one view at growing scene complexity, light field against ray tracing.
Table complexity_table(const RenderBenchSettings& settings);
// Table 4b: depth estimated from the images against the exact depth, on `dataset` (synthetic) and a
// denser scene: estimation time and disparity error per variant of the estimator.
Table depth_table(const RenderBenchSettings& settings, const Dataset& dataset);
// The plot of table 1 (ms against PSNR) as PNG through gnuplot; returns what it did, for the log.
std::string plot_runtime(const RenderBenchSettings& settings, const Table& runtime);

}  // namespace lf::bench

#include <chrono>

namespace lf::bench {

template <class Frame>
std::vector<double> time_frames(int warmup, int repeats, Frame&& frame) {
  for (int i = 0; i < warmup; ++i) frame();
  std::vector<double> ms;
  ms.reserve(static_cast<std::size_t>(repeats));
  for (int i = 0; i < repeats; ++i) {
    const auto start = std::chrono::steady_clock::now();
    frame();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                     .count());
  }
  return ms;
}

}  // namespace lf::bench
