#include "acquire/grid_fit.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "common/error.h"

namespace lf {

PlanePoint GridFit::fitted(double j, double k) const {
  return {origin.x + j * step_j.x + k * step_k.x, origin.y + j * step_j.y + k * step_k.y};
}

PlanePoint GridFit::grid_coordinates(PlanePoint p) const {
  // Solve p - origin = j step_j + k step_k (Cramer's rule; the fit ensured a non-zero determinant).
  const double det = step_j.x * step_k.y - step_k.x * step_j.y;
  const double dx = p.x - origin.x, dy = p.y - origin.y;
  return {(dx * step_k.y - step_k.x * dy) / det, (step_j.x * dy - dx * step_j.y) / det};
}

GridFit fit_regular_grid(std::span<const GridSample> samples) {
  if (samples.size() < 3) throw Error("a grid fit needs at least three camera positions");
  // Least squares for x = o + j a + k b (and the same for y): the normal equations M [o a b] = r
  // with M = sum of [1 j k]^T [1 j k], the same matrix for both coordinates.
  double m[3][3] = {}, rx[3] = {}, ry[3] = {};
  for (const GridSample& s : samples) {
    const double basis[3] = {1.0, static_cast<double>(s.j), static_cast<double>(s.k)};
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) m[r][c] += basis[r] * basis[c];
      rx[r] += basis[r] * s.position.x;
      ry[r] += basis[r] * s.position.y;
    }
  }
  const auto det3 = [](const double a[3][3]) {
    return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
           a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
           a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
  };
  const double det = det3(m);
  const double scale = m[0][0] * m[1][1] * m[2][2];
  if (!(std::abs(det) > 1e-9 * scale)) {
    throw Error("the camera positions do not span a grid: all views are in one row or one column");
  }
  // Cramer's rule, column by column.
  const auto solve = [&](const double rhs[3], double out[3]) {
    for (int c = 0; c < 3; ++c) {
      double a[3][3];
      for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k) a[r][k] = k == c ? rhs[r] : m[r][k];
      }
      out[c] = det3(a) / det;
    }
  };
  double x[3], y[3];
  solve(rx, x);
  solve(ry, y);
  GridFit fit;
  fit.origin = {x[0], y[0]};
  fit.step_j = {x[1], y[1]};
  fit.step_k = {x[2], y[2]};
  fit.spacing_j = std::hypot(x[1], y[1]);
  fit.spacing_k = std::hypot(x[2], y[2]);
  const double cross = x[1] * y[2] - x[2] * y[1];
  if (!(std::abs(cross) > 1e-9 * fit.spacing_j * fit.spacing_k)) {
    throw Error(
        "the camera positions collapse the grid to a line: the rows and columns run parallel");
  }
  fit.angle_degrees =
      std::acos(
          std::clamp((x[1] * x[2] + y[1] * y[2]) / (fit.spacing_j * fit.spacing_k), -1.0, 1.0)) *
      180.0 / std::numbers::pi;
  double sum_sq = 0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const PlanePoint f = fit.fitted(samples[i].j, samples[i].k);
    const double r = std::hypot(samples[i].position.x - f.x, samples[i].position.y - f.y);
    sum_sq += r * r;
    if (r > fit.max_residual) {
      fit.max_residual = r;
      fit.worst = i;
    }
  }
  fit.rms_residual = std::sqrt(sum_sq / static_cast<double>(samples.size()));
  return fit;
}

}  // namespace lf
