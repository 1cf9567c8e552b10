// The reference renderer: per pixel, the viewer's ray in double precision, its intersections
// with both planes, and the thesis's equations as written. Clarity over speed; the fast path in
// render.cpp is tested against it.
#include <algorithm>
#include <cassert>
#include <cmath>

#include "common/error.h"
#include "render/depth_corrected.h"
#include "render/depth_map.h"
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
  if (needs_depth(scheme))
    throw Error(
        "the depth-corrected scheme's samples need the depth maps (reference_depth_samples)");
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

ReferenceSamples reference_depth_samples(const LightFieldView& lf, const SlabHit& hit,
                                         double* surface_disparity) {
  const SlabGeometry& g = lf.geometry;
  check_depth(lf, Scheme::kDepthCorrected);
  const AxisTaps u = linear(hit.grid_u, g.cameras_u);
  const AxisTaps v = linear(hit.grid_v, g.cameras_v);
  const double r = row_disparity_ratio(g);

  struct Camera {
    int j, k;
    double weight;
    double du, dv;  // (j - u*), (k - v*) r: a disparity's move along x and y
    const float* map;
  };
  Camera cameras[4];
  for (int iv = 0; iv < 2; ++iv) {
    for (int iu = 0; iu < 2; ++iu) {
      Camera& c = cameras[2 * iv + iu];
      c.j = u.index[iu];
      c.k = v.index[iv];
      // Step 1: an axis weight under the minimum counts as 0.
      const auto axis_weight = [](double w) { return w < detail::kMinAxisWeight ? 0.0 : w; };
      c.weight = axis_weight(u.weight[iu]) * axis_weight(v.weight[iv]);
      c.du = c.j - hit.grid_u;
      c.dv = (c.k - hit.grid_v) * r;
      c.map = lf.disparities[static_cast<std::size_t>(g.camera_index(c.j, c.k))];
      if (c.weight > 0 && c.map == nullptr)
        throw Error("reference renderer needs every depth map loaded");
    }
  }
  // A camera's map at the projection of the ray's point of disparity d.
  const auto map_at = [&](const Camera& c, double d) {
    const AxisTaps s = nearest(hit.pixel_x + c.du * d, g.image_width);
    const AxisTaps t = nearest(hit.pixel_y + c.dv * d, g.image_height);
    return static_cast<double>(
        c.map[static_cast<std::size_t>(t.index[0]) * g.image_width + s.index[0]]);
  };

  // Steps 2 and 3: each camera's proposal, the nearest that holds.
  int heaviest = 0;
  for (int i = 1; i < 4; ++i) {
    if (cameras[i].weight > cameras[heaviest].weight) heaviest = i;
  }
  double surface = 0, fallback = 0;
  bool found = false;
  for (int i = 0; i < 4; ++i) {
    const Camera& c = cameras[i];
    if (c.weight == 0) continue;  // a camera the ray does not weigh proposes nothing
    double previous = 0, d = map_at(c, 0);
    for (int step = 0; step < detail::kDepthRefinements; ++step) {
      previous = d;
      d = map_at(c, d);
    }
    const double moved = std::max(std::abs(c.du), std::abs(c.dv)) * std::abs(d - previous);
    if (moved <= detail::kDepthConsistencyPixels && (!found || d < surface)) {
      surface = d;
      found = true;
    }
    if (i == heaviest) fallback = d;
  }
  if (!found) surface = fallback;
  if (surface_disparity != nullptr) *surface_disparity = surface;

  // Step 4: who sees that point, and the weights scaled over them.
  double seen_weight = 0;
  bool seen[4];
  for (int i = 0; i < 4; ++i) {
    seen[i] = cameras[i].weight > 0 &&
              map_at(cameras[i], surface) >= surface - detail::kOcclusionTolerance;
    if (seen[i]) seen_weight += cameras[i].weight;
  }
  double scale[4];
  for (int i = 0; i < 4; ++i) scale[i] = seen[i] ? cameras[i].weight / seen_weight : 0;
  if (seen_weight == 0) scale[heaviest] = 1;

  // Step 5: bilinear in (s,t) at each seen camera's projection.
  ReferenceSamples out;
  for (int i = 0; i < 4; ++i) {
    if (scale[i] == 0) continue;
    const Camera& c = cameras[i];
    const AxisTaps s = linear(hit.pixel_x + c.du * surface, g.image_width);
    const AxisTaps t = linear(hit.pixel_y + c.dv * surface, g.image_height);
    for (int it = 0; it < 2; ++it) {
      for (int is = 0; is < 2; ++is) {
        ReferenceSample& sample = out.samples[static_cast<std::size_t>(out.count++)];
        sample.camera_j = c.j;
        sample.camera_k = c.k;
        sample.pixel_x = s.index[is];
        sample.pixel_y = t.index[it];
        sample.weight = scale[i] * s.weight[is] * t.weight[it];
      }
    }
  }
  return out;
}

Rgb8 reference_value(const LightFieldView& lf, Scheme scheme, const SlabHit& hit,
                     FocalShear shear) {
  const SlabGeometry& g = lf.geometry;
  const ReferenceSamples samples = needs_depth(scheme) ? reference_depth_samples(lf, hit)
                                                       : reference_samples(g, scheme, hit, shear);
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
  check_depth(lf, options.scheme);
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
