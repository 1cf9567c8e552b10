// The viewer's page: a thin composition of the modules (protocol, geometry, kernel, renderer,
// connection, models, session, navigation, HUD), like the C++ programs over their libraries.
// Everything a test needs is on window.lf.

import { Renderer } from './renderer.js';
import { Session, kDefaultOptions } from './session.js';
import { Navigation } from './navigation.js';
import { hud_lines } from './hud.js';
import { fetch_path, kServedPaths } from './path.js';
import { default_server_url } from './connection.js';
import { kSchemeNames, parse_scheme, make_frame_plan } from './kernel.js';
import { compute_footprint } from './footprint.js';
import { kModes } from './models.js';
import { kPrefetchModes } from './predict.js';
import * as proto from './protocol.js';

const $ = (id) => document.getElementById(id);

// ---- Errors: every one shown in the page and kept in lf.errors ----------------------------------

const errors = [];
function report(source, message) {
  errors.push({ time_ms: performance.now(), source, message: String(message) });
  const item = document.createElement('li');
  item.textContent = `${source}: ${message}`;
  $('errors').append(item);
  while ($('errors').children.length > 50) $('errors').firstElementChild.remove();  // all are in lf.errors
  $('errors').hidden = false;
}
window.addEventListener('error', (e) => report('script', e.message || String(e.error)));
window.addEventListener('unhandledrejection', (e) => report('promise', e.reason && e.reason.message ? e.reason.message : String(e.reason)));
const console_error = console.error.bind(console);
console.error = (...args) => { report('console', args.map(String).join(' ')); console_error(...args); };

// ---- Settings from the URL ------------------------------------------------------------------------

const query = new URLSearchParams(location.search);
const size_of = (text) => {
  const m = /^(\d+)(?:x(\d+))?$/.exec(text || '');
  return m ? { width: Number(m[1]), height: Number(m[2] || m[1]) } : null;
};
const initial = { ...kDefaultOptions, width: 512, height: 512 };
if (query.get('dataset')) initial.dataset = query.get('dataset');
if (query.get('model')) initial.model = query.get('model');
if (query.get('scheme')) initial.scheme = parse_scheme(query.get('scheme'));
if (size_of(query.get('size'))) Object.assign(initial, size_of(query.get('size')));
if (query.get('encoding')) initial.frame_encoding = query.get('encoding');
if (query.get('prefetch')) initial.prefetch = query.get('prefetch');
if (query.get('cache-bytes')) initial.cache_bytes = Number(query.get('cache-bytes'));

// ---- Composition ----------------------------------------------------------------------------------

let renderer;
try {
  renderer = new Renderer($('view'));
} catch (e) {
  report('renderer', e.message);
  throw e;
}
const session = new Session(renderer, { url: query.get('server') || default_server_url(location), token: query.get('token') || '', report });
session.options = { ...session.options, ...initial };
const navigation = new Navigation((state) => { if (session.model) session.show(state).catch(() => {}); });
navigation.attach($('view'));

function fill(select, entries, value) {
  select.replaceChildren(...entries.map(([v, label]) => new Option(label, v)));
  select.value = String(value);
}
fill($('model'), kModes.map((m) => [m, { local: 'local (whole dataset)', remote: 'remote (server renders)', ondemand: 'on-demand (tiles)' }[m]]), initial.model);
fill($('scheme'), kSchemeNames.map((n, i) => [i, n]), initial.scheme);
fill($('size'), [[128, '128'], [256, '256'], [512, '512'], [768, '768']].map(([v, l]) => [`${v}x${v}`, `${l} px`]), `${initial.width}x${initial.height}`);
if (!$('size').value) $('size').append(new Option(`${initial.width}×${initial.height} px`, `${initial.width}x${initial.height}`)), ($('size').value = `${initial.width}x${initial.height}`);
fill($('encoding'), [['jpeg', 'JPEG q90'], ['raw', 'raw']], initial.frame_encoding);
fill($('prefetch'), kPrefetchModes.map((m) => [m, m]), initial.prefetch);
fill($('path'), kServedPaths.map((p) => [p, p]), 'thesis');

function update_hud() {
  $('hud').textContent = hud_lines(session.counters()).join('\n');
  $('encoding').disabled = $('model').value !== 'remote';
  $('prefetch').disabled = $('model').value !== 'ondemand';
}
session.on_update(update_hud);
setInterval(update_hud, 500);

// Applies the controls' settings (a new model), then shows the current view.
async function apply(changes = {}) {
  const options = {
    dataset: $('dataset').value, model: $('model').value, scheme: Number($('scheme').value),
    ...size_of($('size').value), frame_encoding: $('encoding').value, prefetch: $('prefetch').value,
    ...changes,
  };
  $('status').textContent = options.model === 'local' ? 'downloading the dataset…' : 'connecting…';
  try {
    const setup = await session.configure(options);
    $('status').textContent = '';
    await session.show(navigation.state());
    return setup;
  } catch (e) {
    $('status').textContent = '';
    report('setup', e.message);
    throw e;
  }
}
for (const id of ['dataset', 'model', 'scheme', 'size', 'encoding', 'prefetch']) {
  $(id).addEventListener('change', () => apply().catch(() => {}));
}
$('reset').addEventListener('click', () => navigation.reset());
$('play').addEventListener('click', () => replay($('path').value).catch((e) => report('path', e.message)));

// ---- Paths ----------------------------------------------------------------------------------------

let replaying = false;
// Replays a path frame by frame in path order (each frame shown before the next is asked for),
// optionally reading the canvas back at some frames. Returns the frames' costs and the captures.
async function replay(name_or_url, { capture = [], frames = 0 } = {}) {
  if (replaying) throw new Error('a path is already being replayed');
  replaying = true;
  try {
    const path = await fetch_path(name_or_url);
    const points = frames > 0 ? path.points.slice(0, frames) : path.points;
    const costs = [], captures = [];
    const start = performance.now();
    for (let i = 0; i < points.length; ++i) {
      const p = points[i];
      navigation.set(p.view, p.look_at || undefined, false);
      const cost = await session.show(navigation.state());
      costs.push(cost);
      if (capture.includes(i)) captures.push({ index: i, view: p.view, look_at: p.look_at, ...read_pixels() });
    }
    return { name: path.name, points: points.length, wall_ms: performance.now() - start, costs, captures };
  } finally {
    replaying = false;
  }
}

function to_base64(bytes) {
  let s = '';
  for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(s);
}
function read_pixels() {
  const { width, height, pixels } = renderer.read_pixels();
  return { width, height, rgb_base64: to_base64(pixels) };
}

// ---- window.lf --------------------------------------------------------------------------------

window.lf = {
  errors,
  session, navigation, renderer, protocol: proto,
  // Resolves with the datasets once connected and listed (and the first model set up, unless
  // the URL says ?autostart=0).
  ready: null,
  configure: (changes) => {
    for (const [id, key] of [['model', 'model'], ['scheme', 'scheme'], ['encoding', 'frame_encoding'], ['prefetch', 'prefetch']]) {
      if (changes[key] !== undefined) $(id).value = String(changes[key]);
    }
    if (changes.dataset !== undefined) $('dataset').value = changes.dataset;
    if (changes.width !== undefined) {
      const v = `${changes.width}x${changes.height ?? changes.width}`;
      if (![...$('size').options].some((o) => o.value === v)) $('size').append(new Option(v, v));
      $('size').value = v;
    }
    return apply(changes);
  },
  // Shows one viewpoint { x, y, z } (thesis units), with an optional look-at.
  view: (view, look) => { navigation.set(view, look, false); return session.show(navigation.state()); },
  replay,
  read_pixels,
  counters: () => session.counters(),
  hud_text: () => $('hud').textContent,
  error_text: () => $('errors').textContent,
  server_stats: () => session.server_stats(),
  // The footprint of a viewpoint at the current size and scheme: [[camera, tile], ...].
  footprint: (view, look) => {
    const v = session.viewer_for({ view, look: look || { x: 0, y: 0, z: -1 } });
    return compute_footprint(session.dataset.geometry, v, session.options.scheme, session.dataset.grid).tiles().map((t) => [t.camera, t.tile]);
  },
  frame_plan: (view) => make_frame_plan(session.dataset.geometry, session.viewer_for({ view })),
  // Sends a frame of `type` with `payload_length` zero bytes as it is: what the server's limits
  // are tested with.
  send_raw_frame: (type, payload_length) => session.connection.send_bytes(proto.encode_raw_frame(0x7fff, type, payload_length)),
  reconnect: () => session.connect(),
};

window.lf.ready = (async () => {
  try {
    await session.connect();
  } catch (e) {
    report('connection', e.message);
    throw e;
  }
  fill($('dataset'), session.datasets.map((d) => [d.name, `${d.name} (${d.cameras_u}×${d.cameras_v}, ${d.image_width} px, ${d.encoding ? 'JPEG' : 'raw'}${d.tile_size ? `, ${d.tile_size} px tiles` : ''})`]),
       initial.dataset || (session.datasets[0] && session.datasets[0].name) || '');
  if (session.datasets.length === 0) report('server', 'the server lists no datasets');
  $('server').textContent = `${session.welcome.server_name} · ${session.url}`;
  if (query.get('autostart') !== '0' && session.datasets.length) await apply();
  if (query.get('path')) await replay(query.get('path'));
  return session.datasets;
})();
window.lf.ready.catch(() => {});
