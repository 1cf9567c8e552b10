// Navigation in the thesis's viewpoint units (docs/geometry.md): the eye at (Vx, Vy, Vz), (Vx, Vy)
// in units of the camera grid's half extent and Vz in units of the plane distance D, looking at a
// point in the same units (the focal-plane centre is (0, 0, -1)).
//   orbit  drag (mouse, one finger), arrow keys: the eye moves in (Vx, Vy), the look-at stays;
//   pan    shift-drag, right or middle drag, two fingers, shift+arrows, WASD: eye and look-at
//          move together;
//   zoom   wheel, pinch, + and -: Vz scales, Vz + 1 by a factor, so the eye stays in front of
//          the focal plane;
//   reset  R or Home: (0, 0, 4) looking at the centre.

import { vec3 } from './geometry.js';

export const kHome = Object.freeze({ view: vec3(0, 0, 4), look: vec3(0, 0, -1) });

export class Navigation {
  // on_change(state) is called with { view, look } after every move.
  constructor(on_change) {
    this.on_change = on_change;
    // While locked (a room member following the room's view) input moves nothing: each refused
    // move is counted and on_refused() is called, so the page can say why.
    this.locked = false;
    this.refused = 0;
    this.on_refused = () => {};
    this.reset(false);
  }

  // Whether a move by input is refused.
  refuse() {
    if (!this.locked) return false;
    ++this.refused;
    this.on_refused();
    return true;
  }

  state() { return { view: { ...this.view }, look: { ...this.look } }; }

  set(view, look = kHome.look, notify = true) {
    this.view = vec3(view.x, view.y, view.z);
    this.look = vec3(look.x, look.y, look.z);
    if (notify) this.on_change(this.state());
  }

  reset(notify = true) {
    if (notify && this.refuse()) return;
    this.set(kHome.view, kHome.look, notify);
  }

  orbit(dx, dy) {
    if (this.refuse()) return;
    this.view = vec3(clamp(this.view.x + dx, -3, 3), clamp(this.view.y + dy, -3, 3), this.view.z);
    this.on_change(this.state());
  }

  pan(dx, dy) {
    if (this.refuse()) return;
    const x = clamp(this.view.x + dx, -3, 3) - this.view.x, y = clamp(this.view.y + dy, -3, 3) - this.view.y;
    this.view = vec3(this.view.x + x, this.view.y + y, this.view.z);
    this.look = vec3(this.look.x + x, this.look.y + y, this.look.z);
    this.on_change(this.state());
  }

  // factor > 1 moves away.
  zoom(factor) {
    if (this.refuse()) return;
    const z = clamp((this.view.z + 1) * factor - 1, -0.9, 60);
    this.view = vec3(this.view.x, this.view.y, z);
    this.on_change(this.state());
  }

  // Listens to the canvas's pointer, wheel and touch events and the document's keys.
  attach(canvas, keys_target = document) {
    // A drag across the canvas's width moves the eye by one grid half extent per half width.
    const per_pixel = () => 2 / Math.max(1, canvas.clientWidth);
    let drag = null;
    canvas.addEventListener('contextmenu', (e) => e.preventDefault());
    canvas.addEventListener('pointerdown', (e) => {
      if (e.pointerType === 'touch') return;  // touches below
      canvas.setPointerCapture(e.pointerId);
      drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button !== 0 };
    });
    canvas.addEventListener('pointermove', (e) => {
      if (!drag || e.pointerType === 'touch') return;
      const dx = (e.clientX - drag.x) * per_pixel(), dy = -(e.clientY - drag.y) * per_pixel();
      drag.x = e.clientX;
      drag.y = e.clientY;
      if (drag.pan) this.pan(-dx, -dy); else this.orbit(-dx, -dy);
    });
    const end = () => { drag = null; };
    canvas.addEventListener('pointerup', end);
    canvas.addEventListener('pointercancel', end);
    canvas.addEventListener('wheel', (e) => {
      e.preventDefault();
      this.zoom(Math.exp(e.deltaY * 0.001));
    }, { passive: false });

    let touches = null;
    const touch_state = (list) => {
      const points = [...list].map((t) => ({ x: t.clientX, y: t.clientY }));
      const cx = points.reduce((s, p) => s + p.x, 0) / points.length, cy = points.reduce((s, p) => s + p.y, 0) / points.length;
      const spread = points.length > 1 ? Math.hypot(points[0].x - points[1].x, points[0].y - points[1].y) : 0;
      return { count: points.length, cx, cy, spread };
    };
    canvas.addEventListener('touchstart', (e) => { e.preventDefault(); touches = touch_state(e.touches); }, { passive: false });
    canvas.addEventListener('touchmove', (e) => {
      e.preventDefault();
      const next = touch_state(e.touches);
      if (touches && touches.count === next.count) {
        const dx = (next.cx - touches.cx) * per_pixel(), dy = -(next.cy - touches.cy) * per_pixel();
        if (next.count === 1) {
          this.orbit(-dx, -dy);
        } else {
          if (touches.spread > 0 && next.spread > 0) this.zoom(touches.spread / next.spread);
          this.pan(-dx, -dy);
        }
      }
      touches = next;
    }, { passive: false });
    canvas.addEventListener('touchend', (e) => { touches = e.touches.length ? touch_state(e.touches) : null; });

    keys_target.addEventListener('keydown', (e) => {
      if (e.target && ['INPUT', 'SELECT', 'TEXTAREA'].includes(e.target.tagName)) return;
      const step = 0.05;
      const moves = {
        ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, step], ArrowDown: [0, -step],
      };
      const pans = { a: [-step, 0], d: [step, 0], w: [0, step], s: [0, -step] };
      if (moves[e.key]) {
        if (e.shiftKey) this.pan(...moves[e.key]); else this.orbit(...moves[e.key]);
      } else if (pans[e.key.toLowerCase()] && !e.ctrlKey && !e.metaKey) {
        this.pan(...pans[e.key.toLowerCase()]);
      } else if (e.key === '+' || e.key === '=' || e.key === 'PageUp') {
        this.zoom(1 / 1.1);
      } else if (e.key === '-' || e.key === 'PageDown') {
        this.zoom(1.1);
      } else if (e.key === 'r' || e.key === 'R' || e.key === 'Home') {
        this.reset();
      } else {
        return;
      }
      e.preventDefault();
    });
  }
}

function clamp(v, lo, hi) { return Math.min(hi, Math.max(lo, v)); }
