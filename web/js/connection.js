// A protocol connection over the server's WebSocket (/ws: one protocol frame per binary message
// each way), as client/connection.h is over TCP: open() connects and handshakes, send() queues a
// request and returns its id, receive(id) awaits that request's next reply. Any number of
// requests may be in flight (pipelining); replies are routed by id; stream(id) hands each reply
// of a request answered by many (a room's views) to a callback. Connection failures,
// timeouts and malformed replies are ClientErrors; server ERROR replies arrive as replies, except
// a connection-level one (request id 0) or a fatal one, which also fail the connection.

import * as proto from './protocol.js';

export class ClientError extends Error {
  // kind: 'connect', 'closed', 'timeout' or 'protocol'.
  constructor(kind, message) {
    super(message);
    this.name = 'ClientError';
    this.kind = kind;
  }
}

const kFatalCodes = new Set([proto.ErrorCode.kBadMagic, proto.ErrorCode.kUnsupportedVersion,
  proto.ErrorCode.kFrameTooLarge, proto.ErrorCode.kUnauthorized, proto.ErrorCode.kHelloRequired,
  proto.ErrorCode.kTimeout]);

// The text of an ERROR reply, as the C++ client words it.
export function describe_error(message) {
  return `server error: ${proto.error_code_name(message.code)}: ${message.message}`;
}

// The WebSocket URL of the page's own server.
export function default_server_url(location) {
  return `${location.protocol === 'https:' ? 'wss:' : 'ws:'}//${location.host}/ws`;
}

export class Connection {
  constructor(url) {
    this.url = url;
    this.socket = null;
    this.pending = new Map();  // request id -> { replies: [], waiters: [], stream }
    this.next_id = 1;
    this.failure = null;
    this.welcome = null;
    this.bytes_received = 0;
    this.bytes_sent = 0;
    this.messages_received = 0;
    this.discarded_bytes = 0;  // replies to requests already forgotten
    this.on_failure = null;  // called once with the ClientError that ended the connection
    this.on_server_error = null;  // called with every ERROR reply (header, message)
  }

  // Connects, sends HELLO and waits for WELCOME; throws ClientError (an ERROR reply, e.g. a bad
  // token, becomes a 'connect' error with the server's message).
  async open({ client_name = 'lfviewer', token = '', timeout_ms = 10000 } = {}) {
    await new Promise((resolve, reject) => {
      let socket;
      try {
        socket = new WebSocket(this.url);
      } catch (e) {
        reject(new ClientError('connect', `cannot open a WebSocket to ${this.url}: ${e.message}`));
        return;
      }
      socket.binaryType = 'arraybuffer';
      this.socket = socket;
      let opened = false;
      socket.onopen = () => { opened = true; resolve(); };
      socket.onmessage = (event) => this.take_message(event.data);
      socket.onerror = () => {};  // the close event that follows says more
      socket.onclose = (event) => {
        const how = `close code ${event.code}${event.reason ? `, ${event.reason}` : ''}`;
        if (!opened) {
          const error = new ClientError('connect', `the WebSocket to ${this.url} was refused or could not connect (${how}); ` +
            'a server refuses pages of other origins (403) unless started with --allowed-origin');
          this.fail(error);
          reject(error);
          return;
        }
        this.fail(new ClientError('closed', `the server closed the connection (${how})` +
          (this.last_fatal ? ` after ${this.last_fatal}` : '')));
      };
    });
    const id = this.send(proto.Hello, { min_version: 1, max_version: 1, capabilities: 0, client_name, access_token: token });
    let reply;
    try {
      reply = await this.receive(id, timeout_ms);
    } catch (e) {
      throw new ClientError('connect', this.last_fatal ? `handshake refused: ${this.last_fatal}` : `handshake failed: ${e.message}`);
    }
    this.forget(id);
    if (reply.type === proto.ErrorReply) throw new ClientError('connect', `handshake refused: ${describe_error(reply.message)}`);
    if (reply.type !== proto.Welcome) throw new ClientError('protocol', `handshake: unexpected ${reply.type.kName}`);
    this.welcome = reply.message;
    return this.welcome;
  }

  is_open() { return this.socket !== null && this.failure === null && this.socket.readyState === WebSocket.OPEN; }

  // Queues request message `m` of type `M`; returns its id.
  send(M, m = {}, flags = 0) {
    const id = this.next_id++;
    this.send_bytes(proto.encode_frame(id, M, m, flags));
    this.pending.set(id, { replies: [], waiters: [], stream: null });
    return id;
  }

  // Sends bytes as one message as they are (tests of what the server refuses).
  send_bytes(bytes) {
    if (this.failure) throw this.failure;
    this.socket.send(bytes);
    this.bytes_sent += bytes.length;
  }

  // The next reply to request `id`: { header, type, message, wire_bytes }.
  receive(id, timeout_ms = 30000) {
    const p = this.pending.get(id);
    if (!p) return Promise.reject(new ClientError('protocol', `no request ${id} is pending`));
    if (p.replies.length > 0) return Promise.resolve(p.replies.shift());
    if (this.failure) return Promise.reject(this.failure);
    return new Promise((resolve, reject) => {
      const waiter = { resolve, reject, timer: 0 };
      waiter.timer = setTimeout(() => {
        p.waiters.splice(p.waiters.indexOf(waiter), 1);
        reject(new ClientError('timeout', `no reply to request ${id} within ${timeout_ms} ms`));
      }, timeout_ms);
      p.waiters.push(waiter);
    });
  }

  // Hands every reply to request `id`, those already arrived and those to come, to
  // on_reply(reply) as it arrives instead of queueing it: for a request answered by a stream of
  // replies (a room's JOIN_ROOM: its views until LEAVE_ROOM). on_failure(error) is called once if
  // the connection fails (or has failed) meanwhile; forget(id) ends the stream.
  stream(id, on_reply, on_failure) {
    const p = this.pending.get(id);
    if (!p) throw new ClientError('protocol', `no request ${id} is pending`);
    p.stream = { on_reply, on_failure };
    while (p.replies.length > 0) on_reply(p.replies.shift());
    if (this.failure) on_failure(this.failure);
  }

  has_reply(id) { return (this.pending.get(id)?.replies.length ?? 0) > 0; }
  // The next reply to `id` when has_reply(id).
  take(id) {
    const p = this.pending.get(id);
    if (!p || p.replies.length === 0) throw new ClientError('protocol', `no reply to request ${id} has arrived`);
    return p.replies.shift();
  }
  // Drops what is left for `id`; replies that arrive later are discarded.
  forget(id) {
    const p = this.pending.get(id);
    if (p) for (const r of p.replies) this.discarded_bytes += r.wire_bytes;
    this.pending.delete(id);
  }
  // The bytes of replies received and not yet taken.
  waiting_bytes() {
    let n = 0;
    for (const p of this.pending.values()) for (const r of p.replies) n += r.wire_bytes;
    return n;
  }

  close() {
    if (this.socket && this.socket.readyState <= WebSocket.OPEN) this.socket.close(1000, 'viewer closed');
    this.fail(new ClientError('closed', 'the connection was closed by the viewer'), true);
  }

  // Files one received message under its request.
  take_message(data) {
    const bytes = new Uint8Array(data);
    this.bytes_received += bytes.length;
    ++this.messages_received;
    let frame;
    try {
      frame = proto.decode_frame(bytes);
    } catch (e) {
      this.fail(new ClientError('protocol', `the server sent a bad message: ${e.message}`));
      return;
    }
    const { header, decoded } = frame;
    if (!decoded.ok) {
      this.fail(new ClientError('protocol', `the server sent a bad ${proto.name_of(header.type)}: ${decoded.what}`));
      return;
    }
    const reply = { header, type: decoded.type, message: decoded.message, wire_bytes: bytes.length };
    if (decoded.type === proto.ErrorReply) {
      const code = decoded.message.code;
      const fatal = header.request_id === 0 || kFatalCodes.has(code) ||
                    (code === proto.ErrorCode.kBusy && header.request_id === 0);
      if (fatal) this.last_fatal = describe_error(decoded.message);
      if (this.on_server_error) this.on_server_error(header, decoded.message, fatal);
    }
    const p = this.pending.get(header.request_id);
    if (!p) {  // forgotten, or a connection-level error (reported above)
      this.discarded_bytes += bytes.length;
      return;
    }
    if (p.stream) {
      p.stream.on_reply(reply);
      return;
    }
    const waiter = p.waiters.shift();
    if (waiter) {
      clearTimeout(waiter.timer);
      waiter.resolve(reply);
    } else {
      p.replies.push(reply);
    }
  }

  fail(error, quiet = false) {
    if (this.failure) return;
    this.failure = error;
    for (const p of this.pending.values()) {
      for (const w of p.waiters) {
        clearTimeout(w.timer);
        w.reject(error);
      }
      p.waiters = [];
      if (p.stream) p.stream.on_failure(error);
    }
    if (!quiet && this.on_failure) this.on_failure(error);
  }
}
