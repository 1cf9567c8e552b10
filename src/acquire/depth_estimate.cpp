#include "acquire/depth_estimate.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>

#include "common/error.h"
#include "common/parallel.h"
#include "render/depth_map.h"

namespace lf {
namespace {

constexpr float kInfinity = std::numeric_limits<float>::infinity();

// The disparity of infinitely far points, du / ds: the largest a sweep may reach.
double parallel_disparity(const SlabGeometry& g) {
  return g.camera_spacing_u / g.pixel_pitch_s;
}

// One camera's image as three float planes (R, G, B) of S x T in raster order, and one spare value
// at the end: a tap with weight 0 may read one past a row's last pixel (the next row's first, or
// this spare), which keeps the sweep's inner loop free of clamps.
struct Planes {
  std::size_t plane_size = 0;
  std::vector<float> data;
  const float* plane(int c) const { return data.data() + static_cast<std::size_t>(c) * plane_size; }
};

Planes to_planes(const std::uint8_t* rgb, std::size_t pixels) {
  Planes p{pixels, std::vector<float>(3 * pixels + 1, 0.0f)};
  for (int c = 0; c < 3; ++c) {
    float* out = p.data.data() + static_cast<std::size_t>(c) * pixels;
    for (std::size_t i = 0; i < pixels; ++i) out[i] = rgb[3 * i + static_cast<std::size_t>(c)];
  }
  return p;
}

// A neighbour of the camera whose depth is estimated, and the groups whose mean cost it adds to:
// with occlusion awareness the half-neighbourhoods left, right, below and above (a diagonal
// neighbour is in two), otherwise the one group of all neighbours.
struct Neighbour {
  int camera = 0;
  int dj = 0, dk = 0;
  unsigned groups = 0;  // bit g: in group g
};

constexpr int kMaxGroups = 4;

struct Neighbourhood {
  std::vector<Neighbour> neighbours;
  int groups = 0;                          // groups with members, numbered 0..groups-1
  std::array<float, kMaxGroups> weight{};  // 1 / members, so each group's cost is a mean
};

Neighbourhood neighbourhood_of(const SlabGeometry& g, int j0, int k0, int reach,
                               bool occlusion_aware) {
  std::array<int, kMaxGroups> members{};
  std::vector<Neighbour> found;
  // The eight grid directions at 1, 2, 4, ... grid steps up to `reach`: the near ones match
  // reliably, the far ones pin the disparity down (a point moves reach times as far there).
  for (int step = 1; step <= reach; step *= 2) {
    for (int b = -1; b <= 1; ++b) {
      for (int a = -1; a <= 1; ++a) {
        const int dj = a * step, dk = b * step;
        const int j = j0 + dj, k = k0 + dk;
        if ((a == 0 && b == 0) || j < 0 || j >= g.cameras_u || k < 0 || k >= g.cameras_v) continue;
        unsigned in = 1;
        if (occlusion_aware) {
          in = (dj < 0 ? 1u : 0u) | (dj > 0 ? 2u : 0u) | (dk < 0 ? 4u : 0u) | (dk > 0 ? 8u : 0u);
        }
        for (int h = 0; h < kMaxGroups; ++h) members[h] += (in >> h) & 1;
        found.push_back({g.camera_index(j, k), dj, dk, in});
      }
    }
  }
  // Empty groups (the halves beyond the grid's edge) dropped and the rest renumbered.
  Neighbourhood n;
  std::array<int, kMaxGroups> renumbered{};
  for (int h = 0; h < kMaxGroups; ++h) {
    if (members[h] == 0) continue;
    renumbered[h] = n.groups;
    n.weight[n.groups++] = 1.0f / static_cast<float>(members[h]);
  }
  for (Neighbour& nb : found) {
    unsigned groups = 0;
    for (int h = 0; h < kMaxGroups; ++h) {
      if ((nb.groups >> h) & 1) groups |= 1u << renumbered[h];
    }
    nb.groups = groups;
  }
  n.neighbours = std::move(found);
  return n;
}

// Where one neighbour is sampled for one candidate disparity: the whole image moves by (sx, sy),
// so the bilinear weights are the same for every pixel and only the integer offsets are per row.
struct Tap {
  int ix = 0, iy = 0;    // floor of the shift
  bool next_row = true;  // the second row has a non-zero weight
  float w00 = 0, w10 = 0, w01 = 0, w11 = 0;
  int x_begin = 0, x_end = 0;  // the raster columns whose samples lie inside the image
};

Tap tap_for(double sx, double sy, int width) {
  Tap t;
  const double fx_floor = std::floor(sx), fy_floor = std::floor(sy);
  t.ix = static_cast<int>(fx_floor);
  t.iy = static_cast<int>(fy_floor);
  const float fx = static_cast<float>(sx - fx_floor), fy = static_cast<float>(sy - fy_floor);
  t.next_row = fy > 0;
  t.w00 = (1 - fx) * (1 - fy);
  t.w10 = fx * (1 - fy);
  t.w01 = (1 - fx) * fy;
  t.w11 = fx * fy;
  t.x_begin = std::clamp(-t.ix, 0, width);
  t.x_end = std::clamp(width - t.ix - (fx > 0 ? 1 : 0), t.x_begin, width);
  return t;
}

// One row of a neighbour's per-pixel cost for one tap: the truncated sum over RGB of absolute
// differences between the reference pixel and the neighbour's bilinear sample; the truncation
// itself where the sample falls outside the neighbour's image (it does not see the point).
void row_cost(const Planes& ref, const Planes& nb, const Tap& t, int y, int width, int height,
              float truncation, float* __restrict out) {
  const int r0 = y + t.iy, r1 = t.next_row ? r0 + 1 : r0;
  if (r0 < 0 || r1 >= height || t.x_begin >= t.x_end) {
    std::fill(out, out + width, truncation);
    return;
  }
  std::fill(out, out + t.x_begin, truncation);
  std::fill(out + t.x_end, out + width, truncation);
  const std::size_t w = static_cast<std::size_t>(width);
  const std::size_t first = static_cast<std::size_t>(t.x_begin);
  const int n = t.x_end - t.x_begin;
  // Offsets of the first sample of each row: x_begin + ix >= 0 by construction.
  const std::size_t a = static_cast<std::size_t>(r0) * w + first + static_cast<std::size_t>(t.ix);
  const std::size_t b = static_cast<std::size_t>(r1) * w + first + static_cast<std::size_t>(t.ix);
  const std::size_t r = static_cast<std::size_t>(y) * w + first;
  const float w00 = t.w00, w10 = t.w10, w01 = t.w01, w11 = t.w11;
  const float* __restrict n0r = nb.plane(0) + a;
  const float* __restrict n1r = nb.plane(0) + b;
  const float* __restrict n0g = nb.plane(1) + a;
  const float* __restrict n1g = nb.plane(1) + b;
  const float* __restrict n0b = nb.plane(2) + a;
  const float* __restrict n1b = nb.plane(2) + b;
  const float* __restrict pr = ref.plane(0) + r;
  const float* __restrict pg = ref.plane(1) + r;
  const float* __restrict pb = ref.plane(2) + r;
  float* __restrict o = out + first;
  for (int x = 0; x < n; ++x) {
    const float sr = w00 * n0r[x] + w10 * n0r[x + 1] + w01 * n1r[x] + w11 * n1r[x + 1];
    const float sg = w00 * n0g[x] + w10 * n0g[x + 1] + w01 * n1g[x] + w11 * n1g[x + 1];
    const float sb = w00 * n0b[x] + w10 * n0b[x + 1] + w01 * n1b[x] + w11 * n1b[x + 1];
    const float c = std::fabs(sr - pr[x]) + std::fabs(sg - pg[x]) + std::fabs(sb - pb[x]);
    o[x] = std::min(c, truncation);
  }
}

// Sums `values` (width x height) over the (2 radius + 1)^2 window around each pixel, clipped to
// the raster, in place: a running sum along each row, then running sums of whole rows (flat loops).
// The clipped windows are the same for every candidate, so the sums compare like means.
void box_sum(std::vector<float>& values, int width, int height, int radius,
             std::vector<float>& rows, std::vector<float>& column) {
  if (radius == 0) return;
  const std::size_t w = static_cast<std::size_t>(width);
  rows.resize(values.size());
  for (int y = 0; y < height; ++y) {
    const float* in = values.data() + static_cast<std::size_t>(y) * w;
    float* out = rows.data() + static_cast<std::size_t>(y) * w;
    float sum = 0;
    for (int x = 0; x < std::min(radius, width); ++x) sum += in[x];
    for (int x = 0; x < width; ++x) {
      if (x + radius < width) sum += in[x + radius];
      if (x - radius - 1 >= 0) sum -= in[x - radius - 1];
      out[x] = sum;
    }
  }
  column.assign(w, 0.0f);
  const auto add_row = [&](int y, float sign) {
    const float* in = rows.data() + static_cast<std::size_t>(y) * w;
    float* __restrict acc = column.data();
    for (std::size_t x = 0; x < w; ++x) acc[x] += sign * in[x];
  };
  for (int y = 0; y < std::min(radius, height); ++y) add_row(y, 1);
  for (int y = 0; y < height; ++y) {
    if (y + radius < height) add_row(y + radius, 1);
    if (y - radius - 1 >= 0) add_row(y - radius - 1, -1);
    std::copy(column.begin(), column.end(), values.begin() + static_cast<std::ptrdiff_t>(y * w));
  }
}

// The best candidate per pixel so far, with the costs of the candidates either side of it for the
// parabola (+infinity where there is none).
struct Winner {
  std::vector<float> best, left, right, previous;
  std::vector<int> index;

  explicit Winner(std::size_t pixels)
      : best(pixels, kInfinity),
        left(pixels, kInfinity),
        right(pixels, kInfinity),
        previous(pixels, kInfinity),
        index(pixels, -2) {}

  void add(int candidate, const std::vector<float>& cost) {
    const std::size_t n = cost.size();
    float* __restrict b = best.data();
    float* __restrict l = left.data();
    float* __restrict r = right.data();
    float* __restrict p = previous.data();
    int* __restrict i = index.data();
    const float* __restrict c = cost.data();
    for (std::size_t x = 0; x < n; ++x) {
      const float cx = c[x];
      const int ix = i[x];
      const bool better = cx < b[x];
      const float rx = ix == candidate - 1 ? cx : r[x];
      r[x] = better ? kInfinity : rx;
      l[x] = better ? p[x] : l[x];
      b[x] = better ? cx : b[x];
      i[x] = better ? candidate : ix;
      p[x] = cx;
    }
  }

  // The winner's disparity, moved to the minimum of the parabola through it and its neighbours.
  std::vector<float> disparities(double first, double step, double last) const {
    std::vector<float> d(best.size());
    for (std::size_t x = 0; x < d.size(); ++x) {
      double offset = 0;
      const double den = static_cast<double>(left[x]) - 2.0 * best[x] + right[x];
      if (std::isfinite(den) && den > 0) {
        offset = std::clamp(0.5 * (left[x] - right[x]) / den, -0.5, 0.5);
      }
      d[x] = static_cast<float>(std::clamp(first + (index[x] + offset) * step, first, last));
    }
    return d;
  }
};

// The disparities' median over a 5 x 5 window, each weighed by how alike its pixel's colour is to
// the centre's, so that a window across an edge takes the side of the edge its centre is on:
// removes isolated wrong matches and pulls disparity edges onto colour edges.
std::vector<float> weighted_median(const std::vector<float>& disparity, const std::uint8_t* rgb,
                                   int width, int height) {
  constexpr int kRadius = 2;
  constexpr double kColourScale = 12;  // levels of summed absolute RGB difference per e-fold
  std::array<float, 3 * 255 + 1> weight_of{};
  for (std::size_t i = 0; i < weight_of.size(); ++i)
    weight_of[i] = static_cast<float>(std::exp(-static_cast<double>(i) / kColourScale));
  std::vector<float> out(disparity.size());
  std::array<std::pair<float, float>, (2 * kRadius + 1) * (2 * kRadius + 1)> window{};
  const std::size_t w = static_cast<std::size_t>(width);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const std::size_t centre = static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x);
      const std::uint8_t* c = rgb + 3 * centre;
      int n = 0;
      float total = 0;
      for (int yy = std::max(0, y - kRadius); yy <= std::min(height - 1, y + kRadius); ++yy) {
        for (int xx = std::max(0, x - kRadius); xx <= std::min(width - 1, x + kRadius); ++xx) {
          const std::size_t i = static_cast<std::size_t>(yy) * w + static_cast<std::size_t>(xx);
          const std::uint8_t* q = rgb + 3 * i;
          const int diff = std::abs(c[0] - q[0]) + std::abs(c[1] - q[1]) + std::abs(c[2] - q[2]);
          const float weight = weight_of[static_cast<std::size_t>(diff)];
          // Insertion into the sorted window (at most 25: cheaper than sorting it).
          int at = n++;
          while (at > 0 && window[static_cast<std::size_t>(at - 1)].first > disparity[i]) {
            window[static_cast<std::size_t>(at)] = window[static_cast<std::size_t>(at - 1)];
            --at;
          }
          window[static_cast<std::size_t>(at)] = {disparity[i], weight};
          total += weight;
        }
      }
      float sum = 0;
      int m = 0;
      while (m < n - 1 && (sum += window[static_cast<std::size_t>(m)].second) < 0.5f * total) ++m;
      out[centre] = window[static_cast<std::size_t>(m)].first;
    }
  }
  return out;
}

// Depth from disparity (focal_depth_from_disparity per value), +infinity at du / ds: the sweep
// never goes beyond it, and float rounding next to it is infinitely far too.
std::vector<float> depth_from_disparities(const SlabGeometry& g, const std::vector<float>& d) {
  std::vector<float> depth(d.size());
  const double per_pixel = g.pixel_pitch_s / g.camera_spacing_u;
  for (std::size_t i = 0; i < d.size(); ++i) {
    const double shift = 1.0 - d[i] * per_pixel;  // D / z
    const double z = g.focal_distance / shift;
    depth[i] = shift > 0 && std::isfinite(z) ? static_cast<float>(z) : kInfinity;
  }
  return depth;
}

std::string range_text(const FocusRange& r) {
  return "[" + std::to_string(r.min_disparity) + ", " + std::to_string(r.max_disparity) + "]";
}

}  // namespace

DepthEstimateOptions default_depth_estimate_options(const SlabGeometry& g,
                                                    const std::optional<SceneFocus>& scene) {
  validate(g);
  DepthEstimateOptions o;
  o.range = focus_range(g, scene);
  o.range.max_disparity = std::min(o.range.max_disparity, parallel_disparity(g));
  if (!(o.range.min_disparity < o.range.max_disparity))
    o.range.min_disparity = o.range.max_disparity - 2;
  const double span = o.range.max_disparity - o.range.min_disparity;
  o.planes = std::clamp(static_cast<int>(std::ceil(8 * span)) + 1, 16, 128);
  return o;
}

void validate(const SlabGeometry& g, const DepthEstimateOptions& o) {
  validate(g);
  const FocusRange& r = o.range;
  if (!std::isfinite(r.min_disparity) || !std::isfinite(r.max_disparity) ||
      !(r.min_disparity < r.max_disparity)) {
    throw Error("depth estimate: disparity range " + range_text(r) +
                " is not a finite interval with min < max");
  }
  if (std::abs(r.min_disparity) > kMaxFocalDisparity ||
      std::abs(r.max_disparity) > kMaxFocalDisparity) {
    throw Error("depth estimate: disparity range " + range_text(r) + " reaches beyond +-" +
                std::to_string(kMaxFocalDisparity) + " pixels per camera step");
  }
  if (r.max_disparity > parallel_disparity(g)) {
    throw Error("depth estimate: disparity range " + range_text(r) +
                " reaches beyond du/ds = " + std::to_string(parallel_disparity(g)) +
                ", the disparity of infinitely far points (larger ones lie behind the cameras)");
  }
  if (o.planes < 3 || o.planes > 1024)
    throw Error("depth estimate: planes must be 3..1024, not " + std::to_string(o.planes));
  if (o.neighbourhood < 1 || o.neighbourhood > 64) {
    throw Error("depth estimate: neighbourhood must be 1..64 grid steps, not " +
                std::to_string(o.neighbourhood));
  }
  if (o.window < 0 || o.window > 16)
    throw Error("depth estimate: window must be 0..16 pixels, not " + std::to_string(o.window));
  if (!(o.truncation > 0) || !std::isfinite(o.truncation)) {
    throw Error("depth estimate: truncation must be a positive number of levels, not " +
                std::to_string(o.truncation));
  }
}

std::vector<float> estimate_disparity_map(const LightFieldView& lf, int camera,
                                          const DepthEstimateOptions& o) {
  const SlabGeometry& g = lf.geometry;
  validate(g, o);
  if (camera < 0 || camera >= g.camera_count()) {
    throw Error("depth estimate: no camera " + std::to_string(camera) + " (the grid has " +
                std::to_string(g.camera_count()) + ")");
  }
  const auto image = [&](int c) {
    if (static_cast<std::size_t>(c) >= lf.images.size() || !lf.images[static_cast<std::size_t>(c)])
      throw Error("depth estimate: camera " + std::to_string(c) + "'s image is not loaded");
    return lf.images[static_cast<std::size_t>(c)];
  };
  const int width = g.image_width, height = g.image_height;
  const std::size_t pixels = static_cast<std::size_t>(width) * height;
  const int j0 = camera % g.cameras_u, k0 = camera / g.cameras_u;
  const Neighbourhood hood = neighbourhood_of(g, j0, k0, o.neighbourhood, o.occlusion_aware);
  const Planes ref = to_planes(image(camera), pixels);
  std::vector<Planes> neighbours;
  for (const Neighbour& nb : hood.neighbours)
    neighbours.push_back(to_planes(image(nb.camera), pixels));

  // Rows move by d * ry per camera step along v (raster rows count downwards).
  const double ry = row_disparity_ratio(g);
  const double first = o.range.min_disparity, last = o.range.max_disparity;
  const double step = (last - first) / (o.planes - 1);
  const std::size_t w = static_cast<std::size_t>(width);

  std::vector<std::vector<float>> group_cost(static_cast<std::size_t>(hood.groups),
                                             std::vector<float>(pixels));
  std::vector<float> cost(pixels), row(w), box_rows, box_column;
  std::vector<Tap> taps(hood.neighbours.size());
  Winner winner(pixels);
  for (int plane = 0; plane < o.planes; ++plane) {
    const double d = first + plane * step;
    for (std::size_t n = 0; n < taps.size(); ++n) {
      const Neighbour& nb = hood.neighbours[n];
      taps[n] = tap_for(nb.dj * d, nb.dk * d * ry, width);
    }
    // Each group's mean per-pixel cost, row by row so that its rows stay in the cache.
    for (std::vector<float>& c : group_cost) std::fill(c.begin(), c.end(), 0.0f);
    for (int y = 0; y < height; ++y) {
      const std::size_t at = static_cast<std::size_t>(y) * w;
      for (std::size_t n = 0; n < taps.size(); ++n) {
        row_cost(ref, neighbours[n], taps[n], y, width, height, o.truncation, row.data());
        for (int h = 0; h < hood.groups; ++h) {
          if (!((hood.neighbours[n].groups >> h) & 1)) continue;
          const float weight = hood.weight[static_cast<std::size_t>(h)];
          float* __restrict into = group_cost[static_cast<std::size_t>(h)].data() + at;
          const float* __restrict from = row.data();
          for (std::size_t x = 0; x < w; ++x) into[x] += weight * from[x];
        }
      }
    }
    // Summed over the window, then the least of the groups per pixel.
    std::fill(cost.begin(), cost.end(), kInfinity);
    for (std::vector<float>& c : group_cost) {
      box_sum(c, width, height, o.window, box_rows, box_column);
      float* __restrict into = cost.data();
      const float* __restrict from = c.data();
      for (std::size_t x = 0; x < pixels; ++x) into[x] = std::min(into[x], from[x]);
    }
    winner.add(plane, cost);
  }
  std::vector<float> disparity = winner.disparities(first, step, last);
  if (o.refine) disparity = weighted_median(disparity, image(camera), width, height);
  return disparity;
}

std::vector<std::vector<float>> estimate_depth_maps(const LightFieldView& lf,
                                                    const DepthEstimateOptions& options,
                                                    int threads, Progress* progress,
                                                    const std::function<bool()>& stop) {
  validate(lf.geometry, options);
  const int cameras = lf.geometry.camera_count();
  std::vector<std::vector<float>> depth(static_cast<std::size_t>(cameras));
  parallel_for(cameras, threads, [&](int camera) {
    if (stop && stop()) throw Error("interrupted; depth estimation abandoned");
    depth[static_cast<std::size_t>(camera)] =
        depth_from_disparities(lf.geometry, estimate_disparity_map(lf, camera, options));
    if (progress) progress->advance();
  });
  return depth;
}

}  // namespace lf
