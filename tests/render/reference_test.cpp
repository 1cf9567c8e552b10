// The reference interpolation against hand-computed cases of the thesis's equations.
#include "render/reference.h"

#include <map>
#include <tuple>

#include "fixture.h"
#include "testing/testing.h"

namespace lf {
namespace {

using Key = std::tuple<int, int, int, int>;  // j, k, x, y

std::map<Key, double> weights(const ReferenceSamples& s) {
  std::map<Key, double> out;
  for (int i = 0; i < s.count; ++i) {
    const ReferenceSample& r = s.samples[static_cast<std::size_t>(i)];
    out[{r.camera_j, r.camera_k, r.pixel_x, r.pixel_y}] += r.weight;
  }
  return out;
}

TEST_CASE("equation 4.1: nearest camera and nearest pixel, ties rounding up") {
  const SlabGeometry g = testing::small_geometry();
  const auto w = weights(reference_samples(g, Scheme::kNearest, {2.25, 1.5, 3.2, 7.7}));
  REQUIRE(w.size() == 1);
  CHECK(w.begin()->first == Key{2, 2, 3, 8});
  CHECK(w.begin()->second == 1.0);
}

TEST_CASE("equation 4.2: bilinear in (u,v), nearest in (s,t)") {
  const SlabGeometry g = testing::small_geometry();
  auto w = weights(reference_samples(g, Scheme::kUVBilinear, {2.25, 1.5, 3.2, 7.7}));
  REQUIRE(w.size() == 4);
  // mu^1 = u_{m+1} - u* weighs camera m: 0.75 for camera 2, 0.25 for camera 3.
  CHECK(w[{2, 1, 3, 8}] == doctest::Approx(0.75 * 0.5));
  CHECK(w[{3, 1, 3, 8}] == doctest::Approx(0.25 * 0.5));
  CHECK(w[{2, 2, 3, 8}] == doctest::Approx(0.75 * 0.5));
  CHECK(w[{3, 2, 3, 8}] == doctest::Approx(0.25 * 0.5));
}

TEST_CASE("equation 4.3: nearest in (u,v), bilinear in (s,t)") {
  const SlabGeometry g = testing::small_geometry();
  auto w = weights(reference_samples(g, Scheme::kSTBilinear, {2.25, 1.5, 3.2, 7.7}));
  REQUIRE(w.size() == 4);
  CHECK(w[{2, 2, 3, 7}] == doctest::Approx(0.8 * 0.3));
  CHECK(w[{2, 2, 4, 7}] == doctest::Approx(0.2 * 0.3));
  CHECK(w[{2, 2, 3, 8}] == doctest::Approx(0.8 * 0.7));
  CHECK(w[{2, 2, 4, 8}] == doctest::Approx(0.2 * 0.7));
}

TEST_CASE("equations 4.4-4.5: quadrilinear is the product of all four axes") {
  const SlabGeometry g = testing::small_geometry();
  const ReferenceSamples s = reference_samples(g, Scheme::kQuadrilinear, {2.25, 1.5, 3.2, 7.7});
  CHECK(s.count == 16);
  auto w = weights(s);
  CHECK(w[{3, 2, 4, 8}] == doctest::Approx(0.25 * 0.5 * 0.2 * 0.7));
  CHECK(w[{2, 1, 3, 7}] == doctest::Approx(0.75 * 0.5 * 0.8 * 0.3));
  double sum = 0;
  for (const auto& [key, weight] : w) sum += weight;
  CHECK(sum == doctest::Approx(1.0));
}

TEST_CASE("grid edges and corners: the last camera and the border half-pixels") {
  const SlabGeometry g = testing::small_geometry();
  const double last_u = g.cameras_u - 1, last_v = g.cameras_v - 1;
  // u* exactly on the last camera: the cell below it, all weight on the last camera.
  auto w = weights(reference_samples(g, Scheme::kUVBilinear, {last_u, last_v, 0, 0}));
  CHECK(w[{g.cameras_u - 1, g.cameras_v - 1, 0, 0}] == doctest::Approx(1.0));
  CHECK(w[{g.cameras_u - 2, g.cameras_v - 2, 0, 0}] == 0.0);
  // The first camera, exactly.
  w = weights(reference_samples(g, Scheme::kUVBilinear, {0, 0, 0, 0}));
  CHECK(w[{0, 0, 0, 0}] == doctest::Approx(1.0));
  // Border half-pixels take the border pixel in both nearest and bilinear.
  w = weights(reference_samples(g, Scheme::kSTBilinear, {0, 0, -0.4, g.image_height - 0.6}));
  CHECK(w[{0, 0, 0, g.image_height - 1}] == doctest::Approx(1.0));
  w = weights(reference_samples(g, Scheme::kNearest, {0, 0, g.image_width - 0.5, -0.5}));
  REQUIRE(w.size() == 1);
  CHECK(w.begin()->first == Key{0, 0, g.image_width - 1, 0});
}

}  // namespace
}  // namespace lf
