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
import { Room, room_view_of, same_view, thesis_state_of } from './room.js';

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
const room = new Room(session, report);
const navigation = new Navigation((state) => { navigate(state).catch(() => {}); });
navigation.attach($('view'));

// Shows a navigation state; in a room, the member in control also moves the room there (the
// room spoils its moves as the frame loop spoils its frames: one in flight, the newest waiting).
let shown_room_view = null;  // the room view last given to the frame loop
function navigate(state) {
  if (!session.model) return Promise.resolve({ superseded: true });
  const shown = session.show(state);
  if (room.is_member() && room.in_control()) {
    shown_room_view = room_view_of(session.viewer_for(state));
    room.move(shown_room_view).catch(() => {});  // a refusal is reported by the room
  }
  return shown;
}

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
    await session.show(current_state());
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

// ---- Rooms ----------------------------------------------------------------------------------------

// Whether this page follows a room's view (a member not in control) rather than moving its own.
function following() { return room.is_member() && !room.in_control(); }

// What the page shows now: the room's view while following it, else the navigation's.
function current_state() {
  if (following() && room.update && session.dataset) {
    return { ...thesis_state_of(session.dataset.geometry, room.update.view), room_view: room.update.view };
  }
  return navigation.state();
}

// A view from the room's stream: shown unless it is this member's own move, already on screen or
// about to be replaced by a newer move of its own (showing it would make the view jump back).
room.on_view((update) => {
  if (same_view(update.view, shown_room_view)) return;
  if (update.author === room.joined.member && room.moving()) return;
  follow(update.view);
});

let refocus_warned = false;
// Draws a room's view as the room has it (its eye, look-at, up and field of view), and puts the
// navigation there, so that it goes on from the room's view if control passes to this member.
function follow(view) {
  shown_room_view = view;
  // Before the model is set up on the room's dataset there is nothing to draw it with; the join
  // shows the room's newest view once it is.
  if (!session.model || !session.dataset || session.dataset.metadata.dataset !== room.joined.dataset) return;
  if (view.focal_disparity !== 0 && session.options.model !== 'remote' && !refocus_warned) {
    refocus_warned = true;
    report('room', `the room's view is refocused (disparity ${view.focal_disparity}); the ${session.options.model} model draws ` +
                   'the slab\'s own focal plane: choose the remote model to see it refocused');
  }
  const state = thesis_state_of(session.dataset.geometry, view);
  navigation.set(state.view, state.look, false);
  session.show({ ...state, room_view: view }).catch(() => {});
}

function rooms_offered() {
  return !!(session.welcome && (session.welcome.capabilities & proto.kCapabilityRooms));
}

// Creates a room on the current dataset from the current view, this page its controller.
async function create_room(policy = $('room-policy').value) {
  if (!rooms_offered()) throw new Error('this server does not offer rooms');
  if (!session.model) throw new Error('creating a room: set up a dataset first');
  const view = room_view_of(session.viewer_for(navigation.state()));
  const state = await room.create({ dataset: session.dataset.metadata.dataset, policy, view });
  shown_room_view = view;  // on screen already
  refocus_warned = false;
  return state;
}

// Joins a room and shows its view, setting the model up on the room's dataset first if this page
// shows another.
async function join_room(name, role = $('room-role').value) {
  if (!rooms_offered()) throw new Error('this server does not offer rooms');
  const state = await room.join(name, role);
  refocus_warned = false;
  if (!session.dataset || session.dataset.metadata.dataset !== state.dataset) {
    if (![...$('dataset').options].some((o) => o.value === state.dataset)) $('dataset').append(new Option(state.dataset, state.dataset));
    $('dataset').value = state.dataset;
    await apply({ dataset: state.dataset });
    // The views that arrived meanwhile were not drawn (another dataset's model): the newest is.
    if (room.update) follow(room.update.view);
  }
  return room.state();
}

const leave_room = () => room.leave();

// This page's URL with the room's name and a role: what another viewer opens to join.
function room_link(role) {
  const j = room.joined;
  if (!j) return '';
  const url = new URL(location.href);
  url.searchParams.delete('path');
  url.searchParams.set('dataset', j.dataset);
  url.searchParams.set('room', j.room);
  url.searchParams.set('role', role);
  return url.toString();
}

function update_room_panel() {
  const s = room.state();
  const member = room.is_member();
  navigation.locked = following();
  $('dataset').disabled = member;  // a room is on one dataset
  for (const id of ['room-create', 'room-join', 'room-role', 'room-policy']) $(id).disabled = member || room.busy || !rooms_offered();
  $('room-name').readOnly = member;  // the room's name, to copy
  $('room-leave').disabled = !member || room.busy;
  $('room-links').hidden = !member;
  if (member) {
    $('room-name').value = s.member_of;
    $('room-link-viewer').href = room_link('viewer');
    $('room-link-controller').href = room_link('controller');
    const who = s.policy === 'multiple' ? 'every controller moves it' : s.controller ? `member ${s.controller} controls` : 'no one controls';
    $('room-status').textContent = `room ${s.member_of} on ${s.dataset} · member ${s.member} (${s.role}${s.in_control ? ', in control' : ''}) · ` +
                                   `${who} · ${s.members} member${s.members === 1 ? '' : 's'} · view ${s.sequence}`;
  } else if (session.welcome && !rooms_offered()) {
    $('room-status').textContent = 'this server does not offer rooms';
  } else if (s.left) {
    $('room-status').textContent = s.left.lost ? `not in a room (the last one was lost: ${s.left.lost})`
                                               : `not in a room (left the last one after ${s.left.views} views, ${s.left.spoiled} spoiled)`;
  } else {
    $('room-status').textContent = 'not in a room';
  }
}
room.on_update(update_room_panel);
session.on_update(update_room_panel);
navigation.on_refused = () => {
  const s = room.state();
  $('status').textContent = `following room ${s.member_of}: ${s.controller ? `member ${s.controller}` : 'its controller'} moves the view`;
};
const run_room = (f) => f().catch((e) => report('room', e.message)).finally(update_room_panel);
$('room-create').addEventListener('click', () => run_room(() => create_room()));
$('room-join').addEventListener('click', () => run_room(() => join_room($('room-name').value)));
$('room-leave').addEventListener('click', () => run_room(leave_room));

// ---- Paths ----------------------------------------------------------------------------------------

let replaying = false;
// Replays a path frame by frame in path order (each frame shown before the next is asked for),
// optionally reading the canvas back at some frames. Returns the frames' costs and the captures.
async function replay(name_or_url, { capture = [], frames = 0 } = {}) {
  if (replaying) throw new Error('a path is already being replayed');
  if (following()) throw new Error(`member ${room.joined.member} of room ${room.joined.room} follows the room's view: it replays no path`);
  replaying = true;
  try {
    const path = await fetch_path(name_or_url);
    const points = frames > 0 ? path.points.slice(0, frames) : path.points;
    const costs = [], captures = [];
    const start = performance.now();
    for (let i = 0; i < points.length; ++i) {
      const p = points[i];
      navigation.set(p.view, p.look_at || undefined, false);
      const cost = await navigate(navigation.state());  // in control of a room, the room follows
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
  // Shows one viewpoint { x, y, z } (thesis units), with an optional look-at; in a room, moves the
  // room there (refused while following it).
  view: (view, look) => {
    if (following()) {
      return Promise.reject(new Error(`member ${room.joined.member} of room ${room.joined.room} follows the room's view: it does not move it`));
    }
    navigation.set(view, look, false);
    return navigate(navigation.state());
  },
  // The room panel: state(), create(policy), join(name, role), leave(), link(role); moved()
  // resolves when no move is in flight; force_move(view, look) sends MOVE_ROOM whatever this
  // member's role (the server's refusal shows in the errors).
  room: {
    state: () => room.state(),
    create: (policy) => create_room(policy),
    join: (name, role) => join_room(name, role),
    leave: leave_room,
    link: room_link,
    moved: () => room.moved(),
    force_move: (view, look) => room.move(room_view_of(session.viewer_for({ view, look: look || { x: 0, y: 0, z: -1 } })), { force: true }),
    refused_inputs: () => navigation.refused,
    status_text: () => $('room-status').textContent,
  },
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
  update_room_panel();
  // A room's link: joined once the page is set up; a failure is the page's error, not the page's end.
  if (query.get('room') !== null) {
    await join_room(query.get('room'), query.get('role') || 'viewer').catch((e) => report('room', e.message));
  } else if (query.get('role') !== null) {
    report('room', `role=${query.get('role')} without room=NAME: no room to join`);
  }
  if (query.get('path')) await replay(query.get('path'));
  return session.datasets;
})();
window.lf.ready.catch(() => {});
