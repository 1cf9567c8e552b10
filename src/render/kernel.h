// Internal to src/render (and its tests): the fast path's per-frame plan and per-pixel taps,
// shared by the renderer and the footprint so both make exactly the same decisions, in the same
// float arithmetic, for every pixel.
//
// For raster pixel (x, y) the viewer's ray direction d is affine in (x, y), and each slab
// coordinate (grid_u, grid_v, pixel_x, pixel_y) is N(x, y) / d_z for an affine numerator N.
// The plan holds those affine forms, computed once per frame in double precision; a row
// evaluates them in float at each x (base + x * slope, no accumulated stepping error) and
// divides once per pixel, skipping the per-pixel tests and clamps over the span of pixels that
// certainly need none (row_forms).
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
  // A moved focal plane (geometry.h's FocalShear, in float): camera column j's samples are at
  // pixel_x + (j kCoordinateUnit - grid_u) shear_x, camera row k's at pixel_y + (k kCoordinateUnit
  // - grid_v) shear_y, all in coordinate units. `refocused` unless both are zero; the loops take
  // the per-camera taps only then.
  float shear_x = 0, shear_y = 0;
  bool refocused = false;
};

FramePlan make_frame_plan(const SlabGeometry& geometry, const Viewer& viewer);

// One row of the plan in float: value(x) = base + slope * x; and per axis (u, v, x, y: 0-3) the
// pixels [interior_begin, interior_end) of the row that are interior for it with the taps of
// `scheme` (row_forms says what that means; empty when begin >= end).
struct RowForms {
  float dz_base, dz_slope;
  float u_base, u_slope, v_base, v_slope;
  float x_base, x_slope, y_base, y_slope;
  float shear_x, shear_y;  // the plan's
  Scheme scheme;
  int interior_begin[4], interior_end[4];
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
//
// The s taps are camera column u0's and the t taps camera row v0's. In a refocused plan each camera
// column and row has its own: then, on a linear (u,v) axis, sb* are column u1's s taps and tb* row
// v1's t taps (equal to the first ones where the axis has one tap); otherwise they are not written.
struct ChunkTaps {
  int inside[kChunk];
  int u0[kChunk], u1[kChunk], wu[kChunk];
  int v0[kChunk], v1[kChunk], wv[kChunk];
  int s0[kChunk], s1[kChunk], ws[kChunk];
  int t0[kChunk], t1[kChunk], wt[kChunk];
  int sb0[kChunk], sb1[kChunk], wsb[kChunk];
  int tb0[kChunk], tb1[kChunk], wtb[kChunk];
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

// One pixel's taps, axis by axis: s[i] along the image rows of camera column u.index[i], t[i] along
// the columns of camera row v.index[i] (the same for both unless the plan is refocused).
struct PixelTaps {
  AxisTaps u, v;
  AxisTaps s[2], t[2];
};

}  // namespace lf::detail

// The code over those types, compiled separately for each instruction set (isa_namespace.h).
namespace lf::detail::inline LF_RENDER_ISA {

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
// comparisons and selects, so that the loop around it vectorises. Without `Clamp`, for pixels
// that row_forms found interior (where the clamps change nothing), the same values without them.
template <bool Linear, bool Clamp = true>
inline void axis_tap(float c, int last, int i, int* first, int* second, int* weight) {
  const int half_units = static_cast<int>(c);
  const int r = Linear ? (half_units + 1) >> 1 : (half_units + kWeightOne) >> (kWeightBits + 1);
  int q = r;
  if constexpr (Clamp) {
    const int low = r > 0 ? r : 0;
    q = low < last ? low : last;
  }
  if constexpr (Linear) {
    const int w = q & (kWeightOne - 1);
    first[i] = q >> kWeightBits;
    second[i] = (q >> kWeightBits) + ((w + kWeightOne - 1) >> kWeightBits);
    weight[i] = w;
  } else {
    first[i] = q;
  }
}

// The widened slab's float thresholds (edge_slack), in coordinate units.
struct SlabBounds {
  float min_u, max_u, min_v, max_v, min_x, max_x, min_y, max_y;
};

inline SlabBounds slab_bounds(const FramePlan& plan) {
  constexpr float kUnit = static_cast<float>(kCoordinateUnit);
  const float slack_u = edge_slack(plan.cameras_u), slack_v = edge_slack(plan.cameras_v);
  const float slack_x = edge_slack(plan.image_width), slack_y = edge_slack(plan.image_height);
  return {
      -slack_u * kUnit,          (static_cast<float>(plan.cameras_u - 1) + slack_u) * kUnit,
      -slack_v * kUnit,          (static_cast<float>(plan.cameras_v - 1) + slack_v) * kUnit,
      (-0.5f - slack_x) * kUnit, (static_cast<float>(plan.image_width) - 0.5f + slack_x) * kUnit,
      (-0.5f - slack_y) * kUnit, (static_cast<float>(plan.image_height) - 0.5f + slack_y) * kUnit};
}

// The pixels [begin, end) of a row of `width` where c(x) = (b + m x) / (db + ds x), monotonic
// along the row, lies within [low, high] (empty: begin = end = 0). Found where c crosses the bounds
// and checked at both ends of the span (a few pixels' steps), so it holds whatever the rounding of
// the crossing.
struct Span {
  int begin = 0, end = 0;
};

inline Span span_within(double b, double m, double db, double ds, double low, double high,
                        int width) {
  // With db + ds x < 0 (row_forms checks), low <= c(x) <= high without a division.
  const auto ok = [&](double x) {
    const double n = b + m * x, d = db + ds * x;
    return n <= low * d && n >= high * d;  // false for NaN
  };
  const auto cross = [&](double k) { return (k * db - b) / (m - k * ds); };  // where c(x) = k
  const double last = width - 1;
  // Rising: c(last) >= c(0), cross-multiplied by the two (negative) denominators.
  const bool rising = (b + m * last) * db >= b * (db + ds * last);
  // The crossings, truncated (the steps below make up for truncation and rounding).
  const auto pixel = [last](double x) {
    return x >= 0 ? (x <= last ? static_cast<double>(static_cast<int>(x)) : last) : 0.0;  // NaN: 0
  };
  double first = 0, final = last;
  if (!ok(first)) first = pixel(cross(rising ? low : high));
  if (!ok(final)) final = pixel(cross(rising ? high : low));
  for (int step = 0; step < 4 && first <= final && !ok(first); ++step) first += 1;
  for (int step = 0; step < 4 && first <= final && !ok(final); ++step) final -= 1;
  if (!(first <= final) || !ok(first) || !ok(final)) return {};
  return {static_cast<int>(first), static_cast<int>(final) + 1};
}

// Row y of the plan, with its interior spans: the pixels of the row that are interior for an axis
// and kind of taps certainly meet the slab (d_z < 0, that coordinate within the widened slab) with
// the coordinate where axis_tap's clamps change nothing (linear: [0, n-1]; nearest: [-1/2, n-1/2)).
// Where a chunk's pixels are interior for all its scheme's axes, chunk_taps skips the per-pixel
// tests and clamps and still gives exactly the taps the full loop gives. Decided in double
// precision from the float forms, with a bound on the float loop's rounding. In exact arithmetic
// each coordinate c = N(x) / dz(x) is monotonic along the row (dz affine and of one sign), so its
// extremes are at the row's ends; the float loop's value differs from it by at most
// (3 eps |N| + 3 eps |c| |dz|) / |dz| + 3 eps |c|, with |N| and |dz| at most |base| + |slope x| at
// an end. The margin is four times that, plus one unit. Rows with grazing rays or non-finite forms
// have no interior pixels.
inline RowForms row_forms(const FramePlan& plan, int y, Scheme scheme) {
  const auto base = [y](const Affine& a) { return static_cast<float>(a.c0 + a.cy * y); };
  const auto slope = [](const Affine& a) { return static_cast<float>(a.cx); };
  RowForms r{base(plan.dz),
             slope(plan.dz),
             base(plan.grid_u),
             slope(plan.grid_u),
             base(plan.grid_v),
             slope(plan.grid_v),
             base(plan.pixel_x),
             slope(plan.pixel_x),
             base(plan.pixel_y),
             slope(plan.pixel_y),
             plan.shear_x,
             plan.shear_y,
             scheme,
             {},
             {}};

  constexpr double kEps = 1.0 / (1 << 24);    // float's unit roundoff
  constexpr double kHalf = kWeightOne;        // half an index, in coordinate units
  constexpr double kWhole = kCoordinateUnit;  // an index
  // (No std:: templates here: this is compiled once per instruction set, isa_namespace.h.)
  const auto abs = [](double a) { return a < 0 ? -a : a; };
  const double ends[2] = {0.0, static_cast<double>(plan.width - 1)};
  const double db = r.dz_base, ds = r.dz_slope;
  // The denominator: negative at both ends, well away from zero.
  double dz_size = 0, inv_dz[2];
  for (int e = 0; e < 2; ++e) {
    const double dz = db + ds * ends[e];
    const double size = abs(db) + abs(ds * ends[e]);
    if (!(dz < -1e-3 * size)) return r;
    dz_size = size > dz_size ? size : dz_size;
    inv_dz[e] = 1.0 / dz;
  }
  const double inv_dz_size = -inv_dz[0] > -inv_dz[1] ? -inv_dz[0] : -inv_dz[1];
  const SlabBounds s = slab_bounds(plan);
  const float forms[4][2] = {
      {r.u_base, r.u_slope}, {r.v_base, r.v_slope}, {r.x_base, r.x_slope}, {r.y_base, r.y_slope}};
  const float mins[4] = {s.min_u, s.min_v, s.min_x, s.min_y};
  const float maxs[4] = {s.max_u, s.max_v, s.max_x, s.max_y};
  const int counts[4] = {plan.cameras_u, plan.cameras_v, plan.image_width, plan.image_height};
  for (int a = 0; a < 4; ++a) {
    const double b = forms[a][0], m = forms[a][1];
    double c_size = 0, n_size = 0;
    for (int e = 0; e < 2; ++e) {
      const double c = abs((b + m * ends[e]) * inv_dz[e]);
      c_size = c > c_size ? c : c_size;
      n_size = abs(b) + abs(m * ends[e]) > n_size ? abs(b) + abs(m * ends[e]) : n_size;
    }
    const double error =
        4 * ((3 * kEps * n_size + c_size * 3 * kEps * dz_size) * inv_dz_size + 3 * kEps * c_size) +
        1;
    const double last = (counts[a] - 1) * kWhole;
    const bool linear = a < 2 ? bilinear_in_uv(scheme) : bilinear_in_st(scheme);
    double low = linear ? 0.0 : -kHalf, high = linear ? last : last + kHalf - 1;
    if (a >= 2 && plan.refocused) {
      // A camera's sample is the coordinate plus (j kWhole - grid_u) shear, and its camera tap j
      // is within an index of grid_u (half an index on a nearest axis), two units for rounding:
      // interior where the coordinate is that far inside.
      const double shear = abs(a == 2 ? r.shear_x : r.shear_y);
      const double reach = (bilinear_in_uv(scheme) ? kWhole : kHalf) + 2;
      const double shift = reach * shear * (1 + 1e-6);
      const double rounding = 8 * kEps * (c_size + shift) + 2;
      low += shift + rounding;
      high -= shift + rounding;
    }
    const double min = mins[a], max = maxs[a];
    const Span span = span_within(b, m, db, ds, (low > min ? low : min) + error,
                                  (high < max ? high : max) - error, plan.width);
    r.interior_begin[a] = span.begin;
    r.interior_end[a] = span.end;
  }
  return r;
}

// The axes' last taps (axis_tap's `last`) for a scheme.
struct LastTaps {
  int u, v, s, t;
};

template <Scheme S>
inline LastTaps last_taps(const FramePlan& plan) {
  const auto last = [](bool linear, int count) {
    return linear ? (count - 1) * kWeightOne : count - 1;
  };
  return {last(bilinear_in_uv(S), plan.cameras_u), last(bilinear_in_uv(S), plan.cameras_v),
          last(bilinear_in_st(S), plan.image_width), last(bilinear_in_st(S), plan.image_height)};
}

// The s and t taps of chunk pixel i whose (clamped) coordinates are u, v, x, y and whose camera
// taps are written: one pair for all cameras, or in a refocused plan (Refocused) each camera
// column's and row's own, its coordinate moved by (j kCoordinateUnit - u) shear_x (rows alike).
template <Scheme S, bool Refocused, bool Clamp>
inline void image_taps(const RowForms& r, LastTaps last, float u, float v, float x, float y, int i,
                       ChunkTaps& t) {
  constexpr bool kStLinear = bilinear_in_st(S);
  if constexpr (!Refocused) {
    axis_tap<kStLinear, Clamp>(x, last.s, i, t.s0, t.s1, t.ws);
    axis_tap<kStLinear, Clamp>(y, last.t, i, t.t0, t.t1, t.wt);
  } else {
    constexpr float kUnit = static_cast<float>(kCoordinateUnit);
    const float xa = x + (static_cast<float>(t.u0[i]) * kUnit - u) * r.shear_x;
    const float ya = y + (static_cast<float>(t.v0[i]) * kUnit - v) * r.shear_y;
    axis_tap<kStLinear, Clamp>(xa, last.s, i, t.s0, t.s1, t.ws);
    axis_tap<kStLinear, Clamp>(ya, last.t, i, t.t0, t.t1, t.wt);
    if constexpr (bilinear_in_uv(S)) {
      const float xb = x + (static_cast<float>(t.u1[i]) * kUnit - u) * r.shear_x;
      const float yb = y + (static_cast<float>(t.v1[i]) * kUnit - v) * r.shear_y;
      axis_tap<kStLinear, Clamp>(xb, last.s, i, t.sb0, t.sb1, t.wsb);
      axis_tap<kStLinear, Clamp>(yb, last.t, i, t.tb0, t.tb1, t.wtb);
    }
  }
}

// Chunk pixels [from, to): per pixel whether the ray meets the slab, then the clamped taps.
template <Scheme S, bool Refocused>
inline void taps_tested(const RowForms& r, SlabBounds b, LastTaps last, int x0, int from, int to,
                        ChunkTaps& t) {
  constexpr bool kUvLinear = bilinear_in_uv(S);
  for (int i = from; i < to; ++i) {
    const float xf = static_cast<float>(x0 + i);
    const float dz = r.dz_base + r.dz_slope * xf;
    const float inv = 1.0f / dz;
    const float u = (r.u_base + r.u_slope * xf) * inv;
    const float v = (r.v_base + r.v_slope * xf) * inv;
    const float px = (r.x_base + r.x_slope * xf) * inv;
    const float py = (r.y_base + r.y_slope * xf) * inv;
    // NaN compares false, so a degenerate ray is outside too.
    const int inside = (dz < 0.0f) & (u >= b.min_u) & (u <= b.max_u) & (v >= b.min_v) &
                       (v <= b.max_v) & (px >= b.min_x) & (px <= b.max_x) & (py >= b.min_y) &
                       (py <= b.max_y);
    t.inside[i] = inside;
    // Rays outside take coordinates 0, so that no infinity or NaN is ever converted to an integer.
    const float uc = inside != 0 ? u : 0.0f, vc = inside != 0 ? v : 0.0f;
    axis_tap<kUvLinear>(uc, last.u, i, t.u0, t.u1, t.wu);
    axis_tap<kUvLinear>(vc, last.v, i, t.v0, t.v1, t.wv);
    image_taps<S, Refocused, true>(r, last, uc, vc, inside != 0 ? px : 0.0f,
                                   inside != 0 ? py : 0.0f, i, t);
  }
}

// Chunk pixels [from, to), all interior (row_forms): the same values without tests and clamps.
template <Scheme S, bool Refocused>
inline void taps_interior(const RowForms& r, LastTaps last, int x0, int from, int to,
                          ChunkTaps& t) {
  constexpr bool kUvLinear = bilinear_in_uv(S);
  for (int i = from; i < to; ++i) {
    const float xf = static_cast<float>(x0 + i);
    const float inv = 1.0f / (r.dz_base + r.dz_slope * xf);
    t.inside[i] = 1;
    const float u = (r.u_base + r.u_slope * xf) * inv;
    const float v = (r.v_base + r.v_slope * xf) * inv;
    axis_tap<kUvLinear, false>(u, last.u, i, t.u0, t.u1, t.wu);
    axis_tap<kUvLinear, false>(v, last.v, i, t.v0, t.v1, t.wv);
    image_taps<S, Refocused, false>(r, last, u, v, (r.x_base + r.x_slope * xf) * inv,
                                    (r.y_base + r.y_slope * xf) * inv, i, t);
  }
}

// The taps of pixels x0 .. x0+n-1 of a row: what renderer and footprint both decide from. Flat
// loops, so the compiler vectorises them: per pixel the four slab coordinates (one division),
// whether the ray meets the slab, and each axis's taps; for the pixels interior for every axis
// (row_forms), the coordinates and taps only.
template <Scheme S>
inline void chunk_taps(const FramePlan& plan, const RowForms& r, int x0, int n, ChunkTaps& t) {
  int begin = 0, end = n;
  for (int a = 0; a < 4; ++a) {
    const int first = r.interior_begin[a] - x0, final = r.interior_end[a] - x0;
    begin = first > begin ? first : begin;
    end = final < end ? final : end;
  }
  if (begin >= end || r.scheme != S) begin = end = n;  // (forms made for another scheme: none)
  const LastTaps last = last_taps<S>(plan);
  const SlabBounds b = slab_bounds(plan);
  if (plan.refocused) {
    taps_tested<S, true>(r, b, last, x0, 0, begin, t);
    taps_interior<S, true>(r, last, x0, begin, end, t);
    taps_tested<S, true>(r, b, last, x0, end, n, t);
  } else {
    taps_tested<S, false>(r, b, last, x0, 0, begin, t);
    taps_interior<S, false>(r, last, x0, begin, end, t);
    taps_tested<S, false>(r, b, last, x0, end, n, t);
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
// pixel(x, taps) with the pixel's PixelTaps otherwise: what the frame cost and the tests walk (the
// renderer and the footprint read the chunk's arrays themselves).
template <Scheme S, class Background, class Pixel>
inline void for_each_pixel_in_row(const FramePlan& plan, int y, Background&& background,
                                  Pixel&& pixel) {
  constexpr bool kUvLinear = bilinear_in_uv(S);
  constexpr bool kStLinear = bilinear_in_st(S);
  const RowForms forms = row_forms(plan, y, S);
  ChunkTaps t;
  for (int x0 = 0; x0 < plan.width; x0 += kChunk) {
    const int n = plan.width - x0 < kChunk ? plan.width - x0 : kChunk;
    chunk_taps<S>(plan, forms, x0, n, t);
    for (int i = 0; i < n; ++i) {
      if (!t.inside[i]) {
        background(x0 + i);
        continue;
      }
      PixelTaps p;
      p.u = axis_at<kUvLinear>(t.u0, t.u1, t.wu, i);
      p.v = axis_at<kUvLinear>(t.v0, t.v1, t.wv, i);
      p.s[0] = p.s[1] = axis_at<kStLinear>(t.s0, t.s1, t.ws, i);
      p.t[0] = p.t[1] = axis_at<kStLinear>(t.t0, t.t1, t.wt, i);
      if (kUvLinear && plan.refocused) {
        p.s[1] = axis_at<kStLinear>(t.sb0, t.sb1, t.wsb, i);
        p.t[1] = axis_at<kStLinear>(t.tb0, t.tb1, t.wtb, i);
      }
      pixel(x0 + i, p);
    }
  }
}

// Calls f.template operator()<S>() with a plane scheme (kPlaneSchemes) as a compile-time constant.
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
    case Scheme::kDepthCorrected:  // not a plane scheme: its callers refuse it first
      break;
  }
}

// Calls pixel(taps) with the PixelTaps of every pixel of the frame whose ray meets the slab: what
// the frame cost and the tests walk.
template <class Pixel>
inline void for_each_covered_pixel(const FramePlan& plan, Scheme scheme, Pixel&& pixel) {
  dispatch_scheme(scheme, [&]<Scheme S>() {
    for (int y = 0; y < plan.height; ++y) {
      for_each_pixel_in_row<S>(
          plan, y, [](int) {}, [&](int, const PixelTaps& taps) { pixel(taps); });
    }
  });
}

}  // namespace lf::detail::inline LF_RENDER_ISA
