// The lightfield-serve wire protocol (docs/protocol.md), as src/protocol/messages.h declares it:
// frame header, messages, encoding and decoding. Pure functions over bytes, no I/O; the names are
// the C++ ones (messages by their struct names, fields by their member names).
//
// Each message is declared once, with its wire type (kType), its name (kName) and its payload
// layout (fields, read by the encoder and the decoder alike), and, where a field has a range,
// out_of_range. MESSAGES lists them all; names, encoders and decoders derive from it.

export const kMagic = [0x4c, 0x46, 0x53, 0x56];  // "LFSV"
export const kVersion = 1;
export const kHeaderBytes = 16;
export const kMaxPayloadBytes = 256 * 1024 * 1024;
export const kMaxNameBytes = 255;
export const kMaxTokenBytes = 1024;
export const kMaxMessageBytes = 4096;

// Header flag: on RENDER, compute the CRC-32 of the frame.
export const kFlagFrameChecksum = 1;

// Capability bits a server announces in WELCOME.
export const kCapabilityTiles = 1;
export const kCapabilityJpegFrames = 2;
export const kCapabilityDatasetStream = 4;
export const kCapabilityStats = 8;
export const kCapabilityPartitions = 16;  // GET_HOLDERS
export const kCapabilityRooms = 32;       // CREATE_ROOM and the rest

export const ErrorCode = Object.freeze({
  kBadMagic: 1, kUnsupportedVersion: 2, kUnknownType: 3, kFrameTooLarge: 4, kMalformed: 5,
  kOutOfRange: 6, kUnknownDataset: 7, kUnknownCamera: 8, kInvalidViewpoint: 9, kUnauthorized: 10,
  kHelloRequired: 11, kBusy: 12, kInternal: 13, kShuttingDown: 14, kTimeout: 15,
  kNotHeld: 16, kSuperseded: 17, kForbidden: 18, kUnknownRoom: 19, kRoomMembership: 20,
});

const kErrorNames = {
  1: 'bad magic', 2: 'unsupported version', 3: 'unknown message type', 4: 'frame too large',
  5: 'malformed message', 6: 'field out of range', 7: 'unknown dataset', 8: 'unknown camera',
  9: 'invalid viewpoint', 10: 'unauthorized', 11: 'hello required', 12: 'server busy',
  13: 'internal error', 14: 'shutting down', 15: 'timeout', 16: 'not held',
  17: 'superseded', 18: 'forbidden', 19: 'unknown room', 20: 'room membership',
};
// The C++ to_string(ErrorCode).
export function error_code_name(code) { return kErrorNames[code] ?? `error ${code}`; }

// kDepthDeflate: a depth tile as stored, in IMAGE only (answering GET_IMAGE's depth layer).
export const ImageEncoding = Object.freeze({ kRaw: 0, kJpeg: 1, kDepthDeflate: 2 });
export const ImageLayer = Object.freeze({ kImage: 0, kDepth: 1 });
export const WantedEncoding = Object.freeze({ kStored: 0, kRaw: 1, kJpeg: 2 });
export const Subsampling = Object.freeze({ k420: 0, k444: 1 });

// ---- Messages ---------------------------------------------------------------------------------
// A field is [name, kind, argument]: u8 u16 u32 u64 (u64 as a Number: exact below 2^53) f64,
// vec3 ({x, y, z}), rect ({x, y, width, height}), string (max bytes), data (Uint8Array, a view
// into the received buffer), list (the element's fields), strings (max bytes: a u16 count of
// strings), bytes3 (three u8 as an array), group (the fields of a nested struct, written inline
// with no count: the C++ RoomView::fields called from CreateRoom::fields).

function image_encoding_problem(e) { return e > 1 ? `encoding ${e} is not 0 (raw) or 1 (jpeg)` : ''; }
function subsampling_problem(s) { return s > 1 ? `subsampling ${s} is not 0 (4:2:0) or 1 (4:4:4)` : ''; }

const kDatasetSummary = [
  ['name', 'string', kMaxNameBytes], ['cameras_u', 'u16'], ['cameras_v', 'u16'],
  ['image_width', 'u16'], ['image_height', 'u16'], ['encoding', 'u8'], ['tile_size', 'u16'],
];

export const Hello = {
  kType: 1, kName: 'HELLO',
  fields: [['min_version', 'u16'], ['max_version', 'u16'], ['capabilities', 'u32'],
           ['client_name', 'string', kMaxNameBytes], ['access_token', 'string', kMaxTokenBytes]],
};
export const Welcome = {
  kType: 2, kName: 'WELCOME',
  fields: [['version', 'u16'], ['capabilities', 'u32'], ['max_request_bytes', 'u32'],
           ['max_in_flight', 'u32'], ['server_name', 'string', kMaxNameBytes]],
};
export const ListDatasets = { kType: 3, kName: 'LIST_DATASETS', fields: [] };
export const DatasetList = {
  kType: 4, kName: 'DATASET_LIST',
  fields: [['datasets', 'list', kDatasetSummary]],
  out_of_range: (m) => m.datasets.map((d) => image_encoding_problem(d.encoding)).find((p) => p) ?? '',
};
export const GetMetadata = { kType: 5, kName: 'GET_METADATA', fields: [['dataset', 'string', kMaxNameBytes]] };
export const Metadata = {
  kType: 6, kName: 'METADATA',
  fields: [['dataset', 'string', kMaxNameBytes], ['cameras_u', 'u16'], ['cameras_v', 'u16'],
           ['camera_spacing_u', 'f64'], ['camera_spacing_v', 'f64'], ['focal_distance', 'f64'],
           ['image_width', 'u16'], ['image_height', 'u16'], ['pixel_pitch_s', 'f64'],
           ['pixel_pitch_t', 'f64'], ['encoding', 'u8'], ['jpeg_quality', 'u8'], ['subsampling', 'u8'],
           ['tile_size', 'u16'], ['background', 'bytes3'], ['stored_bytes', 'u64'],
           ['recommended_focal_depth', 'trailing_f64'], ['depth_maps', 'trailing_u8'],
           ['depth_disparity_low', 'trailing_f64'], ['depth_disparity_high', 'trailing_f64']],
  out_of_range: (m) => {
    if (m.depth_maps > 1) return `depth_maps ${m.depth_maps} is not 0 or 1`;
    if (m.depth_maps === 0 && (m.depth_disparity_low !== 0 || m.depth_disparity_high !== 0)) {
      return 'a depth disparity range without depth maps';
    }
    if (!(m.depth_disparity_low <= m.depth_disparity_high)) {
      return "depth disparity range's low is above its high (or not a number)";
    }
    return image_encoding_problem(m.encoding) || subsampling_problem(m.subsampling);
  },
};
export const GetImage = {
  kType: 7, kName: 'GET_IMAGE',
  fields: [['dataset', 'string', kMaxNameBytes], ['camera_j', 'u16'], ['camera_k', 'u16'],
           ['rect', 'rect'], ['encoding', 'u8'], ['layer', 'trailing_u8']],
  out_of_range: (m) => {
    if (m.encoding > 2) return `wanted encoding ${m.encoding} is not 0, 1 or 2`;
    if (m.layer > 1) return `layer ${m.layer} is not 0 (image) or 1 (depth)`;
    if (m.layer === ImageLayer.kDepth && m.encoding !== 0) {
      return 'depth tiles are sent as stored only (wanted encoding 0)';
    }
    if ((m.rect.width === 0) !== (m.rect.height === 0)) return 'tile rectangle has a zero width or height but not both';
    return '';
  },
};
export const ImageData = {
  kType: 8, kName: 'IMAGE',
  fields: [['camera_j', 'u16'], ['camera_k', 'u16'], ['rect', 'rect'], ['encoding', 'u8'],
           ['crc32', 'u32'], ['data', 'data']],
  out_of_range: (m) => (m.encoding > 2 ? `encoding ${m.encoding} is not 0 (raw), 1 (jpeg) or 2 (depth)` : ''),
};
export const GetDataset = {
  kType: 9, kName: 'GET_DATASET',
  fields: [['dataset', 'string', kMaxNameBytes], ['encoding', 'u8']],
  out_of_range: (m) => (m.encoding > 1 ? `wanted encoding ${m.encoding} is not 0 (stored) or 1 (raw)` : ''),
};
export const DatasetEnd = {
  kType: 10, kName: 'DATASET_END', fields: [['images', 'u32'], ['parts', 'u32'], ['bytes', 'u64']],
};
export const Render = {
  kType: 11, kName: 'RENDER',
  fields: [['dataset', 'string', kMaxNameBytes], ['eye', 'vec3'], ['look_at', 'vec3'], ['up', 'vec3'],
           ['fov_y_degrees', 'f64'], ['width', 'u16'], ['height', 'u16'], ['scheme', 'u8'],
           ['encoding', 'u8'], ['jpeg_quality', 'u8'], ['subsampling', 'u8'],
           ['focal_disparity', 'trailing_f64']],
  out_of_range: (m) => {
    if (m.scheme > 4) return `scheme ${m.scheme} is not 0..4`;
    const p = image_encoding_problem(m.encoding) || subsampling_problem(m.subsampling);
    if (p) return p;
    if (m.width < 1 || m.height < 1 || m.width > 16384 || m.height > 16384) {
      return `frame size ${m.width}x${m.height} is outside 1..16384`;
    }
    if (m.encoding === ImageEncoding.kJpeg && (m.jpeg_quality < 1 || m.jpeg_quality > 100)) {
      return `JPEG quality ${m.jpeg_quality} is outside 1..100`;
    }
    return '';
  },
};
export const Frame = {
  kType: 12, kName: 'FRAME',
  fields: [['width', 'u16'], ['height', 'u16'], ['encoding', 'u8'], ['queued_us', 'u32'],
           ['cache_us', 'u32'], ['render_us', 'u32'], ['encode_us', 'u32'], ['crc32', 'u32'],
           ['data', 'data']],
  out_of_range: (m) => image_encoding_problem(m.encoding),
};
export const Ping = { kType: 13, kName: 'PING', fields: [['payload', 'u64']] };
export const Pong = { kType: 14, kName: 'PONG', fields: [['payload', 'u64'], ['server_time_us', 'u64']] };
export const ErrorReply = {
  kType: 15, kName: 'ERROR', fields: [['code', 'u16'], ['message', 'string', kMaxMessageBytes], ['retry_after_s', 'trailing_f64']],
};
export const Bye = { kType: 16, kName: 'BYE', fields: [] };
export const GetStats = { kType: 17, kName: 'GET_STATS', fields: [] };
export const Stats = {
  kType: 18, kName: 'STATS',
  fields: [['uptime_ms', 'u64'], ['loops', 'u32'], ['connections_open', 'u32'],
           ['connections_total', 'u64'], ['requests', 'u64'], ['errors', 'u64'], ['renders', 'u64'],
           ['image_parts', 'u64'], ['bytes_in', 'u64'], ['bytes_out', 'u64'], ['cache_hits', 'u64'],
           ['cache_misses', 'u64'], ['queue_p50_us', 'u32'], ['queue_p99_us', 'u32'],
           ['render_p50_us', 'u32'], ['render_p99_us', 'u32']],
};
export const GetHolders = {
  kType: 19, kName: 'GET_HOLDERS', fields: [['dataset', 'string', kMaxNameBytes]],
};
const kHolderPart = [
  ['first_camera', 'u32'], ['end_camera', 'u32'], ['here', 'u8'], ['servers', 'strings', kMaxNameBytes],
];
export const Holders = {
  kType: 20, kName: 'HOLDERS',
  fields: [['dataset', 'string', kMaxNameBytes], ['parts', 'list', kHolderPart]],
  out_of_range: (m) => {
    let next = 0;
    for (const p of m.parts) {
      if (p.first_camera !== next || p.end_camera <= p.first_camera) {
        return `part [${p.first_camera}, ${p.end_camera}) does not follow camera ${next} without a gap or overlap`;
      }
      if (p.here > 1) return `here ${p.here} is not 0 or 1`;
      next = p.end_camera;
    }
    return '';
  },
};

// ---- Rooms: a viewpoint shared by several clients (docs/protocol.md, "Rooms") -------------------

export const RoomPolicy = Object.freeze({ kSingleController: 0, kMultipleControllers: 1 });
export const RoomRole = Object.freeze({ kViewer: 0, kController: 1 });

// A room's shared viewpoint: a RENDER's view without its frame's size and format.
const kRoomView = [
  ['eye', 'vec3'], ['look_at', 'vec3'], ['up', 'vec3'], ['fov_y_degrees', 'f64'], ['focal_disparity', 'f64'],
];
// What a member receives with each viewpoint: width = height = 0, the viewpoint alone.
const kWantedFrame = [
  ['width', 'u16'], ['height', 'u16'], ['scheme', 'u8'], ['encoding', 'u8'], ['jpeg_quality', 'u8'], ['subsampling', 'u8'],
];

function policy_problem(p) { return p > 1 ? `room policy ${p} is not 0 (single controller) or 1 (multiple)` : ''; }
function role_problem(r) { return r > 1 ? `room role ${r} is not 0 (viewer) or 1 (controller)` : ''; }
// WantedFrame::out_of_range: no frames, or RENDER's frame fields.
function wanted_problem(w) {
  if (w.width === 0 && w.height === 0) return '';
  return Render.out_of_range({ ...w });
}

export const CreateRoom = {
  kType: 21, kName: 'CREATE_ROOM',
  fields: [['dataset', 'string', kMaxNameBytes], ['policy', 'u8'], ['role', 'u8'],
           ['wanted', 'group', kWantedFrame], ['view', 'group', kRoomView]],
  out_of_range: (m) => policy_problem(m.policy) || role_problem(m.role) || wanted_problem(m.wanted),
};
export const JoinRoom = {
  kType: 22, kName: 'JOIN_ROOM',
  fields: [['room', 'string', kMaxNameBytes], ['role', 'u8'], ['wanted', 'group', kWantedFrame]],
  out_of_range: (m) => role_problem(m.role) || wanted_problem(m.wanted),
};
export const RoomJoined = {
  kType: 23, kName: 'ROOM_JOINED',
  fields: [['room', 'string', kMaxNameBytes], ['dataset', 'string', kMaxNameBytes], ['policy', 'u8'],
           ['role', 'u8'], ['member', 'u32'], ['controller', 'u32'], ['members', 'u32']],
  out_of_range: (m) => policy_problem(m.policy) || role_problem(m.role),
};
export const MoveRoom = { kType: 24, kName: 'MOVE_ROOM', fields: [['view', 'group', kRoomView]] };
export const RoomViewUpdate = {
  kType: 25, kName: 'ROOM_VIEW',
  fields: [['sequence', 'u64'], ['author', 'u32'], ['controller', 'u32'], ['members', 'u32'],
           ['accepted_us', 'u64'], ['view', 'group', kRoomView]],
};
export const LeaveRoom = { kType: 26, kName: 'LEAVE_ROOM', fields: [] };
export const RoomLeft = {
  kType: 27, kName: 'ROOM_LEFT', fields: [['views', 'u64'], ['frames', 'u64'], ['spoiled', 'u64']],
};

// Every message of the protocol: the one list names, encoders and decoders derive from.
export const MESSAGES = [Hello, Welcome, ListDatasets, DatasetList, GetMetadata, Metadata, GetImage,
  ImageData, GetDataset, DatasetEnd, Render, Frame, Ping, Pong, ErrorReply, Bye, GetStats, Stats,
  GetHolders, Holders, CreateRoom, JoinRoom, RoomJoined, MoveRoom, RoomViewUpdate, LeaveRoom, RoomLeft];

const kByType = new Map(MESSAGES.map((m) => [m.kType, m]));
if (kByType.size !== MESSAGES.length) throw new Error('two messages share a type number');

// The message's name ("RENDER"), or "UNKNOWN" for a type no message has.
export function name_of(type) { return kByType.get(type)?.kName ?? 'UNKNOWN'; }
export function message_of(type) { return kByType.get(type) ?? null; }

// ---- Encoding ---------------------------------------------------------------------------------

const kUtf8Encoder = new TextEncoder();
const kUtf8Decoder = new TextDecoder('utf-8', { fatal: true });

class Writer {
  constructor() { this.bytes = new Uint8Array(256); this.view = new DataView(this.bytes.buffer); this.size = 0; }
  reserve(n) {
    if (this.size + n <= this.bytes.length) return;
    let capacity = this.bytes.length * 2;
    while (capacity < this.size + n) capacity *= 2;
    const grown = new Uint8Array(capacity);
    grown.set(this.bytes.subarray(0, this.size));
    this.bytes = grown;
    this.view = new DataView(grown.buffer);
  }
  u8(v) { this.reserve(1); this.view.setUint8(this.size, v); this.size += 1; }
  u16(v) { this.reserve(2); this.view.setUint16(this.size, v, true); this.size += 2; }
  u32(v) { this.reserve(4); this.view.setUint32(this.size, v >>> 0, true); this.size += 4; }
  u64(v) {
    const n = BigInt.asUintN(64, BigInt(v));
    this.reserve(8); this.view.setBigUint64(this.size, n, true); this.size += 8;
  }
  f64(v) { this.reserve(8); this.view.setFloat64(this.size, v, true); this.size += 8; }
  raw(bytes) { this.reserve(bytes.length); this.bytes.set(bytes, this.size); this.size += bytes.length; }
  // Cut to max bytes, as the C++ encoder does (at a byte, not a character).
  string(s, max_bytes) {
    const bytes = kUtf8Encoder.encode(s ?? '').subarray(0, max_bytes);
    this.u16(bytes.length);
    this.raw(bytes);
  }
  finish() { return this.bytes.slice(0, this.size); }
}

function write_fields(w, fields, m) {
  let kept = -1;  // where the message ends: after its last non-zero optional field
  for (const [name, kind, argument] of fields) {
    const v = m[name];
    if (kept < 0 && kind.startsWith('trailing_')) kept = w.size;
    switch (kind) {
      case 'u8': w.u8(v ?? 0); break;
      case 'u16': w.u16(v ?? 0); break;
      case 'u32': w.u32(v ?? 0); break;
      case 'u64': w.u64(v ?? 0); break;
      case 'f64': w.f64(v ?? 0); break;
      // A message's optional last fields: written up to the last that is not zero (the zeros
      // after it are cut below).
      case 'trailing_f64': w.f64(v ?? 0); if (v) kept = w.size; break;
      case 'trailing_u8': w.u8(v ?? 0); if (v) kept = w.size; break;
      case 'vec3': w.f64(v.x); w.f64(v.y); w.f64(v.z); break;
      case 'rect': w.u16(v.x); w.u16(v.y); w.u16(v.width); w.u16(v.height); break;
      case 'string': w.string(v, argument); break;
      case 'data': w.u32(v.length); w.raw(v); break;
      case 'bytes3': for (let i = 0; i < 3; ++i) w.u8(v[i]); break;
      case 'group': write_fields(w, argument, v ?? {}); break;
      case 'list':
        w.u16(v.length);
        for (const item of v) write_fields(w, argument, item);
        break;
      case 'strings':
        w.u16(v.length);
        for (const item of v) w.string(item, argument);
        break;
      default: throw new Error(`unknown field kind ${kind}`);
    }
  }
  if (kept >= 0) w.size = kept;
}

// Writes a header (exposed for tests of malformed frames).
export function append_header(w, type, request_id, payload_length, flags = 0) {
  for (const b of kMagic) w.u8(b);
  w.u8(kVersion);
  w.u8(type);
  w.u16(flags);
  w.u32(request_id);
  w.u32(payload_length);
}

// One whole frame (header and payload) of message `m` of type `M` (e.g. Render).
export function encode_frame(request_id, M, m = {}, flags = 0) {
  const payload = new Writer();
  write_fields(payload, M.fields, m);
  const w = new Writer();
  append_header(w, M.kType, request_id, payload.size, flags);
  w.raw(payload.bytes.subarray(0, payload.size));
  return w.finish();
}

// A header alone followed by `payload_length` zero bytes: what a test sends to see a frame refused.
export function encode_raw_frame(request_id, type, payload_length, flags = 0) {
  const w = new Writer();
  append_header(w, type, request_id, payload_length, flags);
  const out = new Uint8Array(kHeaderBytes + payload_length);
  out.set(w.finish());
  return out;
}

// ---- Decoding ---------------------------------------------------------------------------------

export const HeaderStatus = Object.freeze({ kOk: 'ok', kNeedMore: 'need more', kBadMagic: 'bad magic', kBadVersion: 'bad version', kTooLarge: 'too large' });

// Reads a header from the start of `bytes` (Uint8Array): { status, header }.
export function parse_header(bytes, max_payload = kMaxPayloadBytes) {
  const header = { version: 0, type: 0, flags: 0, request_id: 0, payload_length: 0 };
  const n = Math.min(bytes.length, 4);
  for (let i = 0; i < n; ++i) {
    if (bytes[i] !== kMagic[i]) return { status: HeaderStatus.kBadMagic, header };
  }
  if (bytes.length < kHeaderBytes) return { status: HeaderStatus.kNeedMore, header };
  const view = new DataView(bytes.buffer, bytes.byteOffset, kHeaderBytes);
  header.version = view.getUint8(4);
  header.type = view.getUint8(5);
  header.flags = view.getUint16(6, true);
  header.request_id = view.getUint32(8, true);
  header.payload_length = view.getUint32(12, true);
  if (header.version !== kVersion) return { status: HeaderStatus.kBadVersion, header };
  if (header.payload_length > Math.min(max_payload, kMaxPayloadBytes)) return { status: HeaderStatus.kTooLarge, header };
  return { status: HeaderStatus.kOk, header };
}

class Reader {
  constructor(bytes) {
    this.bytes = bytes;
    this.view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    this.at = 0;
    this.ok = true;
  }
  need(n) {
    if (!this.ok || this.at + n > this.bytes.length) { this.ok = false; return false; }
    return true;
  }
  u8() { if (!this.need(1)) return 0; const v = this.view.getUint8(this.at); this.at += 1; return v; }
  u16() { if (!this.need(2)) return 0; const v = this.view.getUint16(this.at, true); this.at += 2; return v; }
  u32() { if (!this.need(4)) return 0; const v = this.view.getUint32(this.at, true); this.at += 4; return v; }
  u64() { if (!this.need(8)) return 0; const v = this.view.getBigUint64(this.at, true); this.at += 8; return Number(v); }
  f64() { if (!this.need(8)) return 0; const v = this.view.getFloat64(this.at, true); this.at += 8; return v; }
  raw(n) { if (!this.need(n)) return new Uint8Array(0); const v = this.bytes.subarray(this.at, this.at + n); this.at += n; return v; }
  string(max_bytes) {
    const n = this.u16();
    if (n > max_bytes) { this.ok = false; return ''; }
    const bytes = this.raw(n);
    if (!this.ok) return '';
    try {
      return kUtf8Decoder.decode(bytes);
    } catch {
      this.ok = false;
      return '';
    }
  }
  finished() { return this.at === this.bytes.length; }
}

function read_fields(r, fields) {
  const m = {};
  let tail_ended = false, last_zero = false;
  for (const [name, kind, argument] of fields) {
    switch (kind) {
      case 'u8': m[name] = r.u8(); break;
      case 'u16': m[name] = r.u16(); break;
      case 'u32': m[name] = r.u32(); break;
      case 'u64': m[name] = r.u64(); break;
      case 'f64': m[name] = r.f64(); break;
      // Each absent (0) unless a whole value is left, and every one after an absent one absent
      // too (fewer bytes are trailing bytes). The last present must not be 0 (which a sender
      // leaves out): one encoding per message.
      case 'trailing_f64':
      case 'trailing_u8': {
        const bytes = kind === 'trailing_f64' ? 8 : 1;
        tail_ended = tail_ended || !r.ok || r.bytes.length - r.at < bytes;
        m[name] = tail_ended ? 0 : (bytes === 8 ? r.f64() : r.u8());
        if (!tail_ended) last_zero = m[name] === 0;
        break;
      }
      case 'vec3': m[name] = { x: r.f64(), y: r.f64(), z: r.f64() }; break;
      case 'rect': m[name] = { x: r.u16(), y: r.u16(), width: r.u16(), height: r.u16() }; break;
      case 'string': m[name] = r.string(argument); break;
      case 'data': m[name] = r.raw(r.u32()); break;
      case 'bytes3': m[name] = [r.u8(), r.u8(), r.u8()]; break;
      case 'group': m[name] = read_fields(r, argument); break;
      case 'list': {
        const n = r.u16();
        const items = [];
        for (let i = 0; i < n && r.ok; ++i) items.push(read_fields(r, argument));
        m[name] = items;
        break;
      }
      case 'strings': {
        const n = r.u16();
        const items = [];
        for (let i = 0; i < n && r.ok; ++i) items.push(r.string(argument));
        m[name] = items;
        break;
      }
      default: throw new Error(`unknown field kind ${kind}`);
    }
  }
  if (last_zero) r.ok = false;
  return m;
}

// Decodes one payload of the header's type: { ok, type (the message's declaration), message }
// or { ok: false, error (ErrorCode), what }.
export function decode_payload(header, payload) {
  const M = kByType.get(header.type);
  if (!M) return { ok: false, error: ErrorCode.kUnknownType, what: `unknown message type ${header.type}` };
  const r = new Reader(payload);
  const message = read_fields(r, M.fields);
  if (!r.ok) return { ok: false, error: ErrorCode.kMalformed, what: `${M.kName} payload is truncated or has an over-long string` };
  const problem = M.out_of_range ? M.out_of_range(message) : '';
  if (problem) return { ok: false, error: ErrorCode.kOutOfRange, what: problem };
  if (!r.finished()) return { ok: false, error: ErrorCode.kMalformed, what: `${M.kName} payload has trailing bytes` };
  return { ok: true, type: M, message };
}

// Decodes one whole frame (a WebSocket message): { header, decoded } or throws with what is wrong.
export function decode_frame(bytes) {
  const { status, header } = parse_header(bytes);
  if (status !== HeaderStatus.kOk) throw new Error(`bad frame header: ${status}`);
  if (bytes.length !== kHeaderBytes + header.payload_length) {
    throw new Error(`a message of ${bytes.length} bytes is not exactly one frame of ${kHeaderBytes + header.payload_length}`);
  }
  return { header, decoded: decode_payload(header, bytes.subarray(kHeaderBytes)) };
}
