#include "render/geometry.h"

#include <cmath>
#include <limits>

#include "common/error.h"
#include "fixture.h"
#include "testing/testing.h"

namespace lf {
namespace {

TEST_CASE("camera grid and focal rectangle are centred on the axis") {
  const SlabGeometry g = testing::small_geometry();
  const Vec3 first = g.camera_position(0, 0),
             last = g.camera_position(g.cameras_u - 1, g.cameras_v - 1);
  CHECK(first.x == doctest::Approx(-last.x));
  CHECK(first.y == doctest::Approx(-last.y));
  CHECK(last.x - first.x == doctest::Approx((g.cameras_u - 1) * g.camera_spacing_u));
  CHECK(first.z == 0);
  // Raster (0,0) is the top-left pixel: smallest s, largest t.
  const Vec3 top_left = g.focal_point(0, 0);
  CHECK(top_left.x == doctest::Approx(g.s0() + 0.5 * g.pixel_pitch_s));
  CHECK(top_left.y == doctest::Approx(-g.t0() - 0.5 * g.pixel_pitch_t));
  CHECK(top_left.z == -g.focal_distance);
  const Vec3 bottom_right = g.focal_point(g.image_width - 1, g.image_height - 1);
  CHECK(bottom_right.x == doctest::Approx(-top_left.x));
  CHECK(bottom_right.y == doctest::Approx(-top_left.y));
  CHECK(g.camera_index(2, 3) == 3 * g.cameras_u + 2);
}

TEST_CASE("thesis viewpoints map the grid's half extent to 1 and D to 1") {
  const SlabGeometry g = testing::small_geometry();
  const Vec3 corner = eye_from_thesis_viewpoint(g, 1, -1, 4);
  CHECK(corner.x == doctest::Approx(g.camera_position(g.cameras_u - 1, 0).x));
  CHECK(corner.y == doctest::Approx(g.camera_position(g.cameras_u - 1, 0).y));
  CHECK(corner.z == doctest::Approx(4 * g.focal_distance));
  const Vec3 back =
      thesis_viewpoint_from_eye(g, eye_from_thesis_viewpoint(g, -0.649806, -0.375056, 4));
  CHECK(back.x == doctest::Approx(-0.649806));
  CHECK(back.y == doctest::Approx(-0.375056));
  CHECK(back.z == doctest::Approx(4));
}

TEST_CASE("the default viewer's centre ray meets both planes at their centres") {
  const SlabGeometry g = testing::small_geometry();
  const Viewer v = default_viewer(g, {0, 0, 10}, 9, 9);
  SlabHit hit;
  REQUIRE(intersect_slab(g, viewer_ray(v, 4, 4), hit));
  CHECK(hit.grid_u == doctest::Approx((g.cameras_u - 1) / 2.0));
  CHECK(hit.grid_v == doctest::Approx((g.cameras_v - 1) / 2.0));
  CHECK(hit.pixel_x == doctest::Approx((g.image_width - 1) / 2.0));
  CHECK(hit.pixel_y == doctest::Approx((g.image_height - 1) / 2.0));
  // With the fitting field of view the top row's centre ray meets the focal plane half a
  // pixel row below its top edge.
  const Viewer fit = default_viewer(g, {0, 0, 10}, g.image_width, g.image_height);
  intersect_slab(g, viewer_ray(fit, 0, 0), hit);
  CHECK(hit.pixel_y == doctest::Approx(0.0).epsilon(1e-9));
}

TEST_CASE("rays from a point through a camera centre hit that camera exactly") {
  const SlabGeometry g = testing::small_geometry();
  const Vec3 eye{0.3, -0.2, 5};
  const Vec3 camera = g.camera_position(3, 1);
  SlabHit hit;
  REQUIRE(intersect_slab(g, Ray{eye, camera - eye}, hit));
  CHECK(hit.grid_u == doctest::Approx(3));
  CHECK(hit.grid_v == doctest::Approx(1));
}

TEST_CASE("rays that travel away, run parallel or leave the slab miss it") {
  const SlabGeometry g = testing::small_geometry();
  SlabHit hit;
  CHECK_FALSE(intersect_slab(g, Ray{{0, 0, 5}, {0, 0, 1}}, hit));
  CHECK_FALSE(intersect_slab(g, Ray{{0, 0, 5}, {1, 0, 0}}, hit));
  CHECK_FALSE(intersect_slab(g, Ray{{100, 0, 5}, {0, 0, -1}}, hit));
}

TEST_CASE("invalid viewers are rejected with a message saying what is wrong") {
  const SlabGeometry g = testing::small_geometry();
  const Viewer good = default_viewer(g, {0, 0, 10}, 8, 8);
  const auto with = [&](auto change) {
    Viewer v = good;
    change(v);
    return v;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN(),
               inf = std::numeric_limits<double>::infinity();
  CHECK_NOTHROW(validate(g, good));
  CHECK_THROWS_WITH_AS(validate(g, with([&](Viewer& v) { v.eye.x = nan; })),
                       "eye position is not finite", Error);
  CHECK_THROWS_WITH_AS(validate(g, with([&](Viewer& v) { v.look_at.z = inf; })),
                       "look-at point is not finite", Error);
  CHECK_THROWS_WITH_AS(validate(g, with([&](Viewer& v) { v.up.y = nan; })),
                       "up vector is not finite", Error);
  CHECK_THROWS_WITH_AS(validate(g, with([&](Viewer& v) { v.fov_y_degrees = nan; })),
                       "field of view is not finite", Error);
  CHECK_THROWS_WITH_AS(validate(g, with([&](Viewer& v) { v.fov_y_degrees = 0; })),
                       doctest::Contains("outside (0, 179]"), Error);
  CHECK_THROWS_WITH_AS(validate(g, with([&](Viewer& v) { v.fov_y_degrees = 180; })),
                       doctest::Contains("outside (0, 179]"), Error);
  CHECK_THROWS_WITH_AS(validate(g, with([&](Viewer& v) { v.width = 0; })),
                       doctest::Contains("out of range"), Error);
  CHECK_THROWS_WITH_AS(validate(g, with([&](Viewer& v) { v.height = kMaxViewSize + 1; })),
                       doctest::Contains("out of range"), Error);
  CHECK_THROWS_WITH_AS(validate(g, with([&](Viewer& v) { v.eye.z = -g.focal_distance; })),
                       doctest::Contains("not in front of the focal plane"), Error);
  CHECK_THROWS_WITH_AS(validate(g, with([&](Viewer& v) { v.look_at = v.eye; })),
                       "look-at point coincides with the eye", Error);
  CHECK_THROWS_WITH_AS(validate(g, with([&](Viewer& v) {
                                  v.up = {0, 0, 0};
                                })),
                       "up vector is zero", Error);
  CHECK_THROWS_WITH_AS(validate(g, with([&](Viewer& v) {
                                  v.up = {0, 0, 1};
                                })),
                       "up vector is parallel to the viewing direction", Error);
  CHECK_THROWS_WITH_AS(validate(g, with([&](Viewer& v) { v.eye.x = 2e7; })),
                       doctest::Contains("within +-1e7"), Error);
  CHECK_THROWS_WITH_AS(validate(g, with([&](Viewer& v) { v.shift_y = nan; })),
                       "lens shift is not finite", Error);
  CHECK_THROWS_WITH_AS(validate(g, with([&](Viewer& v) { v.shift_x = 2e3; })),
                       "lens shift must be within +-1000", Error);
}

TEST_CASE("a camera's view sends each pixel's ray through that pixel's focal-plane centre") {
  SlabGeometry g = testing::small_geometry();
  g.pixel_pitch_t = g.pixel_pitch_s;
  for (const Vec3 eye : {g.camera_position(0, 0), g.camera_position(4, 2), Vec3{0.37, -0.81, 0},
                         Vec3{-0.5, 0.2, 1.5}}) {
    CAPTURE(eye.x);
    CAPTURE(eye.z);
    const Viewer v = camera_viewer(g, eye);
    CHECK(v.width == g.image_width);
    CHECK(v.height == g.image_height);
    for (const auto& [x, y] : {std::pair{0, 0}, std::pair{23, 19}, std::pair{7, 12}}) {
      const Ray ray = viewer_ray(v, x, y);
      const Vec3 target = g.focal_point(x, y);
      const double lambda = (target.z - ray.origin.z) / ray.direction.z;
      CHECK(ray.origin.x + lambda * ray.direction.x == doctest::Approx(target.x).epsilon(1e-12));
      CHECK(ray.origin.y + lambda * ray.direction.y == doctest::Approx(target.y).epsilon(1e-12));
    }
  }
  CHECK_THROWS_WITH_AS(camera_viewer(testing::small_geometry(), {0, 0, 0}),
                       doctest::Contains("square pixels"), Error);
  CHECK_THROWS_WITH_AS(camera_viewer(g, {0, 0, -g.focal_distance}),
                       doctest::Contains("not in front of the focal plane"), Error);
}

TEST_CASE("invalid geometries are rejected") {
  SlabGeometry g = testing::small_geometry();
  g.cameras_u = 1;
  CHECK_THROWS_WITH_AS(validate(g), doctest::Contains("camera grid 1x4"), Error);
  g = testing::small_geometry();
  g.pixel_pitch_s = -1;
  CHECK_THROWS_WITH_AS(validate(g), "pixel pitch must be positive and finite", Error);
  g = testing::small_geometry();
  g.focal_distance = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH_AS(validate(g), "focal distance must be positive and finite", Error);
}

}  // namespace
}  // namespace lf
