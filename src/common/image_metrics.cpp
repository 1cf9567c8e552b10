#include "common/image_metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "common/error.h"

namespace lf {

ImageError compare_images(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height) {
    throw Error("cannot compare a " + std::to_string(a.width) + "x" + std::to_string(a.height) +
                " image with a " + std::to_string(b.width) + "x" + std::to_string(b.height) +
                " one");
  }
  ImageError e;
  if (a.pixels.empty()) return e;
  double sum_sq = 0, sum_abs = 0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i) {
    const int d = std::abs(int{a.pixels[i]} - int{b.pixels[i]});
    sum_sq += static_cast<double>(d) * d;
    sum_abs += d;
    e.max_abs = std::max(e.max_abs, d);
  }
  const double n = static_cast<double>(a.pixels.size());
  e.mse = sum_sq / n;
  e.mean_abs = sum_abs / n;
  e.psnr_db = e.mse == 0 ? std::numeric_limits<double>::infinity()
                         : 10.0 * std::log10(255.0 * 255.0 / e.mse);
  return e;
}

Image error_heat_map(const Image& a, const Image& b, int full_scale) {
  compare_images(a, b);  // size check
  Image out(a.width, a.height);
  // Piecewise-linear ramp: black, blue, red, yellow, white.
  constexpr double kStops[5][3] = {
      {0, 0, 0}, {0, 0, 200}, {220, 0, 0}, {255, 220, 0}, {255, 255, 255}};
  for (int y = 0; y < a.height; ++y) {
    for (int x = 0; x < a.width; ++x) {
      const Rgb8 p = a.at(x, y), q = b.at(x, y);
      const int d = std::max({std::abs(p.r - q.r), std::abs(p.g - q.g), std::abs(p.b - q.b)});
      const double f = std::min(1.0, static_cast<double>(d) / full_scale) * 4.0;
      const int i = std::min(3, static_cast<int>(f));
      const double w = f - i;
      const auto mix = [&](int c) {
        return static_cast<std::uint8_t>(
            std::lround(kStops[i][c] * (1 - w) + kStops[i + 1][c] * w));
      };
      out.set(x, y, {mix(0), mix(1), mix(2)});
    }
  }
  return out;
}

}  // namespace lf
