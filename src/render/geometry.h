// The two-plane light slab and the viewer: coordinates, conventions and validation.
// docs/geometry.md is the long form of this header.
//
// World: right-handed, metres-free "scene units", y up, cameras looking towards -z.
// Camera plane z = 0 holds a U x V grid of camera centres, camera (j,k) at
//   (u_j, v_k) = (u0 + j du, v0 + k dv), the grid centred on the z axis.
// Focal plane z = -D holds the S x T pixel rectangle, centred on the axis; pixel (p,q) has its
//   centre at (s0 + (p+1/2) ds, t0 + (q+1/2) dt), q counted upwards from the bottom row.
// Images are stored as rasters, rows top to bottom: raster pixel (x, y) is pixel (p, q) =
//   (x, T-1-y). Image (j,k) pixel (p,q) holds the radiance along the ray from camera (j,k)
//   through that pixel's centre on the focal plane.
#pragma once

#include <string>

#include "common/vec3.h"

namespace lf {

struct SlabGeometry {
  int cameras_u = 16;                  // U
  int cameras_v = 16;                  // V
  double camera_spacing_u = 2.0 / 15;  // du
  double camera_spacing_v = 2.0 / 15;  // dv
  double focal_distance = 4.0;         // D: the focal plane is z = -D
  int image_width = 256;               // S, pixels
  int image_height = 256;              // T, pixels
  double pixel_pitch_s = 2.0 / 256;    // ds
  double pixel_pitch_t = 2.0 / 256;    // dt

  double u0() const { return -0.5 * (cameras_u - 1) * camera_spacing_u; }
  double v0() const { return -0.5 * (cameras_v - 1) * camera_spacing_v; }
  double s0() const { return -0.5 * image_width * pixel_pitch_s; }
  double t0() const { return -0.5 * image_height * pixel_pitch_t; }
  int camera_count() const { return cameras_u * cameras_v; }
  // Images are numbered k * U + j (rows of cameras along u, bottom row first).
  int camera_index(int j, int k) const { return k * cameras_u + j; }
  Vec3 camera_position(int j, int k) const {
    return {u0() + j * camera_spacing_u, v0() + k * camera_spacing_v, 0.0};
  }
  // The focal-plane centre of raster pixel (x, y) (y counted from the top row).
  Vec3 focal_point(double x, double y) const {
    return {s0() + (x + 0.5) * pixel_pitch_s, t0() + (image_height - y - 0.5) * pixel_pitch_t,
            -focal_distance};
  }
  std::size_t image_bytes() const {
    return static_cast<std::size_t>(image_width) * image_height * 3;
  }
};

// Throws lf::Error saying which field is unusable.
void validate(const SlabGeometry& geometry);

// A pinhole viewer. The output raster is width x height, rows top to bottom.
struct Viewer {
  Vec3 eye{0, 0, 16};
  Vec3 look_at{0, 0, -4};
  Vec3 up{0, 1, 0};
  double fov_y_degrees = 5.72;
  int width = 256;
  int height = 256;
  // Lens shift: the image window's centre offset from the view axis, in units of the window's
  // half-width and half-height ((0, 0): a symmetric frustum). A light field camera sees the focal
  // rectangle through such an off-axis window (camera_viewer).
  double shift_x = 0;
  double shift_y = 0;
  // The focal plane the view interpolates on, as its disparity: how many pixels along s a point
  // on it moves between neighbouring cameras along u. 0 is the slab's own focal plane (z = -D);
  // positive values focus farther, negative nearer (focal_disparity_from_depth converts).
  double focal_disparity = 0;
};

// Limits a viewer must respect (checked by validate).
inline constexpr int kMaxViewSize = 16384;
inline constexpr double kMaxCoordinate = 1e7;
inline constexpr double kMaxLensShift = 1e3;
inline constexpr double kMaxFieldOfView = 179;     // degrees
inline constexpr double kMaxFocalDisparity = 1e4;  // pixels per camera step, along s and along t

// Throws lf::Error before any rendering if a viewer parameter is non-finite or out of range:
// eye at or behind the focal plane, eye equal to look-at, up parallel to the view direction,
// field of view outside (0, 179] degrees, size outside [1, kMaxViewSize], lens shift beyond
// +-kMaxLensShift, focal disparity non-finite or beyond +-kMaxFocalDisparity along either axis.
void validate(const SlabGeometry& geometry, const Viewer& viewer);

// A moved focal plane z = -F (Isaksen et al.'s dynamic reparameterization). The images hold the
// rays through the slab's plane z = -D; the ray from camera j towards the point where a viewing
// ray meets z = -F crosses z = -D displaced by (u_j - u*)(1 - D/F) from where the viewing ray
// crosses it. So camera (j, k)'s sample moves, in raster pixels, by (j - grid_u) times `x` and
// (k - grid_v) times `y` (docs/geometry.md "Focal depth").
struct FocalShear {
  double x = 0, y = 0;
  bool zero() const { return x == 0 && y == 0; }
};
FocalShear focal_shear(const SlabGeometry& geometry, const Viewer& viewer);

// The disparity of the plane z = -depth, and back. Depth 0 (the camera plane) has no finite
// disparity: throws lf::Error for it and for NaN. An infinite depth has the disparity du / ds
// (parallel rays) and converts back to +infinity; larger disparities are planes behind the
// camera plane (negative depths).
double focal_disparity_from_depth(const SlabGeometry& geometry, double depth);
double focal_depth_from_disparity(const SlabGeometry& geometry, double disparity);

// The thesis's viewpoint (Vx, Vy, Vz): (Vx, Vy) in units of the camera grid's half extent, so
// (0, 0) is the centre and (+-1, +-1) the corner cameras; Vz in units of the plane distance D.
Vec3 eye_from_thesis_viewpoint(const SlabGeometry& geometry, double vx, double vy, double vz);
// The inverse mapping.
Vec3 thesis_viewpoint_from_eye(const SlabGeometry& geometry, Vec3 eye);

// The vertical field of view (degrees) at which the focal rectangle's height exactly fills the
// view of an eye looking at the focal-plane centre: the default when none is given. At most
// kMaxFieldOfView (an eye very near the focal plane sees less than the whole rectangle).
double fitting_fov_degrees(const SlabGeometry& geometry, Vec3 eye);

// A viewer at `eye` looking at the focal-plane centre, y up, with the fitting field of view.
Viewer default_viewer(const SlabGeometry& geometry, Vec3 eye, int width, int height);

// The view a light field camera at `eye` would record: S x T pixels looking along -z through an
// off-axis window onto the focal rectangle, so that the ray through raster pixel (x, y) meets the
// focal plane at focal_point(x, y). At a camera centre of the grid it sees exactly that camera's
// image; elsewhere it is the image a camera there would have taken (leave-out tests). Throws
// lf::Error unless the pixels are square (pixel_pitch_s == pixel_pitch_t, which a viewer's
// single field of view needs) and the eye is in front of the focal plane.
Viewer camera_viewer(const SlabGeometry& geometry, Vec3 eye);

// The ray through the centre of raster pixel (x, y) of the viewer: origin at the eye, direction
// not normalised (forward + offsets on an image plane at distance 1).
struct Ray {
  Vec3 origin;
  Vec3 direction;
};
Ray viewer_ray(const Viewer& viewer, double x, double y);

// The same rays with the viewer's basis computed once, for per-pixel loops.
class ViewerRays {
 public:
  explicit ViewerRays(const Viewer& viewer);
  Ray operator()(double x, double y) const {
    const double sx = (2.0 * (x + 0.5) / width_ - 1.0 + shift_x_) * tan_x_;
    const double sy = (1.0 - 2.0 * (y + 0.5) / height_ + shift_y_) * tan_y_;
    return {eye_, forward_ + sx * right_ + sy * up_};
  }

 private:
  Vec3 eye_, forward_, right_, up_;
  double tan_x_, tan_y_;
  double shift_x_, shift_y_;
  int width_, height_;
};

// Where a ray meets the two planes, in index units: camera j sits at grid_u = j, raster pixel
// (x, y) has its centre at pixel_x = x, pixel_y = y.
struct SlabHit {
  double grid_u = 0, grid_v = 0;    // (u*, v*) as continuous camera indices
  double pixel_x = 0, pixel_y = 0;  // (s*, t*) as continuous raster coordinates
};

// The ray's hit, or false if it never reaches the planes travelling towards -z or leaves the
// slab: (u*, v*) outside the camera grid's extent [0, U-1] x [0, V-1], or (s*, t*) outside the
// focal rectangle [-1/2, S-1/2] x [-1/2, T-1/2].
bool intersect_slab(const SlabGeometry& geometry, const Ray& ray, SlabHit& hit);

}  // namespace lf
