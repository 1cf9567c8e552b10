// The three transmission models (client/models.h; docs/client.md), behind one interface:
// setup() once, then render_frame(viewer) per frame, each returning a FrameCost.
//   local     downloads the whole dataset (GET_DATASET), every part checked against its CRC-32,
//             decoded and uploaded into an atlas holding every tile; renders every frame itself;
//   remote    sends each viewpoint (RENDER at the canvas size) and shows the FRAME it gets back;
//   on-demand fetches only the tiles each frame's footprint needs (GET_IMAGE), checked and
//             decoded likewise, keeps them in an LRU cache of atlas slots bounded in bytes,
//             prefetches the footprints of predicted viewpoints, and renders itself.
// Local and on-demand render with the WebGL renderer the same pixels as lfrender (raw data
// exactly; JPEG data as the browser's decoder decodes it).

import * as proto from './protocol.js';
import { ClientError, describe_error } from './connection.js';
import { crc32 } from './crc32.js';
import { compute_footprint } from './footprint.js';
import { default_viewer, eye_from_thesis_viewpoint, fitting_fov_degrees, geometry_of, is_finite, validate_geometry } from './geometry.js';
import { make_frame_plan } from './kernel.js';
import { make_predictor } from './predict.js';
import { TileAtlas } from './renderer.js';
import { TileCache } from './tile_cache.js';
import { tile_grid_of } from './tiles.js';

export const kModes = ['local', 'remote', 'ondemand'];

// What one frame cost, split the way the thesis (and the C++ FrameCost) splits it. In the browser
// the render part is wall time (decoding, uploading and drawing until the GPU is done): a page
// has no thread CPU clock.
export function frame_cost() {
  return { render_ms: 0, transfer_ms: 0, queue_ms: 0, server_ms: 0, total_ms: 0, bytes: 0, fetched: 0, cache_hits: 0, prefetch_hits: 0 };
}

const now = () => performance.now();

// The dataset as the server describes it (client::describe).
export function describe(metadata) {
  const geometry = geometry_of(metadata);
  try {
    validate_geometry(geometry);
  } catch (e) {
    throw new ClientError('protocol', `server sent an unusable geometry: ${e.message}`);
  }
  return { metadata, geometry, grid: tile_grid_of(metadata) };
}

function expect(reply, M, what) {
  if (reply.type === proto.ErrorReply) throw new ClientError('protocol', `${what}: ${describe_error(reply.message)}`);
  if (reply.type !== M) throw new ClientError('protocol', `${what}: unexpected ${reply.type.kName}`);
  return reply.message;
}

// Checks one received image part against the dataset and its CRC-32; returns its camera index
// and tile number.
function check_part(dataset, part, what) {
  const g = dataset.geometry, grid = dataset.grid;
  const r = part.rect;
  if (part.camera_j >= g.cameras_u || part.camera_k >= g.cameras_v || r.x + r.width > g.image_width || r.y + r.height > g.image_height) {
    throw new ClientError('protocol', `${what}: part outside the dataset`);
  }
  const tile = grid.tile_at(r.x, r.y);
  const expected = grid.rect(tile);
  if (expected.x !== r.x || expected.y !== r.y || expected.width !== r.width || expected.height !== r.height) {
    throw new ClientError('protocol', `${what}: part (${r.x}, ${r.y}, ${r.width}x${r.height}) is not a stored tile`);
  }
  if (crc32(part.data) !== part.crc32) {
    throw new ClientError('protocol', `${what}: camera (${part.camera_j}, ${part.camera_k}) tile ${tile} fails its CRC-32 (corrupt data)`);
  }
  return { camera: g.camera_index(part.camera_j, part.camera_k), tile };
}

// Decodes one image part: raw rows as they are, JPEG by the browser (createImageBitmap, with no
// colour conversion, so the pixels are the JPEG's own).
async function decode_part(part) {
  const size = part.rect.width * part.rect.height * 3;
  if (part.encoding === proto.ImageEncoding.kRaw) {
    if (part.data.length !== size) throw new ClientError('protocol', 'raw image part has the wrong size');
    return part.data;
  }
  try {
    return await createImageBitmap(new Blob([part.data], { type: 'image/jpeg' }),
      { colorSpaceConversion: 'none', premultiplyAlpha: 'none', imageOrientation: 'none' });
  } catch (e) {
    throw new ClientError('protocol', `corrupt image part: ${e.message}`);
  }
}

const close_source = (source) => { if (source && typeof source.close === 'function') source.close(); };

// ---- Local ------------------------------------------------------------------------------------

class LocalModel {
  constructor(connection, options, dataset, renderer) {
    Object.assign(this, { connection, options, dataset, renderer });
    this.atlas = null;
  }

  async setup() {
    const cost = frame_cost();
    const start = now();
    const { geometry: g, grid } = this.dataset;
    this.atlas = new TileAtlas(this.renderer.gl, { cameras_u: g.cameras_u, cameras_v: g.cameras_v, grid, slots: g.camera_count() * grid.count() });
    const id = this.connection.send(proto.GetDataset, { dataset: this.options.dataset, encoding: proto.WantedEncoding.kStored });
    const decodes = [];
    let parts = 0, end = null;
    try {
      while (true) {
        const r = await this.connection.receive(id, this.options.timeout_ms);
        cost.bytes += r.wire_bytes;
        if (r.type === proto.DatasetEnd) { end = r.message; break; }
        const part = expect(r, proto.ImageData, 'dataset stream');
        const { camera, tile } = check_part(this.dataset, part, 'dataset stream');
        const rect = grid.rect(tile);
        ++parts;
        decodes.push(decode_part(part).then((source) => {
          this.atlas.store(camera, tile, rect, source);
          close_source(source);
        }));
      }
    } finally {
      this.connection.forget(id);
    }
    const arrived = now();
    await Promise.all(decodes);
    if (end.parts !== parts) throw new ClientError('protocol', `the dataset stream announced ${end.parts} parts and carried ${parts}`);
    this.renderer.finish();
    cost.total_ms = now() - start;
    cost.transfer_ms = arrived - start;
    cost.render_ms = cost.total_ms - cost.transfer_ms;  // the decoding still running after the last part
    cost.fetched = parts;
    return cost;
  }

  async render_frame(viewer) {
    const cost = frame_cost();
    const start = now();
    this.renderer.draw_light_field(this.atlas, make_frame_plan(this.dataset.geometry, viewer), this.options.scheme, this.dataset.metadata.background);
    this.renderer.finish();
    cost.render_ms = cost.total_ms = now() - start;
    return cost;
  }

  finish() {}
  dispose() { if (this.atlas) this.atlas.dispose(); this.atlas = null; }
}

// ---- Remote -----------------------------------------------------------------------------------

class RemoteModel {
  constructor(connection, options, dataset, renderer) {
    Object.assign(this, { connection, options, dataset, renderer });
  }

  async setup() { return frame_cost(); }

  async render_frame(viewer) {
    const cost = frame_cost();
    const start = now();
    const jpeg = this.options.frame_encoding === 'jpeg';
    const id = this.connection.send(proto.Render, {
      dataset: this.options.dataset, eye: viewer.eye, look_at: viewer.look_at, up: viewer.up,
      fov_y_degrees: viewer.fov_y_degrees, width: viewer.width, height: viewer.height,
      scheme: this.options.scheme, encoding: jpeg ? proto.ImageEncoding.kJpeg : proto.ImageEncoding.kRaw,
      jpeg_quality: this.options.jpeg_quality, subsampling: proto.Subsampling.k420,
      focal_disparity: viewer.focal_disparity ?? 0,  // a room's refocused view
    });
    let r;
    try {
      r = await this.connection.receive(id, this.options.timeout_ms);
    } finally {
      this.connection.forget(id);
    }
    const arrived = now();
    const f = expect(r, proto.Frame, 'render');
    if (f.width !== viewer.width || f.height !== viewer.height) throw new ClientError('protocol', 'frame has the wrong size');
    cost.bytes = r.wire_bytes;
    cost.queue_ms = f.queued_us / 1000;
    cost.server_ms = (f.cache_us + f.render_us + f.encode_us) / 1000;
    cost.transfer_ms = Math.max(0, arrived - start - cost.queue_ms - cost.server_ms);
    let source;
    if (f.encoding === proto.ImageEncoding.kJpeg) {
      try {
        source = await createImageBitmap(new Blob([f.data], { type: 'image/jpeg' }),
          { colorSpaceConversion: 'none', premultiplyAlpha: 'none', imageOrientation: 'none' });
      } catch (e) {
        throw new ClientError('protocol', `corrupt frame: ${e.message}`);
      }
    } else {
      if (f.data.length !== f.width * f.height * 3) throw new ClientError('protocol', 'raw frame has the wrong size');
      source = f.data;
    }
    this.renderer.draw_frame(source, f.width, f.height);
    close_source(source);
    this.renderer.finish();
    const done = now();
    cost.render_ms = done - arrived;
    cost.total_ms = done - start;
    return cost;
  }

  finish() {}
  dispose() {}
}

// ---- On demand --------------------------------------------------------------------------------

// The cache's default size (client::default_cache_bytes): three frames' footprints at the
// dataset's image size seen from the thesis's default viewpoint, and at least 4 MiB.
export function default_cache_bytes(dataset, scheme) {
  const g = dataset.geometry;
  const viewer = default_viewer(g, eye_from_thesis_viewpoint(g, 0, 0, 4), g.image_width, g.image_height);
  let bytes = 0;
  for (const t of compute_footprint(g, viewer, scheme, dataset.grid).tiles()) {
    const r = dataset.grid.rect(t.tile);
    bytes += r.width * r.height * 3;
  }
  return Math.max(3 * bytes, 4 << 20);
}

class OnDemandModel {
  constructor(connection, options, dataset, renderer) {
    Object.assign(this, { connection, options, dataset, renderer });
    const capacity = options.cache_bytes > 0 ? options.cache_bytes : default_cache_bytes(dataset, options.scheme);
    const { geometry: g, grid } = dataset;
    const tile_bytes = grid.tile_size * grid.tile_size * 3;
    const slots = Math.min(g.camera_count() * grid.count(), Math.ceil(capacity / tile_bytes) + grid.count());
    this.atlas = new TileAtlas(renderer.gl, { cameras_u: g.cameras_u, cameras_v: g.cameras_v, grid, slots });
    this.cache = new TileCache(this.atlas, grid, capacity);
    this.predictor = make_predictor(options.prefetch);
    this.prefetching = new Map();  // tile key -> request id
  }

  async setup() { return frame_cost(); }

  key(t) { return t.camera * this.dataset.grid.count() + t.tile; }

  request(t) {
    const g = this.dataset.geometry;
    const rect = this.dataset.grid.rect(t.tile);
    return this.connection.send(proto.GetImage, {
      dataset: this.options.dataset, camera_j: t.camera % g.cameras_u, camera_k: Math.floor(t.camera / g.cameras_u),
      rect, encoding: proto.WantedEncoding.kStored,
    });
  }

  async render_frame(viewer) {
    const cost = frame_cost();
    const start = now();
    const { geometry: g, grid } = this.dataset;

    // Take what prefetch brought while the last frame was shown into the cache.
    cost.bytes += await this.take_arrived_prefetches();
    this.cache.begin_frame();

    // The footprint, split into what the cache has, what prefetch is already bringing, and what
    // must be fetched now.
    const fetches = [];
    for (const t of compute_footprint(g, viewer, this.options.scheme, grid).tiles()) {
      const { hit, was_prefetched } = this.cache.demand(t.camera, t.tile);
      if (hit) {
        ++cost.cache_hits;
        if (was_prefetched) ++cost.prefetch_hits;
        continue;
      }
      const key = this.key(t);
      const in_flight = this.prefetching.get(key);
      if (in_flight !== undefined) {
        fetches.push({ tile: t, id: in_flight });
        this.prefetching.delete(key);
        this.cache.count_late_prefetch();
      } else {
        fetches.push({ tile: t, id: this.request(t) });
      }
    }
    cost.fetched = fetches.length;

    // Wait for all of them (pipelined on the connection).
    const wait_start = now();
    const replies = [];
    for (const { id } of fetches) {
      try {
        replies.push(await this.connection.receive(id, this.options.timeout_ms));
      } finally {
        this.connection.forget(id);
      }
      cost.bytes += replies[replies.length - 1].wire_bytes;
    }
    cost.transfer_ms = now() - wait_start;

    // The network is idle now: ask for what the next frames will need, then decode and render
    // while it arrives.
    this.prefetch(viewer);
    const sources = await Promise.all(replies.map((r, i) => {
      const part = expect(r, proto.ImageData, 'image fetch');
      check_part(this.dataset, part, 'image fetch');
      return decode_part(part).then((source) => ({ source, tile: fetches[i].tile }));
    }));
    for (const { source, tile } of sources) {
      this.cache.insert(tile.camera, tile.tile, source, false);
      close_source(source);
    }
    this.renderer.draw_light_field(this.atlas, make_frame_plan(g, viewer), this.options.scheme, this.dataset.metadata.background);
    this.renderer.finish();
    cost.total_ms = now() - start;
    cost.render_ms = cost.total_ms - cost.transfer_ms;
    return cost;
  }

  // Requests the footprints of the predicted next viewpoints, up to the in-flight limit.
  prefetch(viewer) {
    if (!this.predictor) return;
    this.predictor.observe(viewer.eye);
    const g = this.dataset.geometry;
    const fov_ratio = viewer.fov_y_degrees / fitting_fov_degrees(g, viewer.eye);
    for (const eye of this.predictor.predict(this.options.prefetch_horizon)) {
      if (!is_finite(eye) || eye.z <= -g.focal_distance) continue;
      const next = { ...viewer, eye, fov_y_degrees: Math.min(Math.max(fitting_fov_degrees(g, eye) * fov_ratio, 1e-3), 179) };
      let footprint;
      try {
        footprint = compute_footprint(g, next, this.options.scheme, this.dataset.grid);
      } catch {
        continue;  // an extrapolation the renderer cannot use
      }
      for (const t of footprint.tiles()) {
        if (this.prefetching.size >= this.options.prefetch_limit) return;
        const key = this.key(t);
        if (this.cache.contains(t.camera, t.tile) || this.prefetching.has(key)) continue;
        this.prefetching.set(key, this.request(t));
      }
    }
  }

  // Takes the prefetch replies that have arrived into the cache; returns their bytes.
  async take_arrived_prefetches() {
    let bytes = 0;
    const arrived = [];
    for (const [key, id] of this.prefetching) {
      if (!this.connection.has_reply(id)) continue;
      this.prefetching.delete(key);
      const r = this.connection.take(id);
      this.connection.forget(id);
      bytes += r.wire_bytes;
      if (r.type !== proto.ImageData) continue;  // an error for a speculative request is not the frame's problem
      const t = check_part(this.dataset, r.message, 'prefetched image');
      arrived.push(decode_part(r.message).then((source) => ({ source, t })));
    }
    for (const { source, t } of await Promise.all(arrived)) {
      this.cache.insert(t.camera, t.tile, source, true);
      close_source(source);
    }
    return bytes;
  }

  finish() {
    for (const id of this.prefetching.values()) this.connection.forget(id);
    this.prefetching.clear();
    this.cache.finish();
  }

  cache_counters() { return this.cache.counters; }
  dispose() { this.atlas.dispose(); }
}

// Fetches the dataset's metadata over `connection` (open) and makes the model (make_model).
// options: dataset, scheme (0..3), frame_encoding ('jpeg' or 'raw'), jpeg_quality, cache_bytes,
// prefetch ('kalman', 'velocity', 'none'), prefetch_horizon, prefetch_limit, timeout_ms.
export async function make_model(mode, connection, options, renderer) {
  const id = connection.send(proto.GetMetadata, { dataset: options.dataset });
  let r;
  try {
    r = await connection.receive(id, options.timeout_ms);
  } finally {
    connection.forget(id);
  }
  const dataset = describe(expect(r, proto.Metadata, 'metadata'));
  const Model = { local: LocalModel, remote: RemoteModel, ondemand: OnDemandModel }[mode];
  if (!Model) throw new Error(`unknown mode '${mode}' (local, remote, ondemand)`);
  const model = new Model(connection, options, dataset, renderer);
  model.metadata_bytes = r.wire_bytes;
  return model;
}
