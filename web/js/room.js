// A room (docs/protocol.md, "Rooms"): one viewpoint on a dataset shared by several viewers. This
// page is one member: CREATE_ROOM or JOIN_ROOM, then the room's views (ROOM_VIEW) on the join's
// request id until LEAVE_ROOM. A member here asks for the views alone (no frames) and draws each
// through its own model, so a room works the same with the local, remote and on-demand models.
// A controller in control moves the room with MOVE_ROOM: at most one in flight, and only the
// newest view waits behind it (a newer one replaces it), so a fast drag over a slow link sends
// no queue of stale views.

import * as proto from './protocol.js';
import { ClientError, describe_error } from './connection.js';
import { make_viewer, thesis_viewpoint_from_eye } from './geometry.js';

// What a member asks for with each view: the view alone (WantedFrame with width = height = 0; the
// other fields are the C++ defaults).
const kViewsAlone = Object.freeze({ width: 0, height: 0, scheme: 1, encoding: proto.ImageEncoding.kJpeg, jpeg_quality: 90, subsampling: proto.Subsampling.k420 });

export const kRoles = Object.freeze({ viewer: proto.RoomRole.kViewer, controller: proto.RoomRole.kController });
export const kPolicies = Object.freeze({ single: proto.RoomPolicy.kSingleController, multiple: proto.RoomPolicy.kMultipleControllers });

const role_name = (role) => (role === proto.RoomRole.kController ? 'controller' : 'viewer');

// A viewer's viewpoint as a room's view (RoomView: no frame size; the slab's own focal plane
// unless the viewer is refocused).
export function room_view_of(viewer) {
  return { eye: { ...viewer.eye }, look_at: { ...viewer.look_at }, up: { ...viewer.up }, fov_y_degrees: viewer.fov_y_degrees, focal_disparity: viewer.focal_disparity ?? 0 };
}

// The viewer of a room's view at this page's frame size.
export function viewer_of(room_view, width, height) {
  const v = make_viewer({ ...room_view, width, height });
  v.focal_disparity = room_view.focal_disparity;
  return v;
}

// A room's view in the navigation's thesis units, so that navigation goes on from there when
// this member gets control.
export function thesis_state_of(geometry, room_view) {
  return { view: thesis_viewpoint_from_eye(geometry, room_view.eye), look: thesis_viewpoint_from_eye(geometry, room_view.look_at) };
}

const same_vec3 = (a, b) => a.x === b.x && a.y === b.y && a.z === b.z;
export function same_view(a, b) {
  return !!a && !!b && same_vec3(a.eye, b.eye) && same_vec3(a.look_at, b.look_at) && same_vec3(a.up, b.up) &&
         a.fov_y_degrees === b.fov_y_degrees && a.focal_disparity === b.focal_disparity;
}

export class Room {
  // session: the page's Session (its connection and timeouts); report(source, message): where
  // errors go.
  constructor(session, report) {
    this.session = session;
    this.report = report;
    this.listeners = [];
    this.view_listeners = [];
    this.joined = null;     // ROOM_JOINED while a member, else null
    this.connection = null;  // the connection the membership is on (a reconnection is not in the room)
    this.join_id = 0;       // the request id the room's views arrive on
    this.busy = false;      // a create, join or leave under way
    this.update = null;     // the last ROOM_VIEW
    this.move_pending = null;  // { view, waiters } not yet sent
    this.move_loop = null;
    this.left = null;       // the last ROOM_LEFT, or { lost: reason }
    this.counts = { views: 0, moves_sent: 0, moves_refused: 0, moves_spoiled: 0 };
  }

  on_update(f) { this.listeners.push(f); }
  notify() { for (const f of this.listeners) f(this); }
  // f(update) for every ROOM_VIEW, in the server's order.
  on_view(f) { this.view_listeners.push(f); }

  is_member() { return this.joined !== null; }
  // Whether this member's navigation moves the room: a controller, and under a single controller
  // the one in control.
  in_control() {
    const j = this.joined;
    if (!j || j.role !== proto.RoomRole.kController) return false;
    if (j.policy === proto.RoomPolicy.kMultipleControllers) return true;
    return (this.update ? this.update.controller : j.controller) === j.member;
  }
  moving() { return this.move_loop !== null; }

  // Everything the panel shows and a test checks, as plain values. Out of a room, the counts and
  // `left` (ROOM_LEFT, or why the membership was lost) are the last room's.
  state() {
    const j = this.joined, u = this.update;
    return {
      member_of: j ? j.room : '', dataset: j ? j.dataset : '',
      policy: j ? (j.policy === proto.RoomPolicy.kMultipleControllers ? 'multiple' : 'single') : '',
      role: j ? role_name(j.role) : '', member: j ? j.member : 0,
      controller: u ? u.controller : j ? j.controller : 0, members: u ? u.members : j ? j.members : 0,
      in_control: this.in_control(), sequence: u ? u.sequence : 0, author: u ? u.author : 0,
      view: u ? u.view : null, left: this.left, ...this.counts,
    };
  }

  // Creates a room on `dataset` with `view` (a RoomView) as its first, and joins it as its first
  // controller. Resolves with the state.
  create({ dataset, policy = 'single', view }) {
    if (!(policy in kPolicies)) return Promise.reject(new Error(`room policy "${policy}" is not single or multiple`));
    return this.enter('creating a room', proto.CreateRoom, {
      dataset, policy: kPolicies[policy], role: proto.RoomRole.kController, wanted: kViewsAlone, view,
    });
  }

  // Joins the room named `name` as a viewer or a controller.
  join(name, role = 'viewer') {
    if (!(role in kRoles)) return Promise.reject(new Error(`room role "${role}" is not viewer or controller`));
    const text = String(name ?? '').trim();
    if (!text) return Promise.reject(new Error('no room name: paste a room\'s name or open its link'));
    if (new TextEncoder().encode(text).length > proto.kMaxNameBytes) return Promise.reject(new Error(`room name is over ${proto.kMaxNameBytes} bytes`));
    return this.enter(`joining room ${text}`, proto.JoinRoom, { room: text, role: kRoles[role], wanted: kViewsAlone });
  }

  async enter(what, M, m) {
    if (this.joined) throw new Error(`${what}: already a member of room ${this.joined.room}: leave it first`);
    if (this.busy) throw new Error(`${what}: another room request is under way`);
    this.busy = true;
    try {
      const c = this.session.connection;
      if (!c || !c.is_open()) throw new Error(`${what}: not connected`);
      const id = c.send(M, m);
      let r;
      try {
        r = await c.receive(id, this.session.options.timeout_ms);
      } catch (e) {
        c.forget(id);
        throw e;
      }
      this.count_bytes(r);
      if (r.type === proto.ErrorReply) {
        c.forget(id);
        throw new Error(`${what}: ${describe_error(r.message)}`);
      }
      if (r.type !== proto.RoomJoined) {
        c.forget(id);
        throw new ClientError('protocol', `${what}: unexpected ${r.type.kName}`);
      }
      this.joined = r.message;
      this.connection = c;
      this.join_id = id;
      this.update = null;
      this.left = null;
      this.counts = { views: 0, moves_sent: 0, moves_refused: 0, moves_spoiled: 0 };
      this.notify();
      c.stream(id, (reply) => this.take(reply), (error) => this.lost(`the connection failed: ${error.message}`));
      return this.state();
    } finally {
      this.busy = false;
    }
  }

  // One reply on the join's stream.
  take(reply) {
    this.count_bytes(reply);
    if (reply.type === proto.RoomViewUpdate) {
      ++this.counts.views;
      // An older view than one a move's reply already gave is never drawn over it.
      if (this.accept(reply.message)) for (const f of this.view_listeners) f(reply.message);
    } else if (reply.type === proto.ErrorReply) {
      this.report('room', `room ${this.joined.room}: ${describe_error(reply.message)}`);
    } else {
      // A member that asked for no frames gets views alone.
      this.report('room', `room ${this.joined.room}: unexpected ${reply.type.kName} on the room's stream`);
    }
    this.notify();
  }

  // The room's newest view: from the stream, or a move's reply (which the stream repeats later).
  // Whether `update` is the newest.
  accept(update) {
    if (this.update && update.sequence < this.update.sequence) return false;
    this.update = update;
    return true;
  }

  lost(reason) {
    if (!this.joined) return;
    this.report('room', `left room ${this.joined.room}: ${reason}`);
    this.end({ lost: reason });
  }

  end(left) {
    this.connection.forget(this.join_id);
    this.connection = null;
    this.joined = null;
    this.join_id = 0;
    this.update = null;
    this.left = left;
    if (this.move_pending) for (const w of this.move_pending.waiters) w.reject(new Error('left the room'));
    this.move_pending = null;
    this.notify();
  }

  // One request on `c` answered by one reply: the reply, its bytes counted.
  async ask(c, M, m) {
    const id = c.send(M, m);
    try {
      const r = await c.receive(id, this.session.options.timeout_ms);
      this.count_bytes(r);
      return r;
    } finally {
      c.forget(id);
    }
  }

  // Leaves the room: resolves with ROOM_LEFT's counts.
  async leave() {
    if (!this.joined) throw new Error('leaving: not a member of a room');
    if (this.busy) throw new Error('leaving: another room request is under way');
    this.busy = true;
    try {
      const r = await this.ask(this.connection, proto.LeaveRoom);
      if (r.type === proto.ErrorReply) throw new Error(`leaving room ${this.joined.room}: ${describe_error(r.message)}`);
      if (r.type !== proto.RoomLeft) throw new ClientError('protocol', `leaving: unexpected ${r.type.kName}`);
      // Nothing more follows on the join's stream.
      this.end(r.message);
      return r.message;
    } finally {
      this.busy = false;
    }
  }

  // Moves the room to `view` (a RoomView). Resolves with the ROOM_VIEW it became, or with
  // { superseded: true } when a newer move replaced it before it was sent; rejects when the server
  // refuses it (the refusal is also reported). `force` sends it even when this member is not in
  // control (what a test uses to see the server refuse it).
  move(view, { force = false } = {}) {
    if (!this.joined) return Promise.reject(new Error('moving: not a member of a room'));
    if (!force && !this.in_control()) {
      return Promise.reject(new Error(`member ${this.joined.member} of room ${this.joined.room} is a ${role_name(this.joined.role)} not in control: ` +
                                      `member ${this.state().controller} moves the view`));
    }
    return new Promise((resolve, reject) => {
      if (this.move_pending) {
        ++this.counts.moves_spoiled;
        for (const w of this.move_pending.waiters) w.resolve({ superseded: true });
      }
      this.move_pending = { view, waiters: [{ resolve, reject }] };
      if (!this.move_loop) this.move_loop = this.send_moves();
    });
  }

  async send_moves() {
    while (this.move_pending && this.joined) {
      const { view, waiters } = this.move_pending;
      this.move_pending = null;
      const room = this.joined.room;
      try {
        ++this.counts.moves_sent;
        const r = await this.ask(this.connection, proto.MoveRoom, { view });
        if (r.type === proto.ErrorReply) {
          ++this.counts.moves_refused;
          throw new Error(`moving room ${room}: ${describe_error(r.message)}`);
        }
        if (r.type !== proto.RoomViewUpdate) throw new ClientError('protocol', `moving room ${room}: unexpected ${r.type.kName}`);
        if (this.joined) this.accept(r.message);
        for (const w of waiters) w.resolve(r.message);
      } catch (e) {
        this.report('room', e.message);
        for (const w of waiters) w.reject(e);
      }
      this.notify();
    }
    this.move_loop = null;
  }

  // Resolves when no move is in flight or waiting.
  async moved() {
    while (this.move_loop) await this.move_loop;
  }

  // Room replies are control bytes in the session's accounting (every byte received is counted
  // once: see Session.counters).
  count_bytes(reply) { this.session.run.control_bytes += reply.wire_bytes; }
}
