#include "protocol/messages.h"

#include <algorithm>
#include <type_traits>

#include "protocol/wire.h"

namespace lf::protocol {
namespace {

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

// ---- Payload encoders --------------------------------------------------------------------------

void put(Writer& w, const Hello& m) {
  w.u16(m.min_version);
  w.u16(m.max_version);
  w.u32(m.capabilities);
  w.string(m.client_name);
  w.string(m.access_token);
}
void put(Writer& w, const Welcome& m) {
  w.u16(m.version);
  w.u32(m.capabilities);
  w.u32(m.max_request_bytes);
  w.u32(m.max_in_flight);
  w.string(m.server_name);
}
void put(Writer&, const ListDatasets&) {}
void put(Writer& w, const DatasetList& m) {
  w.u16(static_cast<std::uint16_t>(m.datasets.size()));
  for (const DatasetSummary& d : m.datasets) {
    w.string(d.name);
    w.u16(d.cameras_u);
    w.u16(d.cameras_v);
    w.u16(d.image_width);
    w.u16(d.image_height);
    w.u8(static_cast<std::uint8_t>(d.encoding));
    w.u16(d.tile_size);
  }
}
void put(Writer& w, const GetMetadata& m) { w.string(m.dataset); }
void put(Writer& w, const Metadata& m) {
  w.string(m.dataset);
  w.u16(m.cameras_u);
  w.u16(m.cameras_v);
  w.f64(m.camera_spacing_u);
  w.f64(m.camera_spacing_v);
  w.f64(m.focal_distance);
  w.u16(m.image_width);
  w.u16(m.image_height);
  w.f64(m.pixel_pitch_s);
  w.f64(m.pixel_pitch_t);
  w.u8(static_cast<std::uint8_t>(m.encoding));
  w.u8(m.jpeg_quality);
  w.u8(static_cast<std::uint8_t>(m.subsampling));
  w.u16(m.tile_size);
  for (const std::uint8_t c : m.background) w.u8(c);
  w.u64(m.stored_bytes);
}
void put_rect(Writer& w, const PixelRect& r) {
  w.u16(r.x);
  w.u16(r.y);
  w.u16(r.width);
  w.u16(r.height);
}
void put(Writer& w, const GetImage& m) {
  w.string(m.dataset);
  w.u16(m.camera_j);
  w.u16(m.camera_k);
  put_rect(w, m.rect);
  w.u8(static_cast<std::uint8_t>(m.encoding));
}
void put_fixed(Writer& w, const ImageData& m) {
  w.u16(m.camera_j);
  w.u16(m.camera_k);
  put_rect(w, m.rect);
  w.u8(static_cast<std::uint8_t>(m.encoding));
  w.u32(m.crc32);
  w.u32(static_cast<std::uint32_t>(m.data.size()));
}
void put(Writer& w, const ImageData& m) {
  put_fixed(w, m);
  w.bytes(m.data);
}
void put(Writer& w, const GetDataset& m) {
  w.string(m.dataset);
  w.u8(static_cast<std::uint8_t>(m.encoding));
}
void put(Writer& w, const DatasetEnd& m) {
  w.u32(m.images);
  w.u32(m.parts);
  w.u64(m.bytes);
}
void put_vec(Writer& w, const Vec3& v) {
  w.f64(v.x);
  w.f64(v.y);
  w.f64(v.z);
}
void put(Writer& w, const Render& m) {
  w.string(m.dataset);
  put_vec(w, m.eye);
  put_vec(w, m.look_at);
  put_vec(w, m.up);
  w.f64(m.fov_y_degrees);
  w.u16(m.width);
  w.u16(m.height);
  w.u8(m.scheme);
  w.u8(static_cast<std::uint8_t>(m.encoding));
  w.u8(m.jpeg_quality);
  w.u8(static_cast<std::uint8_t>(m.subsampling));
}
void put_fixed(Writer& w, const Frame& m) {
  w.u16(m.width);
  w.u16(m.height);
  w.u8(static_cast<std::uint8_t>(m.encoding));
  w.u32(m.queued_us);
  w.u32(m.cache_us);
  w.u32(m.render_us);
  w.u32(m.encode_us);
  w.u32(m.crc32);
  w.u32(static_cast<std::uint32_t>(m.data.size()));
}
void put(Writer& w, const Frame& m) {
  put_fixed(w, m);
  w.bytes(m.data);
}
void put(Writer& w, const Ping& m) { w.u64(m.payload); }
void put(Writer& w, const Pong& m) {
  w.u64(m.payload);
  w.u64(m.server_time_us);
}
void put(Writer& w, const ErrorReply& m) {
  w.u16(static_cast<std::uint16_t>(m.code));
  w.string(m.message.substr(0, kMaxMessageBytes));
}
void put(Writer&, const Bye&) {}
void put(Writer&, const GetStats&) {}
void put(Writer& w, const Stats& m) {
  w.u64(m.uptime_ms);
  w.u32(m.loops);
  w.u32(m.connections_open);
  w.u64(m.connections_total);
  w.u64(m.requests);
  w.u64(m.errors);
  w.u64(m.renders);
  w.u64(m.image_parts);
  w.u64(m.bytes_in);
  w.u64(m.bytes_out);
  w.u64(m.cache_hits);
  w.u64(m.cache_misses);
  w.u32(m.queue_p50_us);
  w.u32(m.queue_p99_us);
  w.u32(m.render_p50_us);
  w.u32(m.render_p99_us);
}

// ---- Payload decoders ----------------------------------------------------------------------------
// Each returns false with `what` set for a value out of range; the caller checks truncation and
// trailing bytes.

struct Failure {
  ErrorCode code = ErrorCode::kMalformed;
  std::string what;
};

bool fail(Failure& f, ErrorCode code, std::string what) {
  f.code = code;
  f.what = std::move(what);
  return false;
}

bool image_encoding(std::uint8_t v, ImageEncoding& out, Failure& f, const char* field) {
  if (v > 1) return fail(f, ErrorCode::kOutOfRange, std::string(field) + " " + std::to_string(v) + " is not 0 (raw) or 1 (jpeg)");
  out = static_cast<ImageEncoding>(v);
  return true;
}

bool subsampling(std::uint8_t v, Subsampling& out, Failure& f) {
  if (v > 1) return fail(f, ErrorCode::kOutOfRange, "subsampling " + std::to_string(v) + " is not 0 (4:2:0) or 1 (4:4:4)");
  out = static_cast<Subsampling>(v);
  return true;
}

PixelRect get_rect(Reader& r) {
  PixelRect rect;
  rect.x = r.u16();
  rect.y = r.u16();
  rect.width = r.u16();
  rect.height = r.u16();
  return rect;
}

Vec3 get_vec(Reader& r) {
  const double x = r.f64(), y = r.f64(), z = r.f64();
  return {x, y, z};
}

bool get(Reader& r, Hello& m, Failure&) {
  m.min_version = r.u16();
  m.max_version = r.u16();
  m.capabilities = r.u32();
  m.client_name = r.string(kMaxNameBytes);
  m.access_token = r.string(kMaxTokenBytes);
  return true;
}
bool get(Reader& r, Welcome& m, Failure&) {
  m.version = r.u16();
  m.capabilities = r.u32();
  m.max_request_bytes = r.u32();
  m.max_in_flight = r.u32();
  m.server_name = r.string(kMaxNameBytes);
  return true;
}
bool get(Reader&, ListDatasets&, Failure&) { return true; }
bool get(Reader& r, DatasetList& m, Failure& f) {
  const std::uint16_t n = r.u16();
  for (std::uint16_t i = 0; i < n && r.ok(); ++i) {
    DatasetSummary d;
    d.name = r.string(kMaxNameBytes);
    d.cameras_u = r.u16();
    d.cameras_v = r.u16();
    d.image_width = r.u16();
    d.image_height = r.u16();
    if (!image_encoding(r.u8(), d.encoding, f, "encoding")) return false;
    d.tile_size = r.u16();
    m.datasets.push_back(std::move(d));
  }
  return true;
}
bool get(Reader& r, GetMetadata& m, Failure&) {
  m.dataset = r.string(kMaxNameBytes);
  return true;
}
bool get(Reader& r, Metadata& m, Failure& f) {
  m.dataset = r.string(kMaxNameBytes);
  m.cameras_u = r.u16();
  m.cameras_v = r.u16();
  m.camera_spacing_u = r.f64();
  m.camera_spacing_v = r.f64();
  m.focal_distance = r.f64();
  m.image_width = r.u16();
  m.image_height = r.u16();
  m.pixel_pitch_s = r.f64();
  m.pixel_pitch_t = r.f64();
  if (!image_encoding(r.u8(), m.encoding, f, "encoding")) return false;
  m.jpeg_quality = r.u8();
  if (!subsampling(r.u8(), m.subsampling, f)) return false;
  m.tile_size = r.u16();
  for (std::uint8_t& c : m.background) c = r.u8();
  m.stored_bytes = r.u64();
  return true;
}
bool get(Reader& r, GetImage& m, Failure& f) {
  m.dataset = r.string(kMaxNameBytes);
  m.camera_j = r.u16();
  m.camera_k = r.u16();
  m.rect = get_rect(r);
  const std::uint8_t e = r.u8();
  if (e > 2) return fail(f, ErrorCode::kOutOfRange, "wanted encoding " + std::to_string(e) + " is not 0, 1 or 2");
  m.encoding = static_cast<WantedEncoding>(e);
  if ((m.rect.width == 0) != (m.rect.height == 0)) {
    return fail(f, ErrorCode::kOutOfRange, "tile rectangle has a zero width or height but not both");
  }
  return true;
}
bool get(Reader& r, ImageData& m, Failure& f) {
  m.camera_j = r.u16();
  m.camera_k = r.u16();
  m.rect = get_rect(r);
  if (!image_encoding(r.u8(), m.encoding, f, "encoding")) return false;
  m.crc32 = r.u32();
  m.data = r.bytes(r.u32());
  return true;
}
bool get(Reader& r, GetDataset& m, Failure& f) {
  m.dataset = r.string(kMaxNameBytes);
  const std::uint8_t e = r.u8();
  if (e > 1) return fail(f, ErrorCode::kOutOfRange, "wanted encoding " + std::to_string(e) + " is not 0 (stored) or 1 (raw)");
  m.encoding = static_cast<WantedEncoding>(e);
  return true;
}
bool get(Reader& r, DatasetEnd& m, Failure&) {
  m.images = r.u32();
  m.parts = r.u32();
  m.bytes = r.u64();
  return true;
}
bool get(Reader& r, Render& m, Failure& f) {
  m.dataset = r.string(kMaxNameBytes);
  m.eye = get_vec(r);
  m.look_at = get_vec(r);
  m.up = get_vec(r);
  m.fov_y_degrees = r.f64();
  m.width = r.u16();
  m.height = r.u16();
  m.scheme = r.u8();
  const std::uint8_t e = r.u8();
  m.jpeg_quality = r.u8();
  const std::uint8_t s = r.u8();
  if (!r.ok()) return true;  // truncation is reported by the caller
  if (m.scheme > 3) return fail(f, ErrorCode::kOutOfRange, "scheme " + std::to_string(m.scheme) + " is not 0..3");
  if (!image_encoding(e, m.encoding, f, "encoding") || !subsampling(s, m.subsampling, f)) return false;
  if (m.width < 1 || m.height < 1 || m.width > 16384 || m.height > 16384) {
    return fail(f, ErrorCode::kOutOfRange,
                "frame size " + std::to_string(m.width) + "x" + std::to_string(m.height) + " is outside 1..16384");
  }
  if (m.encoding == ImageEncoding::kJpeg && (m.jpeg_quality < 1 || m.jpeg_quality > 100)) {
    return fail(f, ErrorCode::kOutOfRange, "JPEG quality " + std::to_string(m.jpeg_quality) + " is outside 1..100");
  }
  return true;
}
bool get(Reader& r, Frame& m, Failure& f) {
  m.width = r.u16();
  m.height = r.u16();
  if (!image_encoding(r.u8(), m.encoding, f, "encoding")) return false;
  m.queued_us = r.u32();
  m.cache_us = r.u32();
  m.render_us = r.u32();
  m.encode_us = r.u32();
  m.crc32 = r.u32();
  m.data = r.bytes(r.u32());
  return true;
}
bool get(Reader& r, Ping& m, Failure&) {
  m.payload = r.u64();
  return true;
}
bool get(Reader& r, Pong& m, Failure&) {
  m.payload = r.u64();
  m.server_time_us = r.u64();
  return true;
}
bool get(Reader& r, ErrorReply& m, Failure&) {
  m.code = static_cast<ErrorCode>(r.u16());
  m.message = r.string(kMaxMessageBytes);
  return true;
}
bool get(Reader&, Bye&, Failure&) { return true; }
bool get(Reader&, GetStats&, Failure&) { return true; }
bool get(Reader& r, Stats& m, Failure&) {
  m.uptime_ms = r.u64();
  m.loops = r.u32();
  m.connections_open = r.u32();
  m.connections_total = r.u64();
  m.requests = r.u64();
  m.errors = r.u64();
  m.renders = r.u64();
  m.image_parts = r.u64();
  m.bytes_in = r.u64();
  m.bytes_out = r.u64();
  m.cache_hits = r.u64();
  m.cache_misses = r.u64();
  m.queue_p50_us = r.u32();
  m.queue_p99_us = r.u32();
  m.render_p50_us = r.u32();
  m.render_p99_us = r.u32();
  return true;
}

template <class T>
Decoded decode_as(std::span<const std::uint8_t> payload) {
  Reader r(payload);
  T message;
  Failure f;
  Decoded out;
  const bool in_range = get(r, message, f);
  if (r.ok() && !in_range) {
    out.error = f.code;
    out.what = f.what;
    return out;
  }
  if (!r.ok()) {
    out.error = ErrorCode::kMalformed;
    out.what = std::string(name_of(type_of(Message{T{}}))) + " payload is truncated or has an over-long string";
    return out;
  }
  if (!r.finished()) {
    out.error = ErrorCode::kMalformed;
    out.what = std::string(name_of(type_of(Message{T{}}))) + " payload has trailing bytes";
    return out;
  }
  out.ok = true;
  out.message = std::move(message);
  return out;
}

}  // namespace

std::string to_string(ErrorCode code) {
  switch (code) {
    case ErrorCode::kBadMagic: return "bad magic";
    case ErrorCode::kUnsupportedVersion: return "unsupported version";
    case ErrorCode::kUnknownType: return "unknown message type";
    case ErrorCode::kFrameTooLarge: return "frame too large";
    case ErrorCode::kMalformed: return "malformed message";
    case ErrorCode::kOutOfRange: return "field out of range";
    case ErrorCode::kUnknownDataset: return "unknown dataset";
    case ErrorCode::kUnknownCamera: return "unknown camera";
    case ErrorCode::kInvalidViewpoint: return "invalid viewpoint";
    case ErrorCode::kUnauthorized: return "unauthorized";
    case ErrorCode::kHelloRequired: return "hello required";
    case ErrorCode::kBusy: return "server busy";
    case ErrorCode::kInternal: return "internal error";
    case ErrorCode::kShuttingDown: return "shutting down";
    case ErrorCode::kTimeout: return "timeout";
  }
  return "error " + std::to_string(static_cast<int>(code));
}

MessageType type_of(const Message& message) {
  return std::visit(
      Overloaded{
          [](const Hello&) { return MessageType::kHello; },
          [](const Welcome&) { return MessageType::kWelcome; },
          [](const ListDatasets&) { return MessageType::kListDatasets; },
          [](const DatasetList&) { return MessageType::kDatasetList; },
          [](const GetMetadata&) { return MessageType::kGetMetadata; },
          [](const Metadata&) { return MessageType::kMetadata; },
          [](const GetImage&) { return MessageType::kGetImage; },
          [](const ImageData&) { return MessageType::kImage; },
          [](const GetDataset&) { return MessageType::kGetDataset; },
          [](const DatasetEnd&) { return MessageType::kDatasetEnd; },
          [](const Render&) { return MessageType::kRender; },
          [](const Frame&) { return MessageType::kFrame; },
          [](const Ping&) { return MessageType::kPing; },
          [](const Pong&) { return MessageType::kPong; },
          [](const ErrorReply&) { return MessageType::kError; },
          [](const Bye&) { return MessageType::kBye; },
          [](const GetStats&) { return MessageType::kGetStats; },
          [](const Stats&) { return MessageType::kStats; },
      },
      message);
}

const char* name_of(MessageType type) {
  switch (type) {
    case MessageType::kHello: return "HELLO";
    case MessageType::kWelcome: return "WELCOME";
    case MessageType::kListDatasets: return "LIST_DATASETS";
    case MessageType::kDatasetList: return "DATASET_LIST";
    case MessageType::kGetMetadata: return "GET_METADATA";
    case MessageType::kMetadata: return "METADATA";
    case MessageType::kGetImage: return "GET_IMAGE";
    case MessageType::kImage: return "IMAGE";
    case MessageType::kGetDataset: return "GET_DATASET";
    case MessageType::kDatasetEnd: return "DATASET_END";
    case MessageType::kRender: return "RENDER";
    case MessageType::kFrame: return "FRAME";
    case MessageType::kPing: return "PING";
    case MessageType::kPong: return "PONG";
    case MessageType::kError: return "ERROR";
    case MessageType::kBye: return "BYE";
    case MessageType::kGetStats: return "GET_STATS";
    case MessageType::kStats: return "STATS";
  }
  return "UNKNOWN";
}

void append_header(std::vector<std::uint8_t>& out, MessageType type, std::uint32_t request_id,
                   std::uint32_t payload_length, std::uint16_t flags) {
  Writer w(out);
  for (const std::uint8_t b : kMagic) w.u8(b);
  w.u8(kVersion);
  w.u8(static_cast<std::uint8_t>(type));
  w.u16(flags);
  w.u32(request_id);
  w.u32(payload_length);
}

namespace {

// Writes a header with a placeholder length, the payload, then patches the length.
template <class Body>
void append_with_length(std::vector<std::uint8_t>& out, MessageType type, std::uint32_t request_id, Body&& body) {
  const std::size_t start = out.size();
  append_header(out, type, request_id, 0);
  Writer w(out);
  body(w);
  const auto length = static_cast<std::uint32_t>(out.size() - start - kHeaderBytes);
  for (int i = 0; i < 4; ++i) out[start + 12 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(length >> (8 * i));
}

}  // namespace

void append_frame(std::vector<std::uint8_t>& out, std::uint32_t request_id, const Message& message) {
  append_with_length(out, type_of(message), request_id,
                     [&](Writer& w) { std::visit([&](const auto& m) { put(w, m); }, message); });
}

std::vector<std::uint8_t> encode_frame(std::uint32_t request_id, const Message& message) {
  std::vector<std::uint8_t> out;
  append_frame(out, request_id, message);
  return out;
}

std::vector<std::uint8_t> encode_prefix(std::uint32_t request_id, const ImageData& image) {
  std::vector<std::uint8_t> out;
  out.reserve(kHeaderBytes + 24);
  append_with_length(out, MessageType::kImage, request_id, [&](Writer& w) { put_fixed(w, image); });
  // The length covers the data that follows.
  const auto length = static_cast<std::uint32_t>(out.size() - kHeaderBytes + image.data.size());
  for (int i = 0; i < 4; ++i) out[12 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(length >> (8 * i));
  return out;
}

std::vector<std::uint8_t> encode_prefix(std::uint32_t request_id, const Frame& frame) {
  std::vector<std::uint8_t> out;
  out.reserve(kHeaderBytes + 32);
  append_with_length(out, MessageType::kFrame, request_id, [&](Writer& w) { put_fixed(w, frame); });
  const auto length = static_cast<std::uint32_t>(out.size() - kHeaderBytes + frame.data.size());
  for (int i = 0; i < 4; ++i) out[12 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(length >> (8 * i));
  return out;
}

HeaderStatus parse_header(std::span<const std::uint8_t> bytes, FrameHeader& header, std::uint32_t max_payload) {
  // A wrong magic is reported as soon as the bytes present disagree with it.
  const std::size_t have = std::min(bytes.size(), kMagic.size());
  if (!std::equal(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(have), kMagic.begin())) {
    return HeaderStatus::kBadMagic;
  }
  if (bytes.size() < kHeaderBytes) return HeaderStatus::kNeedMore;
  Reader r(bytes.subspan(4, kHeaderBytes - 4));
  header.version = r.u8();
  header.type = r.u8();
  header.flags = r.u16();
  header.request_id = r.u32();
  header.payload_length = r.u32();
  if (header.version != kVersion) return HeaderStatus::kBadVersion;
  if (header.payload_length > std::min(max_payload, kMaxPayloadBytes)) return HeaderStatus::kTooLarge;
  return HeaderStatus::kOk;
}

Decoded decode_payload(const FrameHeader& header, std::span<const std::uint8_t> payload) {
  switch (static_cast<MessageType>(header.type)) {
    case MessageType::kHello: return decode_as<Hello>(payload);
    case MessageType::kWelcome: return decode_as<Welcome>(payload);
    case MessageType::kListDatasets: return decode_as<ListDatasets>(payload);
    case MessageType::kDatasetList: return decode_as<DatasetList>(payload);
    case MessageType::kGetMetadata: return decode_as<GetMetadata>(payload);
    case MessageType::kMetadata: return decode_as<Metadata>(payload);
    case MessageType::kGetImage: return decode_as<GetImage>(payload);
    case MessageType::kImage: return decode_as<ImageData>(payload);
    case MessageType::kGetDataset: return decode_as<GetDataset>(payload);
    case MessageType::kDatasetEnd: return decode_as<DatasetEnd>(payload);
    case MessageType::kRender: return decode_as<Render>(payload);
    case MessageType::kFrame: return decode_as<Frame>(payload);
    case MessageType::kPing: return decode_as<Ping>(payload);
    case MessageType::kPong: return decode_as<Pong>(payload);
    case MessageType::kError: return decode_as<ErrorReply>(payload);
    case MessageType::kBye: return decode_as<Bye>(payload);
    case MessageType::kGetStats: return decode_as<GetStats>(payload);
    case MessageType::kStats: return decode_as<Stats>(payload);
  }
  Decoded out;
  out.error = ErrorCode::kUnknownType;
  out.what = "message type " + std::to_string(header.type) + " is unknown";
  return out;
}

}  // namespace lf::protocol
