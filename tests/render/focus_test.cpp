// Choosing the focal plane: the --focus syntax, the recommended plane, and auto-focus finding the
// depth of a plane the light field really shows.
#include "render/focus.h"

#include <chrono>
#include <cmath>
#include <limits>

#include "common/error.h"
#include "common/image_metrics.h"
#include "fixture.h"
#include "render/render.h"
#include "testing/testing.h"

namespace lf {
namespace {

TEST_CASE("--focus names the slab's plane, a depth, a disparity, the recommended plane or auto") {
  using Kind = FocusSpec::Kind;
  CHECK(parse_focus("plane").kind == Kind::kSlabPlane);
  CHECK(parse_focus("recommended").kind == Kind::kRecommended);
  CHECK(parse_focus("auto").kind == Kind::kAuto);
  const FocusSpec depth = parse_focus("depth=5.5");
  CHECK(depth.kind == Kind::kDepth);
  CHECK(depth.value == 5.5);
  CHECK(std::isinf(parse_focus("depth=inf").value));
  const FocusSpec disparity = parse_focus("disparity=-1.25");
  CHECK(disparity.kind == Kind::kDisparity);
  CHECK(disparity.value == -1.25);
  for (const char* text : {"plane", "recommended", "auto", "depth=5.5", "disparity=-1.25"})
    CHECK(to_string(parse_focus(text)) == text);
  CHECK_THROWS_WITH_AS(parse_focus("depth=0"), doctest::Contains("camera plane"), Error);
  CHECK_THROWS_WITH_AS(parse_focus("depth=x"), doctest::Contains("not a number"), Error);
  CHECK_THROWS_WITH_AS(parse_focus("disparity=nan"), doctest::Contains("focus"), Error);
  CHECK_THROWS_WITH_AS(parse_focus("near"), doctest::Contains("plane, recommended, auto"), Error);
}

TEST_CASE("the recommended plane is the harmonic mean of the scene's nearest and farthest depth") {
  const SlabGeometry g = testing::small_geometry();
  const SceneFocus scene = scene_focus_of_depths(2, 6);
  CHECK(scene.recommended_depth == doctest::Approx(3));
  CHECK(focal_disparity_of(parse_focus("recommended"), g, scene.recommended_depth) ==
        doctest::Approx(focal_disparity_from_depth(g, 3)));
  CHECK(focal_disparity_of(parse_focus("plane"), g, 3.0) == 0);
  CHECK(focal_disparity_of(parse_focus("disparity=2"), g, std::nullopt) == 2);
  CHECK_THROWS_WITH_AS(focal_disparity_of(parse_focus("recommended"), g, std::nullopt),
                       doctest::Contains("recommends no focal depth"), Error);
  CHECK_THROWS_AS(focal_disparity_of(parse_focus("auto"), g, 3.0), Error);
  // The search range spans the scene's disparities.
  const FocusRange range = focus_range(g, scene);
  CHECK(range.min_disparity < focal_disparity_from_depth(g, 2));
  CHECK(range.max_disparity > focal_disparity_from_depth(g, 6));
}

TEST_CASE("auto-focus finds the depth of a plane off the slab's focal plane") {
  testing::PlaneScene scene{testing::small_geometry(), 0};
  scene.g.image_width = scene.g.image_height = 64;
  scene.g.pixel_pitch_s = scene.g.pixel_pitch_t = 0.04;
  const SlabGeometry& g = scene.g;
  for (const double depth : {1.6 * g.focal_distance, 0.75 * g.focal_distance}) {
    CAPTURE(depth);
    scene.depth = depth;
    const testing::TestLightField lf = scene.light_field();
    const Vec3 eye{g.u0() + 1.4 * g.camera_spacing_u, g.v0() + 1.7 * g.camera_spacing_v, 0};
    const Viewer viewer = camera_viewer(g, eye);
    const double truth = focal_disparity_from_depth(g, depth);
    FocusOptions options;
    options.range = {-6, 6};
    const auto start = std::chrono::steady_clock::now();
    const FocusResult chosen = auto_focus(lf.view(), viewer, options);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    MESSAGE("plane at disparity " << truth << ": auto-focus chose " << chosen.disparity << " from "
                                  << chosen.pixels << " pixels in " << ms << " ms");
    CHECK(chosen.pixels > 200);
    CHECK(chosen.disparity == doctest::Approx(truth).epsilon(0.02));
    // And the view it renders is the sharp one.
    RenderOptions render_options;
    render_options.scheme = Scheme::kQuadrilinear;
    Viewer focused = viewer;
    focused.focal_disparity = chosen.disparity;
    Image on_plane, chosen_view;
    render(lf.view(), viewer, render_options, on_plane);
    render(lf.view(), focused, render_options, chosen_view);
    // Away from the border, where moved samples fall off the images.
    const auto psnr = [&](const Image& image) {
      const auto inner = [](const Image& i) { return crop(i, 6, 6, i.width - 12, i.height - 12); };
      return compare_images(inner(image), inner(scene.view_from(eye))).psnr_db;
    };
    MESSAGE(psnr(on_plane) << " dB on the slab's plane, " << psnr(chosen_view) << " dB focused");
    CHECK(psnr(chosen_view) > psnr(on_plane) + 5);
    CHECK(psnr(chosen_view) > 40);
  }
}

TEST_CASE("a capture's scene depth is estimated from the four views around its centre") {
  testing::PlaneScene scene{testing::small_geometry(), 0};
  scene.g.image_width = scene.g.image_height = 64;
  scene.g.pixel_pitch_s = scene.g.pixel_pitch_t = 0.04;
  scene.depth = 1.4 * scene.g.focal_distance;
  const testing::TestLightField lf = scene.light_field();
  // Only the four cameras it reads are loaded.
  LightFieldView four{lf.geometry, std::vector<const std::uint8_t*>(lf.images.size(), nullptr)};
  for (const int camera : scene_focus_cameras(lf.geometry))
    four.images[static_cast<std::size_t>(camera)] =
        lf.images[static_cast<std::size_t>(camera)].pixels.data();
  const std::optional<SceneFocus> found = estimate_scene_focus(four, {-6, 6});
  REQUIRE(found.has_value());
  CHECK(found->nearest == doctest::Approx(scene.depth).epsilon(0.02));
  CHECK(found->farthest == doctest::Approx(scene.depth).epsilon(0.02));
  CHECK(found->recommended_depth == doctest::Approx(scene.depth).epsilon(0.02));
  // Nothing loaded: nothing found.
  const LightFieldView none{lf.geometry,
                            std::vector<const std::uint8_t*>(lf.images.size(), nullptr)};
  CHECK_FALSE(estimate_scene_focus(none, {-6, 6}).has_value());
}

TEST_CASE("auto-focus skips what is not loaded and rejects an empty range") {
  const testing::TestLightField lf = testing::noise_light_field(testing::small_geometry(), 4);
  const SlabGeometry& g = lf.geometry;
  const Viewer viewer = default_viewer(g, {0.1, 0.2, 6}, 32, 32);
  LightFieldView nothing{g, std::vector<const std::uint8_t*>(lf.images.size(), nullptr)};
  const FocusResult none = auto_focus(nothing, viewer, {});
  CHECK(none.pixels == 0);
  CHECK(none.disparity == 0);
  FocusOptions bad;
  bad.range = {3, -3};
  CHECK_THROWS_WITH_AS(auto_focus(lf.view(), viewer, bad), doctest::Contains("range"), Error);
  bad.range = {0, std::numeric_limits<double>::infinity()};
  CHECK_THROWS_AS(auto_focus(lf.view(), viewer, bad), Error);
}

}  // namespace
}  // namespace lf
