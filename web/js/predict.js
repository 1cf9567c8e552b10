// Where the user goes next (client/predict.h): predictors of the next eye positions from the
// navigation history, one observation per frame, for prefetching.

import { vec3, add, sub, scale } from './geometry.js';

// The last step repeated: p + k (p - p_prev).
export class ConstantVelocity {
  constructor() { this.last = vec3(0, 0, 0); this.previous = vec3(0, 0, 0); this.seen = 0; }
  observe(eye) { this.previous = this.last; this.last = eye; ++this.seen; }
  predict(steps) {
    if (this.seen < 2) return [];
    const step = sub(this.last, this.previous);
    const out = [];
    for (let k = 1; k <= steps; ++k) out.push(add(this.last, scale(step, k)));
    return out;
  }
}

// A Kalman filter per axis over position and velocity (constant-velocity model, white
// acceleration noise), with the C++ defaults.
export class Kalman {
  constructor(process_noise = 1e-4, measurement_noise = 1e-6) {
    this.q = process_noise;
    this.r = measurement_noise;
    this.axes = [0, 1, 2].map(() => ({ p: 0, v: 0, ppp: 1, ppv: 0, pvv: 1 }));
    this.seen = 0;
  }
  update(a, z) {
    a.p += a.v;
    const ppp = a.ppp + 2 * a.ppv + a.pvv + this.q / 4;
    const ppv = a.ppv + a.pvv + this.q / 2;
    const pvv = a.pvv + this.q;
    const s = ppp + this.r;
    const kp = ppp / s, kv = ppv / s;
    const innovation = z - a.p;
    a.p += kp * innovation;
    a.v += kv * innovation;
    a.ppp = (1 - kp) * ppp;
    a.ppv = (1 - kp) * ppv;
    a.pvv = pvv - kv * ppv;
  }
  observe(eye) {
    const z = [eye.x, eye.y, eye.z];
    for (let i = 0; i < 3; ++i) {
      if (this.seen === 0) {
        this.axes[i] = { p: z[i], v: 0, ppp: this.r, ppv: 0, pvv: 1 };
      } else {
        this.update(this.axes[i], z[i]);
      }
    }
    ++this.seen;
  }
  predict(steps) {
    if (this.seen < 2) return [];
    const [x, y, z] = this.axes;
    const out = [];
    for (let k = 1; k <= steps; ++k) out.push(vec3(x.p + k * x.v, y.p + k * y.v, z.p + k * z.v));
    return out;
  }
}

export const kPrefetchModes = ['kalman', 'velocity', 'none'];

// none, velocity, kalman; null for none.
export function make_predictor(mode) {
  switch (mode) {
    case 'none': return null;
    case 'velocity': return new ConstantVelocity();
    case 'kalman': return new Kalman();
    default: throw new Error(`unknown prefetch mode '${mode}' (none, velocity, kalman)`);
  }
}
