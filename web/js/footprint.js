// A frame's footprint (render/footprint.h): the (camera image, tile) pairs the renderer reads with
// non-zero weight for one view, computed by the kernel's own per-pixel taps (kernel.js), so it is
// the C++ footprint exactly: rendering with only these tiles resident gives the same pixels.

import { for_each_covered_pixel, make_frame_plan } from './kernel.js';
import { validate_geometry, validate_viewer } from './geometry.js';

export class Footprint {
  constructor(cameras, grid) {
    this.cameras = cameras;
    this.grid = grid;
    this.flags = new Uint8Array(cameras * grid.count());
  }
  add(camera, tile) { this.flags[camera * this.grid.count() + tile] = 1; }
  contains(camera, tile) { return this.flags[camera * this.grid.count() + tile] !== 0; }
  // [{camera, tile}], ascending by camera, then tile.
  tiles() {
    const out = [];
    const per = this.grid.count();
    for (let i = 0; i < this.flags.length; ++i) {
      if (this.flags[i]) out.push({ camera: Math.floor(i / per), tile: i % per });
    }
    return out;
  }
  tile_count() { return this.flags.reduce((n, v) => n + v, 0); }
  image_count() {
    const per = this.grid.count();
    let n = 0;
    for (let c = 0; c < this.cameras; ++c) {
      if (this.flags.subarray(c * per, (c + 1) * per).some((v) => v)) ++n;
    }
    return n;
  }
}

// Throws Error for an invalid geometry or viewer (compute_footprint).
export function compute_footprint(g, viewer, scheme, grid) {
  validate_geometry(g);
  validate_viewer(g, viewer);
  const footprint = new Footprint(g.camera_count(), grid);
  const ts = grid.tile_size;
  const tile_column = new Int32Array(g.image_width);
  const tile_row = new Int32Array(g.image_height);
  for (let x = 0; x < g.image_width; ++x) tile_column[x] = Math.floor(x / ts);
  for (let y = 0; y < g.image_height; ++y) tile_row[y] = Math.floor(y / ts) * grid.tiles_x;
  const per = grid.count();
  const flags = footprint.flags;
  const last = new Int32Array(8).fill(-1);
  const cells = new Int32Array(8);
  for_each_covered_pixel(make_frame_plan(g, viewer), scheme, (x, y, t) => {
    // Neighbouring pixels nearly always fall in the same cameras and tiles.
    cells[0] = t[0]; cells[1] = t[1]; cells[2] = t[3]; cells[3] = t[4];
    cells[4] = tile_column[t[6]]; cells[5] = tile_column[t[7]];
    cells[6] = tile_row[t[9]]; cells[7] = tile_row[t[10]];
    let same = true;
    for (let i = 0; i < 8; ++i) {
      if (cells[i] !== last[i]) { same = false; last[i] = cells[i]; }
    }
    if (same) return;
    for (let vi = 2; vi <= 3; ++vi) {
      for (let ui = 0; ui <= 1; ++ui) {
        const camera = cells[vi] * g.cameras_u + cells[ui];
        for (let ri = 6; ri <= 7; ++ri) {
          for (let ci = 4; ci <= 5; ++ci) flags[camera * per + cells[ri] + cells[ci]] = 1;
        }
      }
    }
  });
  return footprint;
}
