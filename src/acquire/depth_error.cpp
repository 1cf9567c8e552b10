#include "acquire/depth_error.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "render/depth_map.h"

namespace lf {

void DisparityErrorSums::add(double error) {
  ++pixels;
  abs_sum += std::abs(error);
  squared_sum += error * error;
  if (std::abs(error) > kBadPixDisparity) ++bad;
}

void DisparityErrorSums::add(const DisparityErrorSums& o) {
  pixels += o.pixels;
  abs_sum += o.abs_sum;
  squared_sum += o.squared_sum;
  bad += o.bad;
}

double DisparityErrorSums::mean_abs() const {
  return pixels ? abs_sum / static_cast<double>(pixels) : 0.0;
}

double DisparityErrorSums::rms() const {
  return pixels ? std::sqrt(squared_sum / static_cast<double>(pixels)) : 0.0;
}

double DisparityErrorSums::bad_fraction() const {
  return pixels ? static_cast<double>(bad) / static_cast<double>(pixels) : 0.0;
}

void DisparityError::add(const DisparityError& o) {
  all.add(o.all);
  near_edges.add(o.near_edges);
  away_from_edges.add(o.away_from_edges);
}

DisparityError disparity_error(const SlabGeometry& g, std::span<const float> estimated_depth,
                               std::span<const float> exact_depth) {
  // disparity_map_from_depth checks both maps' sizes and values.
  const std::vector<float> estimate = disparity_map_from_depth(g, estimated_depth);
  const std::vector<float> exact = disparity_map_from_depth(g, exact_depth);
  const int width = g.image_width, height = g.image_height;
  const auto at = [&](int x, int y) {
    return static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
           static_cast<std::size_t>(x);
  };
  const auto finite = [&](std::size_t i) { return std::isfinite(exact_depth[i]); };

  // Both pixels of every jump between 4-neighbours, then grown by the reach (a square).
  std::vector<std::uint8_t> jump(exact.size(), 0);
  const auto mark = [&](std::size_t a, std::size_t b) {
    const bool fa = finite(a), fb = finite(b);
    if (fa != fb ||
        (fa && std::abs(static_cast<double>(exact[a]) - exact[b]) > kDiscontinuityDisparity)) {
      jump[a] = jump[b] = 1;
    }
  };
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      if (x + 1 < width) mark(at(x, y), at(x + 1, y));
      if (y + 1 < height) mark(at(x, y), at(x, y + 1));
    }
  }
  std::vector<std::uint8_t> near(exact.size(), 0);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      if (!jump[at(x, y)]) continue;
      for (int yy = std::max(0, y - kDiscontinuityReach);
           yy <= std::min(height - 1, y + kDiscontinuityReach); ++yy) {
        for (int xx = std::max(0, x - kDiscontinuityReach);
             xx <= std::min(width - 1, x + kDiscontinuityReach); ++xx) {
          near[at(xx, yy)] = 1;
        }
      }
    }
  }

  DisparityError e;
  for (std::size_t i = 0; i < exact.size(); ++i) {
    if (!finite(i)) continue;
    const double error = static_cast<double>(estimate[i]) - exact[i];
    e.all.add(error);
    (near[i] ? e.near_edges : e.away_from_edges).add(error);
  }
  return e;
}

}  // namespace lf
