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

#include <cstddef>
#include <cstdint>

#include "render/geometry.h"
#include "render/isa_namespace.h"
#include "render/scheme.h"

// The data the renderer, the footprint and the vector loops exchange: plain types, shared by every
// instruction set's code (isa_namespace.h says why their functions are not).
namespace lf::detail {

// Interpolation weights are fixed point: an axis's weight is the exact (float) weight rounded to
// the nearest multiple of 1/kWeightOne. A weight that rounds to zero is dropped and its tap not
// read (at most 255/2048 of a level per axis), so a ray exactly on a camera or pixel centre reads
// one image or pixel instead of two. Sums of products of these weights and 8-bit samples are exact
// integers, so every instruction set and summation order gives the same pixels.
inline constexpr int kWeightBits = 10;
inline constexpr int kWeightOne = 1 << kWeightBits;

struct Affine {
  double c0 = 0, cx = 0, cy = 0;
};

struct FramePlan {
  int width = 0, height = 0;                    // output raster
  int cameras_u = 0, cameras_v = 0;             // U, V
  int image_width = 0, image_height = 0;        // S, T
  Affine dz, grid_u, grid_v, pixel_x, pixel_y;  // numerators over dz, times kCoordinateUnit
};

FramePlan make_frame_plan(const SlabGeometry& geometry, const Viewer& viewer);

// One row of the plan in float: value(x) = base + slope * x.
struct RowForms {
  float dz_base, dz_slope;
  float u_base, u_slope, v_base, v_slope;
  float x_base, x_slope, y_base, y_slope;
};

inline constexpr int kChunk = 128;  // pixels whose taps are computed together

// The taps of a run of pixels, one array per quantity so that the loop computing them vectorises.
// `inside` is 0 for pixels whose ray misses the slab. Per axis (u, v: camera columns and rows;
// s, t: raster columns and rows of the camera image) a pixel has a first tap index and, on a
// linear axis, a second tap index and the second tap's weight w in 1/kWeightOne units; the first
// weighs kWeightOne - w. A linear axis with one tap has w = 0 and both indices equal, so code that
// always reads both taps reads the first one twice, never a pixel outside the footprint. A nearest
// axis has only the first index (the other arrays are not written). Entries of pixels outside the
// slab are valid indices (the renderer ignores them).
struct ChunkTaps {
  int inside[kChunk];
  int u0[kChunk], u1[kChunk], wu[kChunk];
  int v0[kChunk], v1[kChunk], wv[kChunk];
  int s0[kChunk], s1[kChunk], ws[kChunk];
  int t0[kChunk], t1[kChunk], wt[kChunk];
};

// The plan's coordinates come in units of 1/kCoordinateUnit of an index: the forms carry that
// factor, a power of two, so the float values are exactly kCoordinateUnit times what unscaled forms
// would give, and truncating them finds the half-unit each lies in without any float addition.
inline constexpr int kCoordinateUnit = 2 * kWeightOne;

// One pixel's taps along one axis, for code that walks them one by one; weights are non-zero.
struct AxisTaps {
  int count;
  int index[2];
  float weight[2];
};

}  // namespace lf::detail

// The code over those types, compiled separately for each instruction set (isa_namespace.h).
namespace lf::detail::inline LF_RENDER_ISA {

inline RowForms row_forms(const FramePlan& plan, int y) {
  const auto base = [y](const Affine& a) { return static_cast<float>(a.c0 + a.cy * y); };
  const auto slope = [](const Affine& a) { return static_cast<float>(a.cx); };
  return {base(plan.dz),      slope(plan.dz),     base(plan.grid_u),  slope(plan.grid_u),
          base(plan.grid_v),  slope(plan.grid_v), base(plan.pixel_x), slope(plan.pixel_x),
          base(plan.pixel_y), slope(plan.pixel_y)};
}

// The slab's edges are widened by a few float rounding errors (edge_slack, in index units), so that
// a ray exactly on the first or last camera, or on the focal rectangle's border, is inside whatever
// the float arithmetic rounds to; the taps clamp such coordinates onto the edge.
inline float edge_slack(int n) {
  const float relative = 1e-6f * static_cast<float>(n);
  return relative > 1e-5f ? relative : 1e-5f;
}

// One axis's taps from its coordinate c (exact multiple of 1/kCoordinateUnit index units, in the
// widened slab). Nearest: index floor(c + 1/2) (ties round up), clamped to the axis. Linear:
// q = floor(c kWeightOne + 1/2), the coordinate rounded to 1/kWeightOne, clamped to
// [0, (n-1) kWeightOne] (the focal rectangle's border half-pixels take the border pixel); the first
// tap is q's integer part, the second tap's weight its fraction, and a zero fraction leaves one tap
// (a weight that rounded to 0 or to a whole). Both are exact: floor((floor(2x) + 1) / 2) =
// floor(x + 1/2). Truncation stands in for floor, differing only on negative values, which the
// clamps map to index 0 either way. Integer clamps and bit arithmetic rather than float
// comparisons and selects, so that the loop around it vectorises.
template <bool Linear>
inline void axis_tap(float c, int last, int i, int* first, int* second, int* weight) {
  const int half_units = static_cast<int>(c);
  const int r = Linear ? (half_units + 1) >> 1 : (half_units + kWeightOne) >> (kWeightBits + 1);
  const int low = r > 0 ? r : 0;
  const int q = low < last ? low : last;
  if constexpr (Linear) {
    const int w = q & (kWeightOne - 1);
    first[i] = q >> kWeightBits;
    second[i] = (q >> kWeightBits) + ((w + kWeightOne - 1) >> kWeightBits);
    weight[i] = w;
  } else {
    first[i] = q;
  }
}

// The taps of pixels x0 .. x0+n-1 of a row: what renderer and footprint both decide from. One flat
// loop, so the compiler vectorises it: per pixel the four slab coordinates (one division), whether
// the ray meets the slab, and each axis's taps.
template <Scheme S>
inline void chunk_taps(const FramePlan& plan, const RowForms& r, int x0, int n, ChunkTaps& t) {
  constexpr bool kUvLinear = bilinear_in_uv(S);
  constexpr bool kStLinear = bilinear_in_st(S);
  constexpr float kUnit = static_cast<float>(kCoordinateUnit);
  const float slack_u = edge_slack(plan.cameras_u), slack_v = edge_slack(plan.cameras_v);
  const float slack_x = edge_slack(plan.image_width), slack_y = edge_slack(plan.image_height);
  const float min_u = -slack_u * kUnit,
              max_u = (static_cast<float>(plan.cameras_u - 1) + slack_u) * kUnit;
  const float min_v = -slack_v * kUnit,
              max_v = (static_cast<float>(plan.cameras_v - 1) + slack_v) * kUnit;
  const float min_x = (-0.5f - slack_x) * kUnit,
              max_x = (static_cast<float>(plan.image_width) - 0.5f + slack_x) * kUnit;
  const float min_y = (-0.5f - slack_y) * kUnit,
              max_y = (static_cast<float>(plan.image_height) - 0.5f + slack_y) * kUnit;
  const auto last = [](bool linear, int count) {
    return linear ? (count - 1) * kWeightOne : count - 1;
  };
  const int last_u = last(kUvLinear, plan.cameras_u), last_v = last(kUvLinear, plan.cameras_v);
  const int last_s = last(kStLinear, plan.image_width), last_t = last(kStLinear, plan.image_height);
  for (int i = 0; i < n; ++i) {
    const float xf = static_cast<float>(x0 + i);
    const float dz = r.dz_base + r.dz_slope * xf;
    const float inv = 1.0f / dz;
    const float u = (r.u_base + r.u_slope * xf) * inv;
    const float v = (r.v_base + r.v_slope * xf) * inv;
    const float px = (r.x_base + r.x_slope * xf) * inv;
    const float py = (r.y_base + r.y_slope * xf) * inv;
    // NaN compares false, so a degenerate ray is outside too.
    const int inside = (dz < 0.0f) & (u >= min_u) & (u <= max_u) & (v >= min_v) & (v <= max_v) &
                       (px >= min_x) & (px <= max_x) & (py >= min_y) & (py <= max_y);
    t.inside[i] = inside;
    // Rays outside take coordinates 0, so that no infinity or NaN is ever converted to an integer.
    axis_tap<kUvLinear>(inside != 0 ? u : 0.0f, last_u, i, t.u0, t.u1, t.wu);
    axis_tap<kUvLinear>(inside != 0 ? v : 0.0f, last_v, i, t.v0, t.v1, t.wv);
    axis_tap<kStLinear>(inside != 0 ? px : 0.0f, last_s, i, t.s0, t.s1, t.ws);
    axis_tap<kStLinear>(inside != 0 ? py : 0.0f, last_t, i, t.t0, t.t1, t.wt);
  }
}

template <bool Linear>
inline AxisTaps axis_at(const int* first, const int* second, const int* weight, int i) {
  constexpr float kUnit = 1.0f / static_cast<float>(kWeightOne);
  const int w = Linear ? weight[i] : 0;
  if (w == 0) return {1, {first[i], 0}, {1.0f, 0.0f}};
  return {2,
          {first[i], second[i]},
          {static_cast<float>(kWeightOne - w) * kUnit, static_cast<float>(w) * kUnit}};
}

// Iterates over one row's pixels: calls background(x) for rays that miss the slab and
// pixel(x, u, v, s, t) with the four axes' taps otherwise, one tap at a time: what the frame cost
// and the tests walk (the renderer and the footprint read the chunk's arrays themselves).
template <Scheme S, class Background, class Pixel>
inline void for_each_pixel_in_row(const FramePlan& plan, int y, Background&& background,
                                  Pixel&& pixel) {
  constexpr bool kUvLinear = bilinear_in_uv(S);
  constexpr bool kStLinear = bilinear_in_st(S);
  const RowForms forms = row_forms(plan, y);
  ChunkTaps t;
  for (int x0 = 0; x0 < plan.width; x0 += kChunk) {
    const int n = plan.width - x0 < kChunk ? plan.width - x0 : kChunk;
    chunk_taps<S>(plan, forms, x0, n, t);
    for (int i = 0; i < n; ++i) {
      if (!t.inside[i]) {
        background(x0 + i);
        continue;
      }
      pixel(x0 + i, axis_at<kUvLinear>(t.u0, t.u1, t.wu, i),
            axis_at<kUvLinear>(t.v0, t.v1, t.wv, i), axis_at<kStLinear>(t.s0, t.s1, t.ws, i),
            axis_at<kStLinear>(t.t0, t.t1, t.wt, i));
    }
  }
}

// Calls f.template operator()<S>() with the scheme as a compile-time constant.
template <class F>
inline void dispatch_scheme(Scheme scheme, F&& f) {
  switch (scheme) {
    case Scheme::kNearest:
      f.template operator()<Scheme::kNearest>();
      break;
    case Scheme::kUVBilinear:
      f.template operator()<Scheme::kUVBilinear>();
      break;
    case Scheme::kSTBilinear:
      f.template operator()<Scheme::kSTBilinear>();
      break;
    case Scheme::kQuadrilinear:
      f.template operator()<Scheme::kQuadrilinear>();
      break;
  }
}

// Calls pixel(u, v, s, t) with the four axes' taps of every pixel of the frame whose ray meets the
// slab: what the footprint and the frame cost walk.
template <class Pixel>
inline void for_each_covered_pixel(const FramePlan& plan, Scheme scheme, Pixel&& pixel) {
  dispatch_scheme(scheme, [&]<Scheme S>() {
    for (int y = 0; y < plan.height; ++y) {
      for_each_pixel_in_row<S>(
          plan, y, [](int) {},
          [&](int, const AxisTaps& u, const AxisTaps& v, const AxisTaps& s, const AxisTaps& t) {
            pixel(u, v, s, t);
          });
    }
  });
}

}  // namespace lf::detail::inline LF_RENDER_ISA
