// The depth-corrected scheme: its fast path against the double reference, its rules on scenes whose
// depth is known exactly, and its refusals.
#include <cmath>
#include <limits>

#include "common/error.h"
#include "common/image_metrics.h"
#include "fixture.h"
#include "render/depth_corrected.h"
#include "render/depth_map.h"
#include "render/footprint.h"
#include "render/reference.h"
#include "render/render.h"
#include "render/simd.h"
#include "render/tiles.h"
#include "testing/testing.h"

namespace lf {
namespace {

std::vector<Viewer> test_viewers(const SlabGeometry& g) {
  std::vector<Viewer> viewers;
  for (const Vec3 eye : {Vec3{0.31, -0.17, 7}, Vec3{-0.62, 0.4, 4.5}, Vec3{0.9, 0.7, 11},
                         Vec3{0, 0, 6}, Vec3{-0.2, -0.55, 2.5}}) {
    viewers.push_back(default_viewer(g, eye, 40, 34));
  }
  return viewers;
}

TEST_CASE("depth-corrected: the fast path is within 1 of the reference away from depth edges") {
  const testing::LayeredScene scene;
  const DecodedLightField lf = scene.light_field();
  const LightFieldView view = lf.view();
  const RenderOptions options{Scheme::kDepthCorrected, {0, 0, 0}, 1};
  int away = 0, covered = 0, near_edges = 0, near_mismatched = 0;
  for (const Viewer& viewer : test_viewers(scene.g)) {
    Image fast, reference;
    render(view, viewer, options, fast);
    render_reference(view, viewer, options, reference);
    const ViewerRays rays(viewer);
    for (int y = 0; y < viewer.height; ++y) {
      for (int x = 0; x < viewer.width; ++x) {
        const int difference = testing::channel_difference(fast.at(x, y), reference.at(x, y));
        SlabHit hit;
        if (!intersect_slab(scene.g, rays(x, y), hit)) {
          REQUIRE(difference == 0);
          continue;
        }
        ++covered;
        double surface = 0;
        reference_depth_samples(view, hit, &surface);
        if (testing::depth_lookups_uniform(view, hit, surface)) {
          ++away;
          REQUIRE_MESSAGE(difference <= 1,
                          "pixel (" << x << ", " << y << ") differs by " << difference);
        } else {
          ++near_edges;
          near_mismatched += difference > 1;
        }
      }
    }
  }
  MESSAGE(away << " of " << covered << " covered pixels away from edges; " << near_mismatched
               << " of the " << near_edges << " near them differ by more than 1");
  CHECK(away > covered / 2);
  CHECK(near_edges > 0);
  CHECK(near_mismatched <= near_edges / 10);
}

TEST_CASE("depth-corrected: on one plane it is quadrilinear focused on that plane") {
  testing::PlaneScene plane{testing::small_geometry(), 2.4};
  const testing::TestLightField images = plane.light_field();
  DecodedLightField lf{plane.g, images.images, {}};
  const std::vector<float> depth(
      static_cast<std::size_t>(plane.g.image_width) * plane.g.image_height,
      static_cast<float>(plane.depth));
  for (int c = 0; c < plane.g.camera_count(); ++c)
    lf.disparities.push_back(disparity_map_from_depth(plane.g, depth));
  const LightFieldView view = lf.view();
  for (Viewer viewer : test_viewers(plane.g)) {
    Image corrected, focused, unfocused;
    render_reference(view, viewer, {Scheme::kDepthCorrected, {0, 0, 0}, 1}, corrected);
    render_reference(view, viewer, {Scheme::kQuadrilinear, {0, 0, 0}, 1}, unfocused);
    viewer.focal_disparity = focal_disparity_from_depth(plane.g, plane.depth);
    render_reference(view, viewer, {Scheme::kQuadrilinear, {0, 0, 0}, 1}, focused);
    CHECK(compare_images(corrected, focused).max_abs <= 1);
    CHECK(compare_images(corrected, unfocused).max_abs > 4);
  }
}

TEST_CASE("depth-corrected: only cameras that see the surface are blended, and it shows") {
  const testing::LayeredScene scene;
  const DecodedLightField lf = scene.light_field();
  const LightFieldView view = lf.view();
  const SlabGeometry& g = scene.g;
  int left_out = 0;
  double corrected_db = 0, quadrilinear_db = 0;
  const std::vector<Viewer> viewers = test_viewers(g);
  for (const Viewer& viewer : viewers) {
    const ViewerRays rays(viewer);
    for (int y = 0; y < viewer.height; ++y) {
      for (int x = 0; x < viewer.width; ++x) {
        SlabHit hit;
        if (!intersect_slab(g, rays(x, y), hit)) continue;
        double surface = 0;
        const ReferenceSamples samples = reference_depth_samples(view, hit, &surface);
        int cameras_used = 0;
        for (int i = 0; i < samples.count; i += 4) {
          const ReferenceSample& s = samples.samples[static_cast<std::size_t>(i)];
          ++cameras_used;
          // The camera's own depth where it was sampled: the surface's, not a nearer one.
          const float seen =
              view.disparities[static_cast<std::size_t>(g.camera_index(s.camera_j, s.camera_k))]
                              [static_cast<std::size_t>(s.pixel_y) * g.image_width + s.pixel_x];
          if (testing::depth_lookups_uniform(view, hit, surface))
            CHECK(seen >= surface - detail::kOcclusionTolerance - 1e-6);
        }
        left_out += cameras_used < 4;
      }
    }
    Image frame;
    const Image truth = scene.view(viewer);
    render(view, viewer, {Scheme::kDepthCorrected, {0, 0, 0}, 1}, frame);
    corrected_db += compare_images(frame, truth).psnr_db / static_cast<double>(viewers.size());
    render(view, viewer, {Scheme::kQuadrilinear, {0, 0, 0}, 1}, frame);
    quadrilinear_db += compare_images(frame, truth).psnr_db / static_cast<double>(viewers.size());
  }
  MESSAGE(left_out << " pixels left an occluded camera out; PSNR against the exact views: "
                   << corrected_db << " dB depth-corrected, " << quadrilinear_db
                   << " dB quadrilinear");
  CHECK(left_out > 0);
  CHECK(corrected_db > quadrilinear_db + 3);
}

TEST_CASE("depth-corrected: every instruction set level renders the same pixels") {
  const testing::LayeredScene scene;
  const DecodedLightField lf = scene.light_field();
  for (const Viewer& viewer : test_viewers(scene.g)) {
    Image best;
    render(lf.view(), viewer, {Scheme::kDepthCorrected, {0, 0, 0}, 1}, best);
    for (const SimdLevel level : kAllSimdLevels) {
      set_simd_level(level);
      Image frame;
      render(lf.view(), viewer, {Scheme::kDepthCorrected, {0, 0, 0}, 2}, frame);
      set_simd_level(best_simd_level());
      CHECK(frame.pixels == best.pixels);
    }
  }
}

TEST_CASE("depth-corrected: without depth maps, tiles or a footprint it says why") {
  const testing::TestLightField images = testing::noise_light_field(testing::small_geometry(), 3);
  const Viewer viewer = default_viewer(images.geometry, {0.1, 0.2, 6}, 16, 16);
  const RenderOptions options{Scheme::kDepthCorrected, {0, 0, 0}, 1};
  Image frame;
  CHECK_THROWS_WITH_AS(render(images.view(), viewer, options, frame),
                       doctest::Contains("needs depth maps"), Error);
  CHECK_THROWS_WITH_AS(render_reference(images.view(), viewer, options, frame),
                       doctest::Contains("lfgen depth"), Error);
  CHECK_THROWS_WITH_AS(compute_footprint(images.geometry, viewer, Scheme::kDepthCorrected),
                       doctest::Contains("compute_depth_footprint"), Error);
  const TileGrid grid(images.geometry.image_width, images.geometry.image_height, 8);
  const TiledLightFieldView tiled{
      images.geometry, grid,
      std::vector<const std::uint8_t*>(
          static_cast<std::size_t>(images.geometry.camera_count() * grid.count()), nullptr)};
  CHECK_THROWS_WITH_AS(render(tiled, viewer, options, frame),
                       doctest::Contains("no disparity-map tiles"), Error);
  std::vector<float> depth(
      static_cast<std::size_t>(images.geometry.image_width) * images.geometry.image_height, 3.0f);
  depth[5] = std::numeric_limits<float>::quiet_NaN();
  CHECK_THROWS_WITH_AS(disparity_map_from_depth(images.geometry, depth),
                       doctest::Contains("pixel (5, 0)"), Error);
  depth[5] = 0;
  CHECK_THROWS_WITH_AS(disparity_map_from_depth(images.geometry, depth),
                       doctest::Contains("not a depth"), Error);
  depth[5] = 1e-30f;  // on the camera plane, all but: held at the largest disparity a view takes
  CHECK(disparity_map_from_depth(images.geometry, depth)[5] == -kMaxFocalDisparity);
  CHECK_THROWS_WITH_AS(disparity_map_from_depth(images.geometry, std::span(depth).first(7)),
                       doctest::Contains("7 values"), Error);
  CHECK(parse_scheme("depth-corrected") == Scheme::kDepthCorrected);
  CHECK(parse_scheme("e") == Scheme::kDepthCorrected);
  CHECK(to_string(Scheme::kDepthCorrected) == "depth-corrected");
}

}  // namespace
}  // namespace lf
