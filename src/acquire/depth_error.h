// How far an estimated depth map is from the exact one, as the HCI 4D light field benchmark
// (Honauer et al. 2016) scores disparity: in pixels per camera step, over the pixels whose exact
// depth is finite, and separately near depth discontinuities and away from them.
#pragma once

#include <cstdint>
#include <span>

#include "render/geometry.h"

namespace lf {

// The HCI benchmark's BadPix threshold: a pixel whose disparity is off by more than this.
inline constexpr double kBadPixDisparity = 0.07;
// Exact disparities of 4-neighbouring pixels further apart than this are a discontinuity (a jump
// from a surface to one behind it; a smooth slope changes far less per pixel), as is a pixel beside
// one that sees nothing.
inline constexpr double kDiscontinuityDisparity = 0.5;
// Pixels within this many pixels (either axis) of a discontinuity count as near it.
inline constexpr int kDiscontinuityReach = 2;

// Sums over pixels of disparity errors (estimated minus exact, pixels per camera step).
struct DisparityErrorSums {
  std::uint64_t pixels = 0;
  double abs_sum = 0, squared_sum = 0;
  std::uint64_t bad = 0;  // |error| > kBadPixDisparity

  void add(double error);
  void add(const DisparityErrorSums& other);
  double mean_abs() const;  // 0 over no pixels, as are the others
  double rms() const;
  double bad_fraction() const;  // BadPix(0.07), a fraction of the pixels
};

struct DisparityError {
  DisparityErrorSums all, near_edges, away_from_edges;
  void add(const DisparityError& other);
};

// One camera's error: both maps S x T depth maps (render/depth_map.h) of `geometry`, compared as
// disparities. Pixels whose exact depth is +infinity are left out; an estimate of +infinity is the
// disparity du / ds. Throws lf::Error for maps of another size or values that are not depths.
DisparityError disparity_error(const SlabGeometry& geometry, std::span<const float> estimated_depth,
                               std::span<const float> exact_depth);

}  // namespace lf
