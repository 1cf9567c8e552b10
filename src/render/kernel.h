// Internal to src/render (and its tests): the fast path's per-frame plan and per-pixel taps,
// shared by the renderer and the footprint so both make exactly the same decisions, in the same
// float arithmetic, for every pixel.
//
// For raster pixel (x, y) the viewer's ray direction d is affine in (x, y), and each slab
// coordinate (grid_u, grid_v, pixel_x, pixel_y) is N(x, y) / d_z for an affine numerator N.
// The plan holds those affine forms, computed once per frame in double precision; a row
// evaluates them in float at each x (base + x * slope, no accumulated stepping error) and
// divides once per pixel.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "render/geometry.h"
#include "render/scheme.h"

namespace lf::detail {

// Interpolation weights below this are dropped and given to the neighbour: at most 255/1024 of
// a level per pixel, and a ray exactly on a camera or pixel centre then reads one image or pixel
// instead of two.
inline constexpr float kWeightSnap = 1.0f / 1024.0f;

struct Affine {
  double c0 = 0, cx = 0, cy = 0;
  double at(double x, double y) const { return c0 + cx * x + cy * y; }
};

struct FramePlan {
  int width = 0, height = 0;        // output raster
  int cameras_u = 0, cameras_v = 0;  // U, V
  int image_width = 0, image_height = 0;  // S, T
  Affine dz, grid_u, grid_v, pixel_x, pixel_y;  // numerators over dz
};

FramePlan make_frame_plan(const SlabGeometry& geometry, const Viewer& viewer);

// One row of the plan in float: value(x) = base + slope * x.
struct RowForms {
  float dz_base, dz_slope;
  float u_base, u_slope, v_base, v_slope;
  float x_base, x_slope, y_base, y_slope;
};

inline RowForms row_forms(const FramePlan& plan, int y) {
  const auto base = [y](const Affine& a) { return static_cast<float>(a.c0 + a.cy * y); };
  const auto slope = [](const Affine& a) { return static_cast<float>(a.cx); };
  return {base(plan.dz), slope(plan.dz),      base(plan.grid_u),  slope(plan.grid_u),
          base(plan.grid_v), slope(plan.grid_v), base(plan.pixel_x), slope(plan.pixel_x),
          base(plan.pixel_y), slope(plan.pixel_y)};
}

// Slab coordinates of a run of pixels of one row; `inside` is 0 for rays that miss the slab.
inline constexpr int kChunk = 64;
struct ChunkCoords {
  float u[kChunk], v[kChunk], x[kChunk], y[kChunk];
  int inside[kChunk];
};

// Written as one flat loop of float arithmetic so the compiler vectorises it.
// The slab's edges are widened by a few float rounding errors (edge_slack), so that a ray
// exactly on the first or last camera, or on the focal rectangle's border, is inside whatever
// the float arithmetic rounds to; the taps clamp such coordinates onto the edge.
inline float edge_slack(int n) { return std::max(1e-5f, 1e-6f * static_cast<float>(n)); }

inline void chunk_coords(const FramePlan& plan, const RowForms& r, int x0, int n, ChunkCoords& out) {
  const float slack_u = edge_slack(plan.cameras_u), slack_v = edge_slack(plan.cameras_v);
  const float slack_x = edge_slack(plan.image_width), slack_y = edge_slack(plan.image_height);
  const float min_u = -slack_u, max_u = static_cast<float>(plan.cameras_u - 1) + slack_u;
  const float min_v = -slack_v, max_v = static_cast<float>(plan.cameras_v - 1) + slack_v;
  const float min_x = -0.5f - slack_x, max_x = static_cast<float>(plan.image_width) - 0.5f + slack_x;
  const float min_y = -0.5f - slack_y, max_y = static_cast<float>(plan.image_height) - 0.5f + slack_y;
  for (int i = 0; i < n; ++i) {
    const float xf = static_cast<float>(x0 + i);
    const float dz = r.dz_base + r.dz_slope * xf;
    const float inv = 1.0f / dz;
    const float u = (r.u_base + r.u_slope * xf) * inv;
    const float v = (r.v_base + r.v_slope * xf) * inv;
    const float px = (r.x_base + r.x_slope * xf) * inv;
    const float py = (r.y_base + r.y_slope * xf) * inv;
    out.u[i] = u;
    out.v[i] = v;
    out.x[i] = px;
    out.y[i] = py;
    // NaN compares false, so a degenerate ray is outside too.
    out.inside[i] = (dz < 0.0f) & (u >= min_u) & (u <= max_u) & (v >= min_v) & (v <= max_v) &
                    (px >= min_x) & (px <= max_x) & (py >= min_y) & (py <= max_y);
  }
}

// Up to two taps along one axis; weights are non-zero.
struct AxisTaps {
  int count;
  int index[2];
  float weight[2];
};

// Nearest index to c, ties rounding up; c lies within the (slightly widened) slab.
inline AxisTaps nearest_taps(float c, int n) {
  return {1, {std::clamp(static_cast<int>(std::floor(c + 0.5f)), 0, n - 1), 0}, {1.0f, 0.0f}};
}

// Linear between m and m+1; c is clamped to [0, n-1] first (the focal rectangle's border
// half-pixels take the border pixel), and a weight under kWeightSnap is dropped.
inline AxisTaps linear_taps(float c, int n) {
  c = std::clamp(c, 0.0f, static_cast<float>(n - 1));
  const int m = std::min(static_cast<int>(c), n - 2);
  const float f = c - static_cast<float>(m);
  if (f < kWeightSnap) return {1, {m, 0}, {1.0f, 0.0f}};
  if (f > 1.0f - kWeightSnap) return {1, {m + 1, 0}, {1.0f, 0.0f}};
  return {2, {m, m + 1}, {1.0f - f, f}};
}

template <bool Linear>
inline AxisTaps axis_taps(float c, int n) {
  if constexpr (Linear) {
    return linear_taps(c, n);
  } else {
    return nearest_taps(c, n);
  }
}

// Iterates over one row's covered pixels: calls background(x) for rays that miss the slab and
// pixel(x, u, v, s, t) with the four axes' taps otherwise. Both renderer and footprint go
// through here.
template <Scheme S, class Background, class Pixel>
inline void for_each_pixel_in_row(const FramePlan& plan, int y, Background&& background,
                                  Pixel&& pixel) {
  constexpr bool kUvLinear = bilinear_in_uv(S);
  constexpr bool kStLinear = bilinear_in_st(S);
  const RowForms forms = row_forms(plan, y);
  ChunkCoords c;
  for (int x0 = 0; x0 < plan.width; x0 += kChunk) {
    const int n = std::min(kChunk, plan.width - x0);
    chunk_coords(plan, forms, x0, n, c);
    for (int i = 0; i < n; ++i) {
      if (!c.inside[i]) {
        background(x0 + i);
        continue;
      }
      pixel(x0 + i, axis_taps<kUvLinear>(c.u[i], plan.cameras_u),
            axis_taps<kUvLinear>(c.v[i], plan.cameras_v),
            axis_taps<kStLinear>(c.x[i], plan.image_width),
            axis_taps<kStLinear>(c.y[i], plan.image_height));
    }
  }
}

// Calls f.template operator()<S>() with the scheme as a compile-time constant.
template <class F>
inline void dispatch_scheme(Scheme scheme, F&& f) {
  switch (scheme) {
    case Scheme::kNearest: f.template operator()<Scheme::kNearest>(); break;
    case Scheme::kUVBilinear: f.template operator()<Scheme::kUVBilinear>(); break;
    case Scheme::kSTBilinear: f.template operator()<Scheme::kSTBilinear>(); break;
    case Scheme::kQuadrilinear: f.template operator()<Scheme::kQuadrilinear>(); break;
  }
}

}  // namespace lf::detail
