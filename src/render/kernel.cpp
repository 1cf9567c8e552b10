#include "render/kernel.h"

#include <cmath>
#include <numbers>

namespace lf::detail {
namespace {

// a * p + b * q, coefficient by coefficient.
Affine combine(double a, const Affine& p, double b, const Affine& q) {
  return {a * p.c0 + b * q.c0, a * p.cx + b * q.cx, a * p.cy + b * q.cy};
}

Affine scaled(const Affine& a, double k) {
  return {a.c0 * k, a.cx * k, a.cy * k};
}

}  // namespace

FramePlan make_frame_plan(const SlabGeometry& g, const Viewer& viewer) {
  // The ray direction through the centre of raster pixel (x, y), as geometry.h's ViewerRays
  // builds it: forward + sx(x) right + sy(y) up with sx, sy affine in x and y.
  const Vec3 forward = normalize(viewer.look_at - viewer.eye);
  const Vec3 right = normalize(cross(forward, viewer.up));
  const Vec3 up = cross(right, forward);
  const double tan_y = std::tan(0.5 * viewer.fov_y_degrees * std::numbers::pi / 180.0);
  const double tan_x = tan_y * viewer.width / viewer.height;
  const double sx0 = (1.0 / viewer.width - 1.0 + viewer.shift_x) * tan_x,
               sx1 = 2.0 * tan_x / viewer.width;
  const double sy0 = (1.0 - 1.0 / viewer.height + viewer.shift_y) * tan_y,
               sy1 = -2.0 * tan_y / viewer.height;
  const Vec3 d0 = forward + sx0 * right + sy0 * up;
  const Vec3 ddx = sx1 * right;
  const Vec3 ddy = sy1 * up;
  const Affine dx{d0.x, ddx.x, ddy.x};
  const Affine dy{d0.y, ddx.y, ddy.y};
  const Affine dz{d0.z, ddx.z, ddy.z};

  // Each slab coordinate times d_z (see geometry.cpp's intersect_slab for the same in closed
  // form): grid_u = ((Ex - u0) dz - Ez dx) / (du dz), pixel_x = ((Ex - s0 - ds/2) dz -
  // (D + Ez) dx) / (ds dz), pixel_y = ((t_top - Ey - dt/2) dz + (D + Ez) dy) / (dt dz).
  const Vec3 e = viewer.eye;
  const double to_focal = g.focal_distance + e.z;
  const double t_top = g.t0() + g.image_height * g.pixel_pitch_t;
  FramePlan plan;
  plan.width = viewer.width;
  plan.height = viewer.height;
  plan.cameras_u = g.cameras_u;
  plan.cameras_v = g.cameras_v;
  plan.image_width = g.image_width;
  plan.image_height = g.image_height;
  plan.grid_u = scaled(combine(e.x - g.u0(), dz, -e.z, dx), 1.0 / g.camera_spacing_u);
  plan.grid_v = scaled(combine(e.y - g.v0(), dz, -e.z, dy), 1.0 / g.camera_spacing_v);
  plan.pixel_x = scaled(combine(e.x - g.s0() - 0.5 * g.pixel_pitch_s, dz, -to_focal, dx),
                        1.0 / g.pixel_pitch_s);
  plan.pixel_y =
      scaled(combine(t_top - e.y - 0.5 * g.pixel_pitch_t, dz, to_focal, dy), 1.0 / g.pixel_pitch_t);
  plan.dz = dz;

  // Numerators and denominator share any scale; bring d_z to order one so that float holds
  // every form comfortably whatever the eye's distance. The numerators also carry the coordinates'
  // unit (kCoordinateUnit), a power of two, so the float coordinates are exactly that many times
  // the unscaled ones.
  const double scale =
      std::abs(dz.c0) + std::abs(dz.cx) * viewer.width + std::abs(dz.cy) * viewer.height;
  const double k = scale > 0 && std::isfinite(scale) ? 1.0 / scale : 1.0;
  plan.dz = scaled(plan.dz, k);
  plan.grid_u = scaled(plan.grid_u, k * kCoordinateUnit);
  plan.grid_v = scaled(plan.grid_v, k * kCoordinateUnit);
  plan.pixel_x = scaled(plan.pixel_x, k * kCoordinateUnit);
  plan.pixel_y = scaled(plan.pixel_y, k * kCoordinateUnit);

  // Shears are ratios of two coordinates in the same unit: the unit and the scale cancel.
  const FocalShear shear = focal_shear(g, viewer);
  plan.shear_x = static_cast<float>(shear.x);
  plan.shear_y = static_cast<float>(shear.y);
  plan.refocused = plan.shear_x != 0 || plan.shear_y != 0;
  return plan;
}

}  // namespace lf::detail
