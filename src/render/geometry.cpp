#include "render/geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <type_traits>

#include "common/error.h"

namespace lf {
namespace {

// `what` is a message, or a function making one: validation runs for every frame a server
// renders, so a message with numbers in it is only formatted (and allocated) on failure.
template <class What>
void require(bool ok, const What& what) {
  if (ok) return;
  if constexpr (std::is_invocable_v<What>) {
    throw Error(what());
  } else {
    throw Error(what);
  }
}

bool positive_finite(double v) {
  return std::isfinite(v) && v > 0;
}

}  // namespace

void validate(const SlabGeometry& g) {
  require(g.cameras_u >= 2 && g.cameras_u <= 4096 && g.cameras_v >= 2 && g.cameras_v <= 4096, [&] {
    return "camera grid " + std::to_string(g.cameras_u) + "x" + std::to_string(g.cameras_v) +
           " is out of range (each side 2..4096)";
  });
  require(g.image_width >= 2 && g.image_width <= 16384 && g.image_height >= 2 &&
              g.image_height <= 16384,
          [&] {
            return "image size " + std::to_string(g.image_width) + "x" +
                   std::to_string(g.image_height) + " is out of range (each side 2..16384)";
          });
  require(positive_finite(g.camera_spacing_u) && positive_finite(g.camera_spacing_v),
          "camera spacing must be positive and finite");
  require(positive_finite(g.pixel_pitch_s) && positive_finite(g.pixel_pitch_t),
          "pixel pitch must be positive and finite");
  require(positive_finite(g.focal_distance), "focal distance must be positive and finite");
}

void validate(const SlabGeometry& g, const Viewer& v) {
  require(is_finite(v.eye), "eye position is not finite");
  require(is_finite(v.look_at), "look-at point is not finite");
  require(is_finite(v.up), "up vector is not finite");
  require(std::isfinite(v.fov_y_degrees), "field of view is not finite");
  require(std::isfinite(v.shift_x) && std::isfinite(v.shift_y), "lens shift is not finite");
  require(std::abs(v.shift_x) <= kMaxLensShift && std::abs(v.shift_y) <= kMaxLensShift, [&] {
    return "lens shift must be within +-" + std::to_string(static_cast<int>(kMaxLensShift));
  });
  const auto in_range = [](Vec3 p) {
    return std::abs(p.x) <= kMaxCoordinate && std::abs(p.y) <= kMaxCoordinate &&
           std::abs(p.z) <= kMaxCoordinate;
  };
  require(in_range(v.eye) && in_range(v.look_at),
          "eye and look-at coordinates must be within +-1e7 scene units");
  require(v.width >= 1 && v.width <= kMaxViewSize && v.height >= 1 && v.height <= kMaxViewSize,
          [&] {
            return "view size " + std::to_string(v.width) + "x" + std::to_string(v.height) +
                   " is out of range (each side 1.." + std::to_string(kMaxViewSize) + ")";
          });
  require(std::isfinite(v.focal_disparity), "focal disparity is not finite");
  const FocalShear shear = focal_shear(g, v);
  require(std::abs(shear.x) <= kMaxFocalDisparity && std::abs(shear.y) <= kMaxFocalDisparity, [&] {
    return "focal disparity " + std::to_string(v.focal_disparity) + " (" + std::to_string(shear.x) +
           " x " + std::to_string(shear.y) + " pixels per camera step along s and t) is beyond +-" +
           std::to_string(static_cast<int>(kMaxFocalDisparity));
  });
  require(v.eye.z > -g.focal_distance, [&] {
    return "eye at (" + std::to_string(v.eye.x) + ", " + std::to_string(v.eye.y) + ", " +
           std::to_string(v.eye.z) +
           ") is not in front of the focal plane z = " + std::to_string(-g.focal_distance);
  });
  require(v.fov_y_degrees > 0 && v.fov_y_degrees <= kMaxFieldOfView, [&] {
    return "field of view " + std::to_string(v.fov_y_degrees) + " degrees is outside (0, 179]";
  });
  const Vec3 forward = v.look_at - v.eye;
  const double distance = length(forward);
  require(distance > 1e-12 * std::max(1.0, length(v.eye)), "look-at point coincides with the eye");
  const double up_length = length(v.up);
  require(up_length > 0, "up vector is zero");
  require(std::isfinite(up_length), "up vector is too long");
  const Vec3 side = cross(forward / distance, v.up / up_length);
  require(length(side) > 1e-9, "up vector is parallel to the viewing direction");
}

FocalShear focal_shear(const SlabGeometry& g, const Viewer& v) {
  // The disparity along s is (1 - D/F) du / ds; the same plane moves samples along t by
  // (1 - D/F) dv / dt, downwards in raster rows for a camera higher up.
  const double shift = v.focal_disparity * g.pixel_pitch_s / g.camera_spacing_u;  // 1 - D/F
  return {v.focal_disparity, -shift * g.camera_spacing_v / g.pixel_pitch_t};
}

double focal_disparity_from_depth(const SlabGeometry& g, double depth) {
  require(!std::isnan(depth), "focal depth is not a number");
  require(depth != 0, "focal depth 0 is the camera plane, which has no finite disparity");
  return (1.0 - g.focal_distance / depth) * g.camera_spacing_u / g.pixel_pitch_s;
}

double focal_depth_from_disparity(const SlabGeometry& g, double disparity) {
  require(!std::isnan(disparity), "focal disparity is not a number");
  const double shift = disparity * g.pixel_pitch_s / g.camera_spacing_u;  // 1 - D/F
  if (shift == 1.0) return std::numeric_limits<double>::infinity();
  return g.focal_distance / (1.0 - shift);
}

Vec3 eye_from_thesis_viewpoint(const SlabGeometry& g, double vx, double vy, double vz) {
  return {vx * -g.u0(), vy * -g.v0(), vz * g.focal_distance};
}

Vec3 thesis_viewpoint_from_eye(const SlabGeometry& g, Vec3 eye) {
  return {eye.x / -g.u0(), eye.y / -g.v0(), eye.z / g.focal_distance};
}

double fitting_fov_degrees(const SlabGeometry& g, Vec3 eye) {
  const Vec3 centre{0, 0, -g.focal_distance};
  const double half_height = 0.5 * g.image_height * g.pixel_pitch_t;
  // An eye close to the focal plane would need nearly 180 degrees: clamped to the widest field
  // validate() accepts, so that any eye in front of the plane has a usable default.
  return std::min(kMaxFieldOfView,
                  2.0 * std::atan(half_height / length(centre - eye)) * 180.0 / std::numbers::pi);
}

Viewer default_viewer(const SlabGeometry& g, Vec3 eye, int width, int height) {
  Viewer v;
  v.eye = eye;
  v.look_at = {0, 0, -g.focal_distance};
  v.up = {0, 1, 0};
  v.fov_y_degrees = fitting_fov_degrees(g, eye);
  v.width = width;
  v.height = height;
  return v;
}

Viewer camera_viewer(const SlabGeometry& g, Vec3 eye) {
  validate(g);
  if (std::abs(g.pixel_pitch_s - g.pixel_pitch_t) > 1e-9 * g.pixel_pitch_s) {
    throw Error("a camera's view needs square pixels; the pixel pitch is " +
                std::to_string(g.pixel_pitch_s) + " x " + std::to_string(g.pixel_pitch_t));
  }
  const double to_focal = g.focal_distance + eye.z;
  require(std::isfinite(to_focal) && to_focal > 0, [&] {
    return "eye z = " + std::to_string(eye.z) +
           " is not in front of the focal plane z = " + std::to_string(-g.focal_distance);
  });
  // The window is the focal rectangle itself: half-height T dt / 2 at distance D + E_z, centred
  // on (0, 0, -D), i.e. shifted by -E_x, -E_y from the view axis.
  const double half_width = 0.5 * g.image_width * g.pixel_pitch_s;
  const double half_height = 0.5 * g.image_height * g.pixel_pitch_t;
  Viewer v;
  v.eye = eye;
  v.look_at = {eye.x, eye.y, -g.focal_distance};
  v.up = {0, 1, 0};
  v.fov_y_degrees = 2.0 * std::atan(half_height / to_focal) * 180.0 / std::numbers::pi;
  v.width = g.image_width;
  v.height = g.image_height;
  v.shift_x = -eye.x / half_width;
  v.shift_y = -eye.y / half_height;
  validate(g, v);
  return v;
}

ViewerRays::ViewerRays(const Viewer& v)
    : eye_(v.eye),
      forward_(normalize(v.look_at - v.eye)),
      right_(normalize(cross(forward_, v.up))),
      up_(cross(right_, forward_)),
      tan_y_(std::tan(0.5 * v.fov_y_degrees * std::numbers::pi / 180.0)),
      shift_x_(v.shift_x),
      shift_y_(v.shift_y),
      width_(v.width),
      height_(v.height) {
  tan_x_ = tan_y_ * v.width / v.height;
}

Ray viewer_ray(const Viewer& v, double x, double y) {
  return ViewerRays(v)(x, y);
}

bool intersect_slab(const SlabGeometry& g, const Ray& ray, SlabHit& hit) {
  const Vec3& e = ray.origin;
  const Vec3& d = ray.direction;
  if (!(d.z < 0)) return false;  // parallel to the planes or travelling away from them
  const double to_camera_plane = -e.z / d.z;
  const double to_focal_plane = (-g.focal_distance - e.z) / d.z;
  const double u = e.x + to_camera_plane * d.x;
  const double v = e.y + to_camera_plane * d.y;
  const double s = e.x + to_focal_plane * d.x;
  const double t = e.y + to_focal_plane * d.y;
  hit.grid_u = (u - g.u0()) / g.camera_spacing_u;
  hit.grid_v = (v - g.v0()) / g.camera_spacing_v;
  hit.pixel_x = (s - g.s0()) / g.pixel_pitch_s - 0.5;
  hit.pixel_y = (g.t0() + g.image_height * g.pixel_pitch_t - t) / g.pixel_pitch_t - 0.5;
  return hit.grid_u >= 0 && hit.grid_u <= g.cameras_u - 1 && hit.grid_v >= 0 &&
         hit.grid_v <= g.cameras_v - 1 && hit.pixel_x >= -0.5 &&
         hit.pixel_x <= g.image_width - 0.5 && hit.pixel_y >= -0.5 &&
         hit.pixel_y <= g.image_height - 0.5;
}

}  // namespace lf
