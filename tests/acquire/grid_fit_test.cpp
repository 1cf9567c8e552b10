#include "acquire/grid_fit.h"

#include <cmath>
#include <numbers>
#include <vector>

#include "common/error.h"
#include "testing/testing.h"

namespace lf {
namespace {

TEST_CASE("an exact grid fits with no residual, whatever its orientation") {
  // A 4 x 3 grid rotated by 30 degrees, spacing 2 along j and 3 along k, origin (10, -5).
  const double c = std::cos(std::numbers::pi / 6), s = std::sin(std::numbers::pi / 6);
  std::vector<GridSample> samples;
  for (int k = 0; k < 3; ++k) {
    for (int j = 0; j < 4; ++j)
      samples.push_back({j, k, {10 + 2 * j * c - 3 * k * s, -5 + 2 * j * s + 3 * k * c}});
  }
  const GridFit fit = fit_regular_grid(samples);
  CHECK(fit.origin.x == doctest::Approx(10));
  CHECK(fit.origin.y == doctest::Approx(-5));
  CHECK(fit.spacing_j == doctest::Approx(2));
  CHECK(fit.spacing_k == doctest::Approx(3));
  CHECK(fit.angle_degrees == doctest::Approx(90));
  CHECK(fit.rms_residual < 1e-9);
  CHECK(fit.max_residual < 1e-9);
  const PlanePoint g = fit.grid_coordinates(fit.fitted(1.25, 0.5));
  CHECK(g.x == doctest::Approx(1.25));
  CHECK(g.y == doctest::Approx(0.5));
}

TEST_CASE("a jittered grid: least-squares steps and the residual by hand") {
  // A 2 x 2 grid, spacing 1, with one camera off by (0.4, 0) and nothing else. The fit of
  // x = o + a j + b k to x = (0, 1.4, 0, 1) at (j,k) = (0,0), (1,0), (0,1), (1,1) is a = 1.2,
  // b = -0.2, o = 0.1: residuals -0.1, +0.1, +0.1, -0.1 along x, none along y.
  const std::vector<GridSample> samples = {
      {0, 0, {0, 0}}, {1, 0, {1.4, 0}}, {0, 1, {0, 1}}, {1, 1, {1, 1}}};
  const GridFit fit = fit_regular_grid(samples);
  CHECK(fit.step_j.x == doctest::Approx(1.2));
  CHECK(fit.step_k.x == doctest::Approx(-0.2));
  CHECK(fit.origin.x == doctest::Approx(0.1));
  CHECK(fit.step_k.y == doctest::Approx(1));
  CHECK(fit.rms_residual == doctest::Approx(0.1));
  CHECK(fit.max_residual == doctest::Approx(0.1));
  CHECK(fit.spacing_j == doctest::Approx(1.2));
  CHECK(fit.spacing_k == doctest::Approx(std::hypot(0.2, 1.0)));
  CHECK(fit.angle_degrees ==
        doctest::Approx(std::acos(-0.24 / (1.2 * std::hypot(0.2, 1.0))) * 180 / std::numbers::pi));
}

TEST_CASE("positions that do not determine a grid are refused") {
  CHECK_THROWS_WITH_AS(fit_regular_grid(std::vector<GridSample>{{0, 0, {0, 0}}, {1, 0, {1, 0}}}),
                       doctest::Contains("at least three"), Error);
  CHECK_THROWS_WITH_AS(
      fit_regular_grid(std::vector<GridSample>{{0, 0, {0, 0}}, {1, 0, {1, 0}}, {2, 0, {2, 0}}}),
      doctest::Contains("one row or one column"), Error);
  CHECK_THROWS_WITH_AS(fit_regular_grid(std::vector<GridSample>{
                           {0, 0, {0, 0}}, {1, 0, {1, 0}}, {0, 1, {2, 0}}, {1, 1, {3, 0}}}),
                       doctest::Contains("collapse the grid to a line"), Error);
}

}  // namespace
}  // namespace lf
