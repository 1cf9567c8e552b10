// Error measures between two images of the same size, over all three channels.
#pragma once

#include <limits>

#include "common/image.h"

namespace lf {

struct ImageError {
  double mse = 0;      // mean squared error per channel sample
  double psnr_db = 0;  // 10 log10(255^2 / mse); infinity for identical images
  int max_abs = 0;     // largest per-channel difference
  double mean_abs = 0;
};

// Throws lf::Error if the sizes differ.
ImageError compare_images(const Image& a, const Image& b);

// An error heat map: per pixel the largest channel difference, 0 black through blue, red and
// yellow to white at `full_scale` and above.
Image error_heat_map(const Image& a, const Image& b, int full_scale = 64);

}  // namespace lf
