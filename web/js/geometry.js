// The two-plane light slab and the viewer (render/geometry.h; docs/geometry.md is the long form):
// the same coordinates, conventions, mappings and validation, in the same double-precision
// arithmetic, operation for operation, so that a viewer built here is the one lfrender builds.

// ---- 3-vectors (common/vec3.h) ------------------------------------------------------------------

export const vec3 = (x, y, z) => ({ x, y, z });
export const add = (a, b) => vec3(a.x + b.x, a.y + b.y, a.z + b.z);
export const sub = (a, b) => vec3(a.x - b.x, a.y - b.y, a.z - b.z);
export const scale = (a, s) => vec3(a.x * s, a.y * s, a.z * s);
export const dot = (a, b) => a.x * b.x + a.y * b.y + a.z * b.z;
export const cross = (a, b) => vec3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
export const length = (a) => Math.sqrt(dot(a, a));
export const normalize = (a) => { const l = length(a); return vec3(a.x / l, a.y / l, a.z / l); };
export const is_finite = (a) => Number.isFinite(a.x) && Number.isFinite(a.y) && Number.isFinite(a.z);

// ---- The slab -----------------------------------------------------------------------------------

// A SlabGeometry: the fields of the C++ struct, with its derived quantities.
export class SlabGeometry {
  constructor(fields) {
    this.cameras_u = fields.cameras_u;
    this.cameras_v = fields.cameras_v;
    this.camera_spacing_u = fields.camera_spacing_u;
    this.camera_spacing_v = fields.camera_spacing_v;
    this.focal_distance = fields.focal_distance;
    this.image_width = fields.image_width;
    this.image_height = fields.image_height;
    this.pixel_pitch_s = fields.pixel_pitch_s;
    this.pixel_pitch_t = fields.pixel_pitch_t;
  }
  u0() { return -0.5 * (this.cameras_u - 1) * this.camera_spacing_u; }
  v0() { return -0.5 * (this.cameras_v - 1) * this.camera_spacing_v; }
  s0() { return -0.5 * this.image_width * this.pixel_pitch_s; }
  t0() { return -0.5 * this.image_height * this.pixel_pitch_t; }
  camera_count() { return this.cameras_u * this.cameras_v; }
  camera_index(j, k) { return k * this.cameras_u + j; }
}

// METADATA's geometry (convert::geometry_of).
export function geometry_of(metadata) { return new SlabGeometry(metadata); }

// Throws Error saying which field is unusable (render/geometry.cpp's validate(geometry)).
export function validate_geometry(g) {
  const positive_finite = (v) => Number.isFinite(v) && v > 0;
  if (!(g.cameras_u >= 2 && g.cameras_u <= 4096 && g.cameras_v >= 2 && g.cameras_v <= 4096)) {
    throw new Error(`camera grid ${g.cameras_u}x${g.cameras_v} is out of range (each side 2..4096)`);
  }
  if (!(g.image_width >= 2 && g.image_width <= 16384 && g.image_height >= 2 && g.image_height <= 16384)) {
    throw new Error(`image size ${g.image_width}x${g.image_height} is out of range (each side 2..16384)`);
  }
  if (!positive_finite(g.camera_spacing_u) || !positive_finite(g.camera_spacing_v)) throw new Error('camera spacing must be positive and finite');
  if (!positive_finite(g.pixel_pitch_s) || !positive_finite(g.pixel_pitch_t)) throw new Error('pixel pitch must be positive and finite');
  if (!positive_finite(g.focal_distance)) throw new Error('focal distance must be positive and finite');
}

// ---- The viewer ---------------------------------------------------------------------------------

// A pinhole viewer, output raster width x height, rows top to bottom (the C++ Viewer).
export function make_viewer({ eye, look_at, up = vec3(0, 1, 0), fov_y_degrees, width, height, shift_x = 0, shift_y = 0 }) {
  return { eye, look_at, up, fov_y_degrees, width, height, shift_x, shift_y };
}

export const kMaxViewSize = 16384;
export const kMaxCoordinate = 1e7;
export const kMaxLensShift = 1e3;

// Throws Error before any rendering if a viewer parameter is unusable (validate(geometry, viewer)).
export function validate_viewer(g, v) {
  const require = (ok, what) => { if (!ok) throw new Error(what); };
  require(is_finite(v.eye), 'eye position is not finite');
  require(is_finite(v.look_at), 'look-at point is not finite');
  require(is_finite(v.up), 'up vector is not finite');
  require(Number.isFinite(v.fov_y_degrees), 'field of view is not finite');
  require(Number.isFinite(v.shift_x) && Number.isFinite(v.shift_y), 'lens shift is not finite');
  require(Math.abs(v.shift_x) <= kMaxLensShift && Math.abs(v.shift_y) <= kMaxLensShift, `lens shift must be within +-${kMaxLensShift}`);
  const in_range = (p) => Math.abs(p.x) <= kMaxCoordinate && Math.abs(p.y) <= kMaxCoordinate && Math.abs(p.z) <= kMaxCoordinate;
  require(in_range(v.eye) && in_range(v.look_at), 'eye and look-at coordinates must be within +-1e7 scene units');
  require(Number.isInteger(v.width) && Number.isInteger(v.height) && v.width >= 1 && v.width <= kMaxViewSize &&
          v.height >= 1 && v.height <= kMaxViewSize,
          `view size ${v.width}x${v.height} is out of range (each side 1..${kMaxViewSize})`);
  require(v.fov_y_degrees > 0 && v.fov_y_degrees <= 179, `field of view ${v.fov_y_degrees} degrees is outside (0, 179]`);
  require(v.eye.z > -g.focal_distance, `eye z = ${v.eye.z} is not in front of the focal plane z = ${-g.focal_distance}`);
  const forward = sub(v.look_at, v.eye);
  const distance = length(forward);
  require(distance > 1e-12 * Math.max(1.0, length(v.eye)), 'look-at point coincides with the eye');
  const up_length = length(v.up);
  require(up_length > 0, 'up vector is zero');
  require(Number.isFinite(up_length), 'up vector is too long');
  const side = cross(scale(forward, 1 / distance), scale(v.up, 1 / up_length));
  require(length(side) > 1e-9, 'up vector is parallel to the viewing direction');
}

// The thesis's viewpoint (Vx, Vy, Vz): (Vx, Vy) in units of the camera grid's half extent, Vz in
// units of the plane distance D.
export function eye_from_thesis_viewpoint(g, vx, vy, vz) {
  return vec3(vx * -g.u0(), vy * -g.v0(), vz * g.focal_distance);
}
export function thesis_viewpoint_from_eye(g, eye) {
  return vec3(eye.x / -g.u0(), eye.y / -g.v0(), eye.z / g.focal_distance);
}

// The vertical field of view at which the focal rectangle's height fills the view of an eye
// looking at the focal-plane centre.
export function fitting_fov_degrees(g, eye) {
  const centre = vec3(0, 0, -g.focal_distance);
  const half_height = 0.5 * g.image_height * g.pixel_pitch_t;
  return 2.0 * Math.atan(half_height / length(sub(centre, eye))) * 180.0 / Math.PI;
}

// A viewer at `eye` looking at the focal-plane centre, y up, with the fitting field of view.
export function default_viewer(g, eye, width, height) {
  return make_viewer({
    eye, look_at: vec3(0, 0, -g.focal_distance), up: vec3(0, 1, 0),
    fov_y_degrees: fitting_fov_degrees(g, eye), width, height,
  });
}

// The viewer of a thesis viewpoint with an optional look-at in the same normalised units (the
// focal-plane centre is (0, 0, -1)): client/path.h's viewer_at.
export function viewer_at(g, view, look_at, width, height) {
  const eye = eye_from_thesis_viewpoint(g, view.x, view.y, view.z);
  const v = default_viewer(g, eye, width, height);
  if (look_at) {
    v.look_at = eye_from_thesis_viewpoint(g, look_at.x, look_at.y, look_at.z);
    v.fov_y_degrees = fitting_fov_degrees(g, eye);
  }
  return v;
}
