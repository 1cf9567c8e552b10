// Internal to src/render: the depth-corrected scheme's fast path (depth_corrected.h's rules in
// float), per chunk of a row: the slab coordinates in a flat loop the compiler vectorises, as
// kernel.h's taps, then per pixel the ray's surface, the cameras that see it and their bilinear
// samples. Compiled once per instruction set (isa_namespace.h).
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/image.h"
#include "render/blend.h"
#include "render/depth_corrected.h"
#include "render/isa_namespace.h"
#include "render/kernel.h"

namespace lf::detail {

// What the depth-corrected loop reads besides the images, from whole disparity maps
// (render/depth_map.h): camera_map() and map_value() below find values in it; render_tiles.cpp has
// the same interface over separately stored tiles. shear_ratio is how a disparity moves a sample
// along y per camera row (depth_corrected.h's r).
struct DepthSources {
  const float* const* maps;  // by camera index
  int image_width = 0;
  float shear_ratio = 0;
};

// One chunk's slab coordinates, in index units.
struct DepthChunk {
  int inside[kChunk];
  float u[kChunk], v[kChunk], x[kChunk], y[kChunk];
};

}  // namespace lf::detail

namespace lf::detail::inline LF_RENDER_ISA {

// Camera `camera`'s map (its index), found once per pixel and camera, and its value (x, y).
struct WholeMap {
  const float* values;
  std::size_t width;
};
inline WholeMap camera_map(const DepthSources& depth, int camera) {
  return {depth.maps[camera], static_cast<std::size_t>(depth.image_width)};
}
inline float map_value(const WholeMap& map, int x, int y) {
  return map.values[static_cast<std::size_t>(y) * map.width + static_cast<std::size_t>(x)];
}

// The coordinates of pixels x0 .. x0+n-1 of a row and whether their rays meet the slab, as
// kernel.h's taps_tested decides it.
inline void depth_coordinates(const FramePlan& plan, const RowForms& r, int x0, int n,
                              DepthChunk& c) {
  const SlabBounds b = slab_bounds(plan);
  constexpr float kToIndex = 1.0f / static_cast<float>(kCoordinateUnit);  // a power of two
  for (int i = 0; i < n; ++i) {
    const float xf = static_cast<float>(x0 + i);
    const float dz = r.dz_base + r.dz_slope * xf;
    const float inv = 1.0f / dz;
    const float u = (r.u_base + r.u_slope * xf) * inv;
    const float v = (r.v_base + r.v_slope * xf) * inv;
    const float px = (r.x_base + r.x_slope * xf) * inv;
    const float py = (r.y_base + r.y_slope * xf) * inv;
    const int inside = (dz < 0.0f) & (u >= b.min_u) & (u <= b.max_u) & (v >= b.min_v) &
                       (v <= b.max_v) & (px >= b.min_x) & (px <= b.max_x) & (py >= b.min_y) &
                       (py <= b.max_y);
    c.inside[i] = inside;
    c.u[i] = inside != 0 ? u * kToIndex : 0.0f;
    c.v[i] = inside != 0 ? v * kToIndex : 0.0f;
    c.x[i] = inside != 0 ? px * kToIndex : 0.0f;
    c.y[i] = inside != 0 ? py * kToIndex : 0.0f;
  }
}

// Clamped to [low, high], without std:: (isa_namespace.h).
inline float clamp_float(float value, float low, float high) {
  const float above = value > low ? value : low;
  return above < high ? above : high;
}

// A linear axis's taps at c in [0, n-1] after clamping: the first index and the second's weight.
struct LinearTap {
  int first;
  float weight;
};
inline LinearTap linear_tap(float c, int n) {
  const float clamped = clamp_float(c, 0.0f, static_cast<float>(n - 1));
  int m = static_cast<int>(clamped);
  m = m < n - 2 ? m : n - 2;
  return {m, clamped - static_cast<float>(m)};
}

// The cameras of the (u,v) cell around (u, v) (step 1), in the cell's order (a + 2b for camera
// (first_u + a, first_v + b)), and how a disparity moves each one's samples: at disparity d camera
// i samples (x + du[i] d, y + dv[i] d) (sample_position). What the pixel and the footprint
// (depth_footprint.cpp) both decide from.
struct DepthCell {
  int j[4], k[4];
  float weight[4];  // 0 for a camera the ray does not weigh (step 1): nothing of it is read
  float du[4], dv[4];
};

// A camera axis's weight, 0 under kMinAxisWeight (depth_corrected.h's step 1).
inline float axis_weight(float w) {
  return w < static_cast<float>(kMinAxisWeight) ? 0.0f : w;
}

inline DepthCell depth_cell(int cameras_u, int cameras_v, float shear_ratio, float u, float v) {
  const LinearTap tu = linear_tap(u, cameras_u), tv = linear_tap(v, cameras_v);
  const float uc = static_cast<float>(tu.first) + tu.weight;  // the clamped coordinates
  const float vc = static_cast<float>(tv.first) + tv.weight;
  DepthCell cell;
  for (int i = 0; i < 4; ++i) {
    const int a = i & 1, b = i >> 1;
    cell.j[i] = tu.first + a;
    cell.k[i] = tv.first + b;
    cell.weight[i] = axis_weight(a != 0 ? tu.weight : 1.0f - tu.weight) *
                     axis_weight(b != 0 ? tv.weight : 1.0f - tv.weight);
    cell.du[i] = static_cast<float>(cell.j[i]) - uc;
    cell.dv[i] = (static_cast<float>(cell.k[i]) - vc) * shear_ratio;
  }
  return cell;
}

// Where camera i samples the ray's point of disparity d, along one axis (c: x or y, move: du[i] or
// dv[i]): monotonic in d, so the footprint bounds a range of disparities by its ends.
inline float sample_position(float c, float move, float d) {
  return c + move * d;
}

// The nearest pixel to a sample position, clamped to the axis (last: its last index): where maps
// are read. Always linear_tap(position, last + 1).first or the index after it.
inline int nearest_index(float position, float last) {
  return static_cast<int>(clamp_float(position + 0.5f, 0.0f, last));
}

// One covered pixel whose ray meets the slab at (u, v, x, y), into out[0..2]. Src is anything
// camera_pixel(src, j, k, x, y) finds pixels in (blend.h's Sources, render_tiles.cpp's tiled
// sources), Maps anything with a shear_ratio that camera_map(maps, camera) finds a camera's map in,
// whose values map_value(map, x, y) reads (DepthSources, or tiled maps). A camera's map is found
// for every camera of the cell but read only for those of non-zero weight.
template <class Src, class Maps>
inline void depth_pixel(const Src& src, const Maps& maps, int cameras_v, int image_width,
                        int image_height, float u, float v, float x, float y, std::uint8_t* out) {
  const DepthCell cell = depth_cell(src.cameras_u, cameras_v, maps.shear_ratio, u, v);
  const float* const weight = cell.weight;
  const float* const du = cell.du;
  const float* const dv = cell.dv;
  using Map = decltype(camera_map(maps, 0));
  Map map[4];
  for (int i = 0; i < 4; ++i) map[i] = camera_map(maps, cell.k[i] * src.cameras_u + cell.j[i]);
  const float last_x = static_cast<float>(image_width - 1);
  const float last_y = static_cast<float>(image_height - 1);
  const auto map_at = [&](int i, float d) {
    return map_value(map[i], nearest_index(sample_position(x, du[i], d), last_x),
                     nearest_index(sample_position(y, dv[i], d), last_y));
  };

  int heaviest = 0;
  for (int i = 1; i < 4; ++i) heaviest = weight[i] > weight[heaviest] ? i : heaviest;
  // The proposals of the cameras of non-zero weight (the heaviest always is one) step by step
  // together, so that their lookups overlap.
  float d[4], previous[4];
  for (int i = 0; i < 4; ++i) d[i] = weight[i] > 0 ? map_at(i, 0.0f) : 0.0f;
  for (int step = 0; step < kDepthRefinements; ++step) {
    for (int i = 0; i < 4; ++i) {
      previous[i] = d[i];
      d[i] = weight[i] > 0 ? map_at(i, d[i]) : 0.0f;
    }
  }
  float surface = d[heaviest];
  bool found = false;
  for (int i = 0; i < 4; ++i) {
    const float reach = (du[i] < 0 ? -du[i] : du[i]) > (dv[i] < 0 ? -dv[i] : dv[i])
                            ? (du[i] < 0 ? -du[i] : du[i])
                            : (dv[i] < 0 ? -dv[i] : dv[i]);
    const float change = d[i] > previous[i] ? d[i] - previous[i] : previous[i] - d[i];
    const bool holds =
        weight[i] > 0 && reach * change <= static_cast<float>(kDepthConsistencyPixels);
    const bool nearer = !found || d[i] < surface;
    surface = holds && nearer ? d[i] : surface;
    found = found || holds;
  }

  float scale[4], seen_weight = 0;
  for (int i = 0; i < 4; ++i) {
    const bool seen =
        weight[i] > 0 && map_at(i, surface) >= surface - static_cast<float>(kOcclusionTolerance);
    scale[i] = seen ? weight[i] : 0.0f;
    seen_weight += scale[i];
  }
  if (seen_weight > 0) {
    const float inv = 1.0f / seen_weight;
    for (int i = 0; i < 4; ++i) scale[i] *= inv;
  } else {
    scale[heaviest] = 1;
  }

  // The 2 x 2 pixels around each seen camera's sample, all four read whatever their weights.
  float sum[3] = {0, 0, 0};
  for (int i = 0; i < 4; ++i) {
    if (scale[i] == 0) continue;
    const LinearTap ts = linear_tap(sample_position(x, du[i], surface), image_width);
    const LinearTap tt = linear_tap(sample_position(y, dv[i], surface), image_height);
    const int j = cell.j[i], k = cell.k[i];
    const std::uint8_t* p00 = camera_pixel(src, j, k, ts.first, tt.first);
    const std::uint8_t* p10 = camera_pixel(src, j, k, ts.first + 1, tt.first);
    const std::uint8_t* p01 = camera_pixel(src, j, k, ts.first, tt.first + 1);
    const std::uint8_t* p11 = camera_pixel(src, j, k, ts.first + 1, tt.first + 1);
    const float w00 = scale[i] * (1.0f - ts.weight) * (1.0f - tt.weight);
    const float w10 = scale[i] * ts.weight * (1.0f - tt.weight);
    const float w01 = scale[i] * (1.0f - ts.weight) * tt.weight;
    const float w11 = scale[i] * ts.weight * tt.weight;
    for (int c = 0; c < 3; ++c) {
      sum[c] += w00 * static_cast<float>(p00[c]) + w10 * static_cast<float>(p10[c]) +
                w01 * static_cast<float>(p01[c]) + w11 * static_cast<float>(p11[c]);
    }
  }
  for (int c = 0; c < 3; ++c)
    out[c] = static_cast<std::uint8_t>(static_cast<int>(clamp_float(sum[c] + 0.5f, 0.0f, 255.0f)));
}

// Pixels x0 .. x0+n-1 of a row, written from `row` on.
template <class Src, class Maps>
inline void render_depth_chunk(const FramePlan& plan, const RowForms& forms, int x0, int n,
                               DepthChunk& c, const Src& src, const Maps& maps, Rgb8 background,
                               std::uint8_t* row) {
  depth_coordinates(plan, forms, x0, n, c);
  for (int i = 0; i < n; ++i) {
    std::uint8_t* p = row + 3 * i;
    if (c.inside[i]) {
      depth_pixel(src, maps, plan.cameras_v, plan.image_width, plan.image_height, c.u[i], c.v[i],
                  c.x[i], c.y[i], p);
    } else {
      p[0] = background.r;
      p[1] = background.g;
      p[2] = background.b;
    }
  }
}

}  // namespace lf::detail::inline LF_RENDER_ISA
