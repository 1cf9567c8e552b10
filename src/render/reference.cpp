// The reference renderer: per pixel, the viewer's ray in double precision, its intersections
// with both planes, and the thesis's equations as written. Clarity over speed; the fast path in
// render.cpp is tested against it.
#include <algorithm>
#include <cassert>
#include <cmath>

#include "common/error.h"
#include "render/reference.h"
#include "render/render.h"

namespace lf {
namespace {

// The one or two grid points an axis coordinate interpolates between.
struct AxisTaps {
  int count = 1;
  int index[2] = {0, 0};
  double weight[2] = {1, 0};
};

// Nearest grid point to c in [-1/2, n-1/2]; ties round up.
AxisTaps nearest(double c, int n) {
  AxisTaps taps;
  taps.index[0] = std::clamp(static_cast<int>(std::floor(c + 0.5)), 0, n - 1);
  return taps;
}

// Linear interpolation between points m and m+1 with m <= c <= m+1 (eq. 4.2's mu, 4.3's
// sigma): the weight of m is (m+1) - c, that of m+1 is c - m. Coordinates in the focal
// rectangle's border half-pixels are clamped to the border pixel centre.
AxisTaps linear(double c, int n) {
  c = std::clamp(c, 0.0, static_cast<double>(n - 1));
  const int m = std::min(static_cast<int>(std::floor(c)), n - 2);
  AxisTaps taps;
  taps.count = 2;
  taps.index[0] = m;
  taps.index[1] = m + 1;
  taps.weight[0] = (m + 1) - c;
  taps.weight[1] = c - m;
  return taps;
}

}  // namespace

ReferenceSamples reference_samples(const SlabGeometry& g, Scheme scheme, const SlabHit& hit,
                                   FocalShear shear) {
  const bool uv_linear = bilinear_in_uv(scheme);
  const bool st_linear = bilinear_in_st(scheme);
  const AxisTaps u = uv_linear ? linear(hit.grid_u, g.cameras_u) : nearest(hit.grid_u, g.cameras_u);
  const AxisTaps v = uv_linear ? linear(hit.grid_v, g.cameras_v) : nearest(hit.grid_v, g.cameras_v);
  // Each camera column's and row's own image coordinate: where the ray from that camera through
  // the point the viewing ray meets the focal plane crosses the slab's plane (geometry.h).
  const auto s_of = [&](int j) {
    const double x = hit.pixel_x + (j - hit.grid_u) * shear.x;
    return st_linear ? linear(x, g.image_width) : nearest(x, g.image_width);
  };
  const auto t_of = [&](int k) {
    const double y = hit.pixel_y + (k - hit.grid_v) * shear.y;
    return st_linear ? linear(y, g.image_height) : nearest(y, g.image_height);
  };
  // Eq. 4.5: the sum over the corners of the (u,v) cell and the (s,t) cell of the products of
  // the per-axis weights.
  ReferenceSamples out;
  for (int iv = 0; iv < v.count; ++iv) {
    const AxisTaps t = t_of(v.index[iv]);
    for (int iu = 0; iu < u.count; ++iu) {
      const AxisTaps s = s_of(u.index[iu]);
      for (int it = 0; it < t.count; ++it) {
        for (int is = 0; is < s.count; ++is) {
          ReferenceSample& sample = out.samples[static_cast<std::size_t>(out.count++)];
          sample.camera_j = u.index[iu];
          sample.camera_k = v.index[iv];
          sample.pixel_x = s.index[is];
          sample.pixel_y = t.index[it];
          sample.weight = u.weight[iu] * v.weight[iv] * s.weight[is] * t.weight[it];
        }
      }
    }
  }
  return out;
}

Rgb8 reference_value(const LightFieldView& lf, Scheme scheme, const SlabHit& hit,
                     FocalShear shear) {
  const SlabGeometry& g = lf.geometry;
  const ReferenceSamples samples = reference_samples(g, scheme, hit, shear);
  double sum[3] = {0, 0, 0};
  for (int i = 0; i < samples.count; ++i) {
    const ReferenceSample& s = samples.samples[static_cast<std::size_t>(i)];
    if (s.weight == 0) continue;
    const std::uint8_t* image =
        lf.images[static_cast<std::size_t>(g.camera_index(s.camera_j, s.camera_k))];
    if (image == nullptr) throw Error("reference renderer needs every image loaded");
    const std::uint8_t* p =
        image + 3 * (static_cast<std::size_t>(s.pixel_y) * g.image_width + s.pixel_x);
    for (int c = 0; c < 3; ++c) sum[c] += s.weight * p[c];
  }
  const auto to8 = [](double v) {
    return static_cast<std::uint8_t>(std::clamp(std::floor(v + 0.5), 0.0, 255.0));
  };
  return {to8(sum[0]), to8(sum[1]), to8(sum[2])};
}

void render_reference(const LightFieldView& lf, const Viewer& viewer, const RenderOptions& options,
                      Image& out) {
  validate(lf.geometry);
  validate(lf.geometry, viewer);
  if (lf.images.size() != static_cast<std::size_t>(lf.geometry.camera_count())) {
    throw Error("light field has " + std::to_string(lf.images.size()) + " images, geometry needs " +
                std::to_string(lf.geometry.camera_count()));
  }
  if (out.width != viewer.width || out.height != viewer.height)
    out = Image(viewer.width, viewer.height);
  const ViewerRays rays(viewer);
  const FocalShear shear = focal_shear(lf.geometry, viewer);
  for (int y = 0; y < viewer.height; ++y) {
    for (int x = 0; x < viewer.width; ++x) {
      SlabHit hit;
      const bool inside = intersect_slab(lf.geometry, rays(x, y), hit);
      out.set(x, y, inside ? reference_value(lf, options.scheme, hit, shear) : options.background);
    }
  }
}

}  // namespace lf
