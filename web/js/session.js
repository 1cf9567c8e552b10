// One viewer session: the connection, the datasets the server lists, the current model and the
// frame loop, with the counters the HUD shows and a test reads. The loop keeps at most one frame
// in flight and the latest viewpoint pending: a newer viewpoint replaces a pending one that was
// not yet requested, so a slow model (a remote server, a slow link) never builds a queue of stale
// views.

import * as proto from './protocol.js';
import { Connection, describe_error } from './connection.js';
import { make_model } from './models.js';
import { viewer_at } from './geometry.js';
import { viewer_of } from './room.js';

const now = () => performance.now();

export const kDefaultOptions = Object.freeze({
  dataset: '', model: 'local', scheme: 1, width: 256, height: 256, frame_encoding: 'jpeg', jpeg_quality: 90,
  cache_bytes: 0, prefetch: 'kalman', prefetch_horizon: 2, prefetch_limit: 64, timeout_ms: 30000,
});

// Sums of FrameCost fields over the frames of a run.
function empty_totals() {
  return { frames: 0, render_ms: 0, transfer_ms: 0, queue_ms: 0, server_ms: 0, total_ms: 0, bytes: 0, fetched: 0, cache_hits: 0, prefetch_hits: 0 };
}

export class Session {
  // renderer: the WebGL renderer; report(source, message): where errors go.
  constructor(renderer, { url, token = '', report }) {
    this.renderer = renderer;
    this.url = url;
    this.token = token;
    this.report = report;
    this.connection = null;
    this.welcome = null;
    this.datasets = [];
    this.options = { ...kDefaultOptions };
    this.model = null;
    this.dataset = null;  // the model's { metadata, geometry, grid }
    this.latest = null;   // the pending viewpoint: { state, waiters }
    this.loop = null;     // the running frame loop's promise
    this.frame_times = [];  // ends of recent frames, for frames per second
    this.last_cost = null;
    this.reset_run();
    this.listeners = [];
  }

  on_update(f) { this.listeners.push(f); }
  notify() { for (const f of this.listeners) f(this); }

  reset_run() {
    this.run = {
      started_ms: now(), setup: null, first_frame_ms: null, totals: empty_totals(),
      bytes_at_start: this.connection ? this.connection.bytes_received : 0,
      discarded_at_start: this.connection ? this.connection.discarded_bytes : 0,
      control_bytes: 0,  // metadata and stats replies taken during the run
      superseded: 0, errors: 0,
    };
    this.frame_times = [];
    this.last_cost = null;
  }

  // Connects (again, if the connection was lost) and lists the datasets.
  async connect() {
    if (this.connection && this.connection.is_open()) return;
    const c = new Connection(this.url);
    c.on_failure = (e) => { this.report('connection', e.message); this.notify(); };
    c.on_server_error = (header, message, fatal) => {
      if (fatal) this.report('server', `${describe_error(message)} (request ${header.request_id}; the server closes the connection)`);
    };
    this.connection = c;
    this.welcome = await c.open({ client_name: 'lfviewer', token: this.token, timeout_ms: this.options.timeout_ms });
    const id = c.send(proto.ListDatasets);
    const r = await c.receive(id, this.options.timeout_ms);
    c.forget(id);
    if (r.type === proto.ErrorReply) throw new Error(`listing datasets: ${describe_error(r.message)}`);
    this.datasets = r.message.datasets;
    this.notify();
  }

  // Makes the model for new options (dataset, model, scheme, size, ...) once the frame in flight
  // is done; local models download their dataset here. Returns the setup's FrameCost.
  async configure(changes) {
    await this.idle();
    const options = { ...this.options, ...changes };
    if (!options.dataset && this.datasets.length) options.dataset = this.datasets[0].name;
    if (this.model) {
      this.model.finish();
      this.model.dispose();
      this.model = null;
    }
    this.options = options;
    await this.connect();
    this.reset_run();
    this.notify();
    const model = await make_model(options.model, this.connection, options, this.renderer);
    this.dataset = model.dataset;
    this.run.control_bytes += model.metadata_bytes;
    const setup = await model.setup();
    this.model = model;
    this.run.setup = setup;
    this.notify();
    return setup;
  }

  // The viewer of a state: a navigation state { view, look } in thesis units, or a room's view
  // ({ room_view }: world units, drawn as the room has it) at this page's frame size.
  viewer_for(state) {
    if (state.room_view) return viewer_of(state.room_view, this.options.width, this.options.height);
    const look = state.look && (state.look.x !== 0 || state.look.y !== 0 || state.look.z !== -1) ? state.look : null;
    return viewer_at(this.dataset.geometry, state.view, look, this.options.width, this.options.height);
  }

  // Asks for a frame of `state` ({ view, look } in thesis units). Resolves with the frame's cost
  // once it is shown, or with { superseded: true } if a newer viewpoint replaced it before it was
  // requested; rejects if the frame failed.
  show(state) {
    return new Promise((resolve, reject) => {
      if (this.latest) {
        ++this.run.superseded;
        for (const w of this.latest.waiters) w.resolve({ superseded: true });
      }
      this.latest = { state, waiters: [{ resolve, reject }] };
      if (!this.loop) this.loop = this.frame_loop();
    });
  }

  async frame_loop() {
    while (this.latest && this.model) {
      const { state, waiters } = this.latest;
      this.latest = null;
      try {
        const cost = await this.model.render_frame(this.viewer_for(state));
        this.record(cost);
        for (const w of waiters) w.resolve(cost);
      } catch (e) {
        ++this.run.errors;
        // A lost connection is reported once, when it is lost, not again by every frame.
        if (!(this.connection && e === this.connection.failure)) this.report('frame', e.message);
        for (const w of waiters) w.reject(e);
      }
      this.notify();
    }
    if (this.latest && !this.model) {
      for (const w of this.latest.waiters) w.reject(new Error('no model: configure the viewer first'));
      this.latest = null;
    }
    this.loop = null;
  }

  // Resolves when no frame is in flight or pending.
  async idle() {
    while (this.loop) await this.loop.catch(() => {});
  }

  record(cost) {
    const t = this.run.totals;
    ++t.frames;
    for (const k of Object.keys(t)) if (k !== 'frames') t[k] += cost[k];
    const end = now();
    if (this.run.first_frame_ms === null) this.run.first_frame_ms = end - this.run.started_ms;
    this.frame_times.push(end);
    while (this.frame_times.length > 1 && end - this.frame_times[0] > 1000) this.frame_times.shift();
    this.last_cost = cost;
  }

  // Frames per second over the last second of frames.
  fps() {
    const n = this.frame_times.length;
    if (n < 2) return 0;
    return (n - 1) / ((this.frame_times[n - 1] - this.frame_times[0]) / 1000);
  }

  // Everything the HUD shows and a test checks, as plain numbers.
  counters() {
    const c = this.connection;
    const t = this.run.totals;
    const cache = this.model && this.model.cache_counters ? { ...this.model.cache_counters() } : null;
    return {
      model: this.options.model, dataset: this.options.dataset, scheme: this.options.scheme,
      width: this.options.width, height: this.options.height, frame_encoding: this.options.frame_encoding,
      connected: !!(c && c.is_open()),
      fps: this.fps(), frames: t.frames, superseded: this.run.superseded, frame_errors: this.run.errors,
      first_frame_ms: this.run.first_frame_ms,
      last: this.last_cost, totals: { ...t },
      setup: this.run.setup,
      bytes_received: c ? c.bytes_received : 0, bytes_sent: c ? c.bytes_sent : 0,
      messages_received: c ? c.messages_received : 0,
      // Every byte received in the run is in one of these: control (metadata, stats), the setup,
      // the frames, replies waiting to be taken (prefetches that arrived) and replies discarded.
      run_bytes: c ? c.bytes_received - this.run.bytes_at_start : 0,
      control_bytes: this.run.control_bytes,
      waiting_bytes: c ? c.waiting_bytes() : 0,
      discarded_bytes: c ? c.discarded_bytes - this.run.discarded_at_start : 0,
      cache,
    };
  }

  // The server's STATS.
  async server_stats() {
    const id = this.connection.send(proto.GetStats);
    const r = await this.connection.receive(id, this.options.timeout_ms);
    this.connection.forget(id);
    this.run.control_bytes += r.wire_bytes;
    if (r.type === proto.ErrorReply) throw new Error(describe_error(r.message));
    return r.message;
  }
}
