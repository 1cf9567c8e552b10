// The fast path's per-frame plan and per-pixel taps (render/kernel.h, render/kernel.cpp), so that
// the footprint computed here and the WebGL renderer make the same decisions as the C++ renderer
// for every pixel.
//
// For raster pixel (x, y) each slab coordinate (grid_u, grid_v, pixel_x, pixel_y) is N(x, y) / d_z
// for affine forms N and d_z, computed once per frame in double precision (make_frame_plan). The
// C++ kernel evaluates them in float: per row base = float(c0 + cy y), slope = float(cx), and per
// pixel base + slope * x, one division, one product. Math.fround reproduces that single-precision
// arithmetic exactly (each operation on floats computed in double and rounded once to float is
// the correctly rounded float result), so row_forms() and column_forms() below hand the shader
// exactly the C++ kernel's operands, and pixel_taps() is the C++ chunk_taps() pixel for pixel.

import { cross, normalize, sub, add, scale } from './geometry.js';

export const kWeightBits = 10;
export const kWeightOne = 1 << kWeightBits;
export const kCoordinateUnit = 2 * kWeightOne;

export const Scheme = Object.freeze({ kNearest: 0, kUVBilinear: 1, kSTBilinear: 2, kQuadrilinear: 3 });
export const kSchemeNames = ['nearest', 'uv-bilinear', 'st-bilinear', 'quadrilinear'];
export const bilinear_in_uv = (s) => s === Scheme.kUVBilinear || s === Scheme.kQuadrilinear;
export const bilinear_in_st = (s) => s === Scheme.kSTBilinear || s === Scheme.kQuadrilinear;

// The names lfrender --scheme takes (and the thesis's letters a-d).
export function parse_scheme(text) {
  const i = kSchemeNames.indexOf(text);
  if (i >= 0) return i;
  const letter = ['a', 'b', 'c', 'd'].indexOf(text);
  if (letter >= 0) return letter;
  throw new Error(`unknown scheme '${text}' (nearest, uv-bilinear, st-bilinear, quadrilinear)`);
}

const affine = (c0, cx, cy) => ({ c0, cx, cy });
const combine = (a, p, b, q) => affine(a * p.c0 + b * q.c0, a * p.cx + b * q.cx, a * p.cy + b * q.cy);
const scaled = (a, k) => affine(a.c0 * k, a.cx * k, a.cy * k);

// kernel.cpp's make_frame_plan, operation for operation.
export function make_frame_plan(g, viewer) {
  const forward = normalize(sub(viewer.look_at, viewer.eye));
  const right = normalize(cross(forward, viewer.up));
  const up = cross(right, forward);
  const tan_y = Math.tan(0.5 * viewer.fov_y_degrees * Math.PI / 180.0);
  const tan_x = tan_y * viewer.width / viewer.height;
  const sx0 = (1.0 / viewer.width - 1.0 + viewer.shift_x) * tan_x, sx1 = 2.0 * tan_x / viewer.width;
  const sy0 = (1.0 - 1.0 / viewer.height + viewer.shift_y) * tan_y, sy1 = -2.0 * tan_y / viewer.height;
  const d0 = add(add(forward, scale(right, sx0)), scale(up, sy0));
  const ddx = scale(right, sx1);
  const ddy = scale(up, sy1);
  const dx = affine(d0.x, ddx.x, ddy.x);
  const dy = affine(d0.y, ddx.y, ddy.y);
  const dz = affine(d0.z, ddx.z, ddy.z);

  const e = viewer.eye;
  const to_focal = g.focal_distance + e.z;
  const t_top = g.t0() + g.image_height * g.pixel_pitch_t;
  const plan = {
    width: viewer.width, height: viewer.height,
    cameras_u: g.cameras_u, cameras_v: g.cameras_v,
    image_width: g.image_width, image_height: g.image_height,
    grid_u: scaled(combine(e.x - g.u0(), dz, -e.z, dx), 1.0 / g.camera_spacing_u),
    grid_v: scaled(combine(e.y - g.v0(), dz, -e.z, dy), 1.0 / g.camera_spacing_v),
    pixel_x: scaled(combine(e.x - g.s0() - 0.5 * g.pixel_pitch_s, dz, -to_focal, dx), 1.0 / g.pixel_pitch_s),
    pixel_y: scaled(combine(t_top - e.y - 0.5 * g.pixel_pitch_t, dz, to_focal, dy), 1.0 / g.pixel_pitch_t),
    dz,
  };
  const s = Math.abs(dz.c0) + Math.abs(dz.cx) * viewer.width + Math.abs(dz.cy) * viewer.height;
  const k = s > 0 && Number.isFinite(s) ? 1.0 / s : 1.0;
  plan.dz = scaled(plan.dz, k);
  plan.grid_u = scaled(plan.grid_u, k * kCoordinateUnit);
  plan.grid_v = scaled(plan.grid_v, k * kCoordinateUnit);
  plan.pixel_x = scaled(plan.pixel_x, k * kCoordinateUnit);
  plan.pixel_y = scaled(plan.pixel_y, k * kCoordinateUnit);
  return plan;
}

const f = Math.fround;
const kForms = ['dz', 'grid_u', 'grid_v', 'pixel_x', 'pixel_y'];

// Per raster row y, the five forms' float bases float(c0 + cy y): Float32Array of height x 5.
export function row_forms(plan) {
  const out = new Float32Array(plan.height * 5);
  for (let y = 0; y < plan.height; ++y) {
    for (let i = 0; i < 5; ++i) {
      const a = plan[kForms[i]];
      out[y * 5 + i] = a.c0 + a.cy * y;
    }
  }
  return out;
}

// Per raster column x, the five forms' float slopes times x, float(cx) * x rounded to float:
// Float32Array of width x 5. (The slope is the same on every row.)
export function column_forms(plan) {
  const out = new Float32Array(plan.width * 5);
  for (let i = 0; i < 5; ++i) {
    const slope = f(plan[kForms[i]].cx);
    for (let x = 0; x < plan.width; ++x) out[x * 5 + i] = slope * x;
  }
  return out;
}

// The slab's edges widened by a few float rounding errors (kernel.h's edge_slack).
export function edge_slack(n) {
  const relative = f(f(1e-6) * n);
  return relative > f(1e-5) ? relative : f(1e-5);
}

// The bounds of each coordinate inside the widened slab, in coordinate units, and each axis's
// last tap value, as chunk_taps computes them: what the shader gets as uniforms.
export function slab_bounds(plan, scheme) {
  const unit = kCoordinateUnit;
  const su = edge_slack(plan.cameras_u), sv = edge_slack(plan.cameras_v);
  const sx = edge_slack(plan.image_width), sy = edge_slack(plan.image_height);
  const last = (linear, count) => (linear ? (count - 1) * kWeightOne : count - 1);
  const uv = bilinear_in_uv(scheme), st = bilinear_in_st(scheme);
  return {
    min: [f(-su * unit), f(-sv * unit), f(f(-0.5 - sx) * unit), f(f(-0.5 - sy) * unit)],
    max: [f(f(plan.cameras_u - 1 + su) * unit), f(f(plan.cameras_v - 1 + sv) * unit),
          f(f(f(plan.image_width - 0.5) + sx) * unit), f(f(f(plan.image_height - 0.5) + sy) * unit)],
    last: [last(uv, plan.cameras_u), last(uv, plan.cameras_v), last(st, plan.image_width), last(st, plan.image_height)],
  };
}

// One axis's taps from its coordinate c (kernel.h's axis_tap), into out[at], out[at+1], out[at+2]:
// first index, second index, second weight (a nearest axis: first index only, the others equal
// to it and 0).
function axis_tap(linear, c, last, out, at) {
  const half_units = c | 0;  // truncation, as the C++ static_cast<int>
  const r = linear ? (half_units + 1) >> 1 : (half_units + kWeightOne) >> (kWeightBits + 1);
  const low = r > 0 ? r : 0;
  const q = low < last ? low : last;
  if (linear) {
    const w = q & (kWeightOne - 1);
    out[at] = q >> kWeightBits;
    out[at + 1] = (q >> kWeightBits) + ((w + kWeightOne - 1) >> kWeightBits);
    out[at + 2] = w;
  } else {
    out[at] = q;
    out[at + 1] = q;
    out[at + 2] = 0;
  }
}

// Walks every pixel of the frame with the C++ kernel's float arithmetic and calls
// pixel(x, y, taps) for rays that meet the slab: taps is an Int32Array of 12 (per axis u, v, s, t:
// first index, second index, second weight), reused between calls.
export function for_each_covered_pixel(plan, scheme, pixel) {
  const rows = row_forms(plan), cols = column_forms(plan);
  const b = slab_bounds(plan, scheme);
  const uv = bilinear_in_uv(scheme), st = bilinear_in_st(scheme);
  const taps = new Int32Array(12);
  const [min_u, min_v, min_x, min_y] = b.min, [max_u, max_v, max_x, max_y] = b.max;
  const [last_u, last_v, last_s, last_t] = b.last;
  for (let y = 0; y < plan.height; ++y) {
    const r = y * 5;
    const dz_b = rows[r], u_b = rows[r + 1], v_b = rows[r + 2], x_b = rows[r + 3], y_b = rows[r + 4];
    for (let x = 0; x < plan.width; ++x) {
      const c = x * 5;
      const dz = f(dz_b + cols[c]);
      const inv = f(1 / dz);
      const u = f(f(u_b + cols[c + 1]) * inv);
      const v = f(f(v_b + cols[c + 2]) * inv);
      const px = f(f(x_b + cols[c + 3]) * inv);
      const py = f(f(y_b + cols[c + 4]) * inv);
      if (!(dz < 0 && u >= min_u && u <= max_u && v >= min_v && v <= max_v &&
            px >= min_x && px <= max_x && py >= min_y && py <= max_y)) continue;
      axis_tap(uv, u, last_u, taps, 0);
      axis_tap(uv, v, last_v, taps, 3);
      axis_tap(st, px, last_s, taps, 6);
      axis_tap(st, py, last_t, taps, 9);
      pixel(x, y, taps);
    }
  }
}
