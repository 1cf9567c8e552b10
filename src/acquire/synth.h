// Synthetic acquisition: the procedural scene ray traced into a light field dataset. The
// parameters of `lfgen synth` become a dataset spec and a scene; every camera image is then traced
// on several threads and written to a new dataset atomically.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>

#include "codec/jpeg.h"
#include "common/parse.h"
#include "common/progress.h"
#include "dataset/dataset.h"
#include "scene/scene.h"

namespace lf {

struct SynthParams {
  Size2 cameras{16, 16};
  Size2 image_size{256, 256};
  int primitives = 200;
  std::uint64_t seed = 1;
  double grid_extent = 1.0;     // camera grid half-width and half-height
  double focal_distance = 4.0;  // D
  double focal_extent = 1.0;    // focal rectangle half-width and half-height
  Encoding encoding = Encoding::kJpeg;
  int jpeg_quality = 90;
  ChromaSubsampling subsampling = ChromaSubsampling::k420;
  int tile_size = 64;
  int samples_per_axis = 2;  // supersampling, 1..8
  Rgb8 background{0, 0, 0};
  bool depth = true;  // store each camera's exact depth map (scene/acquire.h)
};

// What a synthetic dataset is: its spec (with a provenance naming the generator, the scene and
// the supersampling; callers add who made it and when) and the scene it is traced from.
struct SynthPlan {
  DatasetSpec spec;
  SceneSpec scene;
  int samples_per_axis = 1;
};

// Throws lf::Error naming the unusable parameter.
SynthPlan plan_synthetic_dataset(const SynthParams& params);

// True if `dataset` was traced from this plan's scene with this geometry, encoding and tiling, and
// has depth maps exactly when the plan has, so a cached copy can stand in for a new one.
bool matches(const Dataset& dataset, const SynthPlan& plan);

// Ray traces every camera image (and with plan.spec.depth its exact depth map) into a new dataset
// at `directory` (replacing an existing one only if `replace`), `threads` at a time, advancing
// `progress` (if any) per camera. `stop` (if set) is polled between images; when it returns true,
// the work is abandoned with an lf::Error and nothing appears at `directory`.
void write_synthetic_dataset(const SynthPlan& plan, const std::filesystem::path& directory,
                             bool replace, int threads, Progress* progress = nullptr,
                             const std::function<bool()>& stop = {});

}  // namespace lf
