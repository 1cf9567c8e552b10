// Synthetic acquisition: the datasets lfgen synth writes, their exact depth maps above all.
#include "acquire/synth.h"

#include <cmath>
#include <limits>

#include "dataset/decoded.h"
#include "render/depth_map.h"
#include "scene/acquire.h"
#include "testing/testing.h"

namespace lf {
namespace {

SynthParams small_params() {
  SynthParams p;
  p.cameras = {3, 2};
  p.image_size = {40, 32};
  p.primitives = 12;
  p.tile_size = 16;
  p.samples_per_axis = 2;  // the depth is still the pixel centre's
  return p;
}

TEST_CASE("synthetic datasets carry the ray tracer's exact depth: each pixel centre's first hit") {
  testing::TempDir dir;
  const SynthPlan plan = plan_synthetic_dataset(small_params());
  CHECK(plan.spec.depth);
  write_synthetic_dataset(plan, dir / "ds", false, 2);
  const Dataset d = Dataset::open(dir / "ds");
  REQUIRE(d.has_depth());
  CHECK(d.spec().provenance.contains("depth"));
  CHECK(matches(d, plan));

  const Scene scene(plan.scene);
  const SlabGeometry& g = d.geometry();
  std::vector<float> depth;
  int hits = 0;
  for (int camera = 0; camera < g.camera_count(); ++camera) {
    CAPTURE(camera);
    const int j = camera % g.cameras_u, k = camera / g.cameras_u;
    d.decode_depth(camera, depth);
    REQUIRE(depth.size() == 40u * 32u);
    const Vec3 origin = g.camera_position(j, k);
    for (int y = 0; y < g.image_height; y += 3) {
      for (int x = 0; x < g.image_width; x += 5) {
        const auto hit = scene.first_hit(origin, g.focal_point(x, y) - origin);
        const float stored = depth[static_cast<std::size_t>(y) * 40 + x];
        if (hit) {
          ++hits;
          CHECK(stored == static_cast<float>(-hit->z));
        } else {
          CHECK(stored == std::numeric_limits<float>::infinity());
        }
      }
    }
  }
  CHECK(hits > 0);
  // The depths lie where the dataset's focus says the scene does.
  REQUIRE(d.spec().focus.has_value());
  d.decode_depth(0, depth);
  for (const float z : depth) {
    if (std::isinf(z)) continue;
    CHECK(z >= d.spec().focus->nearest * 0.9);
  }
  // And decode as the renderer reads them.
  const DecodedLightField lf = decode_all(d, 2);
  REQUIRE(lf.disparities.size() == 6);
  CHECK(lf.disparities[0] == disparity_map_from_depth(g, depth));
}

TEST_CASE("synthetic datasets without depth, and a cached copy with other depth does not match") {
  testing::TempDir dir;
  SynthParams params = small_params();
  params.cameras = {2, 2};
  params.image_size = {16, 16};
  params.samples_per_axis = 1;
  params.depth = false;
  const SynthPlan plain = plan_synthetic_dataset(params);
  CHECK_FALSE(plain.spec.depth);
  CHECK_FALSE(plain.spec.provenance.contains("depth"));
  write_synthetic_dataset(plain, dir / "plain", false, 2);
  const Dataset d = Dataset::open(dir / "plain");
  CHECK_FALSE(d.has_depth());
  CHECK_FALSE(std::filesystem::exists(dir / "plain" / kDepthPackFile));
  CHECK(matches(d, plain));
  params.depth = true;
  const SynthPlan deep = plan_synthetic_dataset(params);
  CHECK_FALSE(matches(d, deep));
  write_synthetic_dataset(deep, dir / "deep", false, 2);
  CHECK_FALSE(matches(Dataset::open(dir / "deep"), plain));
  CHECK(matches(Dataset::open(dir / "deep"), deep));
}

}  // namespace
}  // namespace lf
