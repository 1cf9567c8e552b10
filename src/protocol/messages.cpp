#include "protocol/messages.h"

#include <type_traits>

#include "protocol/wire.h"

namespace lf::protocol {
namespace {

template <class T>
auto underlying(T v) {
  if constexpr (std::is_enum_v<T>) {
    return static_cast<std::underlying_type_t<T>>(v);
  } else {
    return v;
  }
}

// The encoder side of fields(): writes each field. Without data, a data field writes its
// length only and the bytes are left out (counted in omitted), for encode_prefix.
class FieldWriter {
 public:
  FieldWriter(std::vector<std::uint8_t>& out, bool with_data)
      : out_(out), w_(out), with_data_(with_data) {}
  void u8(auto v) { w_.u8(static_cast<std::uint8_t>(underlying(v))); }
  void u16(auto v) { w_.u16(static_cast<std::uint16_t>(underlying(v))); }
  void u32(std::uint32_t v) { w_.u32(v); }
  void u64(std::uint64_t v) { w_.u64(v); }
  void f64(double v) { w_.f64(v); }
  // A message's last fields, optional, in order: written up to the last that is not zero (finish()
  // cuts the zeros after it), so that a message without them is byte for byte what it was before
  // they existed.
  void trailing_f64(double v) {
    begin_trailing();
    f64(v);
    if (v != 0) kept_ = out_.size();
  }
  void trailing_u8(auto v) {
    begin_trailing();
    u8(v);
    if (underlying(v) != 0) kept_ = out_.size();
  }
  void finish() {
    if (kept_ != kNoTrailing) out_.resize(kept_);
  }
  void vec3(const Vec3& v) {
    f64(v.x);
    f64(v.y);
    f64(v.z);
  }
  void rect(const PixelRect& r) {
    u16(r.x);
    u16(r.y);
    u16(r.width);
    u16(r.height);
  }
  void string(const std::string& s, std::size_t max_bytes) {
    w_.string(std::string_view(s).substr(0, max_bytes));
  }
  void data(std::span<const std::uint8_t> bytes) {
    u32(static_cast<std::uint32_t>(bytes.size()));
    if (with_data_) {
      w_.bytes(bytes);
    } else {
      omitted_ += bytes.size();
    }
  }
  template <class T>
  void list(const std::vector<T>& items) {
    u16(static_cast<std::uint16_t>(items.size()));
    for (const T& item : items) T::fields(item, *this);
  }
  void strings(const std::vector<std::string>& items, std::size_t max_bytes) {
    u16(static_cast<std::uint16_t>(items.size()));
    for (const std::string& item : items) string(item, max_bytes);
  }
  std::size_t omitted() const { return omitted_; }

 private:
  static constexpr std::size_t kNoTrailing = ~std::size_t{0};
  void begin_trailing() {
    if (kept_ == kNoTrailing) kept_ = out_.size();
  }

  std::vector<std::uint8_t>& out_;
  std::size_t kept_ =
      kNoTrailing;  // where the message ends: after its last non-zero trailing field
  Writer w_;
  bool with_data_;
  std::size_t omitted_ = 0;
};

// The decoder side of fields(): reads each field; the Reader remembers the first failure.
class FieldReader {
 public:
  explicit FieldReader(std::span<const std::uint8_t> payload) : r_(payload) {}
  template <class T>
  void u8(T& v) {
    v = static_cast<T>(r_.u8());
  }
  template <class T>
  void u16(T& v) {
    v = static_cast<T>(r_.u16());
  }
  void u32(std::uint32_t& v) { v = r_.u32(); }
  void u64(std::uint64_t& v) { v = r_.u64(); }
  void f64(double& v) { v = r_.f64(); }
  // Each absent (0) unless a whole value is left, and every one after an absent one absent too
  // (fewer bytes are trailing bytes). The last present must not be 0 (a sender leaves it out), so
  // that every message has one encoding.
  void trailing_f64(double& v) {
    v = 0;
    if (trailing_present(8)) {
      v = r_.f64();
      last_trailing_zero_ = v == 0;
    }
  }
  template <class T>
  void trailing_u8(T& v) {
    v = static_cast<T>(0);
    if (trailing_present(1)) {
      const std::uint8_t byte = r_.u8();
      v = static_cast<T>(byte);
      last_trailing_zero_ = byte == 0;
    }
  }
  bool zero_tail() const { return last_trailing_zero_; }
  void vec3(Vec3& v) {
    f64(v.x);
    f64(v.y);
    f64(v.z);
  }
  void rect(PixelRect& r) {
    u16(r.x);
    u16(r.y);
    u16(r.width);
    u16(r.height);
  }
  void string(std::string& s, std::size_t max_bytes) { s = r_.string(max_bytes); }
  void data(std::span<const std::uint8_t>& bytes) { bytes = r_.bytes(r_.u32()); }
  template <class T>
  void list(std::vector<T>& items) {
    const std::uint16_t n = r_.u16();
    for (std::uint16_t i = 0; i < n && r_.ok(); ++i) {
      T item;
      T::fields(item, *this);
      items.push_back(std::move(item));
    }
  }
  void strings(std::vector<std::string>& items, std::size_t max_bytes) {
    const std::uint16_t n = r_.u16();
    for (std::uint16_t i = 0; i < n && r_.ok(); ++i) items.push_back(r_.string(max_bytes));
  }
  const Reader& reader() const { return r_; }

 private:
  // Whether the next trailing field, of `bytes`, is present; once one is not, none after it is.
  bool trailing_present(std::size_t bytes) {
    tail_ended_ = tail_ended_ || r_.remaining() < bytes;
    return !tail_ended_;
  }

  Reader r_;
  bool tail_ended_ = false;
  bool last_trailing_zero_ = false;
};

// Header, payload, then the length patched in: the one place a frame's length is written.
template <class M>
void append_message(std::vector<std::uint8_t>& out, std::uint32_t request_id, const M& message,
                    std::uint16_t flags, bool with_data) {
  const std::size_t start = out.size();
  append_header(out, M::kType, request_id, 0, flags);
  FieldWriter writer(out, with_data);
  M::fields(message, writer);
  writer.finish();
  const auto length =
      static_cast<std::uint32_t>(out.size() - start - kHeaderBytes + writer.omitted());
  for (std::size_t i = 0; i < 4; ++i) {
    out[start + 12 + i] = static_cast<std::uint8_t>(length >> (8 * i));
  }
}

template <class M>
Decoded decode_as(std::span<const std::uint8_t> payload) {
  FieldReader reader(payload);
  M message;
  M::fields(message, reader);
  Decoded out;
  if (!reader.reader().ok()) {
    out.what = std::string(M::kName) + " payload is truncated or has an over-long string";
    return out;
  }
  if (reader.zero_tail()) {
    out.what = std::string(M::kName) + " payload's last optional field is present but 0";
    return out;
  }
  if constexpr (requires { message.out_of_range(); }) {
    out.what = message.out_of_range();
    if (!out.what.empty()) {
      out.error = ErrorCode::kOutOfRange;
      return out;
    }
  }
  if (!reader.reader().finished()) {
    out.what = std::string(M::kName) + " payload has trailing bytes";
    return out;
  }
  out.ok = true;
  out.message = std::move(message);
  return out;
}

// Per type byte, each message's name and decoder, from the Message variant.
using DecodeFunction = Decoded (*)(std::span<const std::uint8_t>);
struct TypeTable {
  std::array<const char*, 256> names{};
  std::array<DecodeFunction, 256> decoders{};
};

template <class... Ms>
constexpr TypeTable make_type_table(std::variant<Ms...>*) {
  TypeTable table;
  ((table.names[static_cast<std::size_t>(Ms::kType)] = Ms::kName), ...);
  ((table.decoders[static_cast<std::size_t>(Ms::kType)] = &decode_as<Ms>), ...);
  return table;
}

template <class... Ms>
constexpr bool types_unique(std::variant<Ms...>*) {
  const std::array<MessageType, sizeof...(Ms)> types = {Ms::kType...};
  for (std::size_t i = 0; i < types.size(); ++i) {
    for (std::size_t j = i + 1; j < types.size(); ++j) {
      if (types[i] == types[j]) return false;
    }
  }
  return true;
}

static_assert(types_unique(static_cast<Message*>(nullptr)), "two messages share a type number");
constexpr TypeTable kTypes = make_type_table(static_cast<Message*>(nullptr));

std::string image_encoding_problem(ImageEncoding e) {
  const auto v = static_cast<unsigned>(e);
  return v > 1 ? "encoding " + std::to_string(v) + " is not 0 (raw) or 1 (jpeg)" : "";
}

std::string subsampling_problem(Subsampling s) {
  const auto v = static_cast<unsigned>(s);
  return v > 1 ? "subsampling " + std::to_string(v) + " is not 0 (4:2:0) or 1 (4:4:4)" : "";
}

// The first non-empty problem, or "".
std::string first_of(std::initializer_list<std::string> problems) {
  for (const std::string& p : problems) {
    if (!p.empty()) return p;
  }
  return {};
}

}  // namespace

// ---- Range checks --------------------------------------------------------------------------

std::string DatasetList::out_of_range() const {
  for (const DatasetSummary& d : datasets) {
    if (std::string p = image_encoding_problem(d.encoding); !p.empty()) return p;
  }
  return {};
}

std::string Metadata::out_of_range() const {
  if (depth_maps > 1) return "depth_maps " + std::to_string(depth_maps) + " is not 0 or 1";
  if (depth_maps == 0 && (depth_disparity_low != 0 || depth_disparity_high != 0))
    return "a depth disparity range without depth maps";
  if (!(depth_disparity_low <= depth_disparity_high))
    return "depth disparity range's low is above its high (or not a number)";
  return first_of({image_encoding_problem(encoding), subsampling_problem(subsampling)});
}

std::string GetImage::out_of_range() const {
  const auto e = static_cast<unsigned>(encoding);
  if (e > 2) return "wanted encoding " + std::to_string(e) + " is not 0, 1 or 2";
  const auto l = static_cast<unsigned>(layer);
  if (l > 1) return "layer " + std::to_string(l) + " is not 0 (image) or 1 (depth)";
  if (layer == ImageLayer::kDepth && encoding != WantedEncoding::kStored)
    return "depth tiles are sent as stored only (wanted encoding 0)";
  if ((rect.width == 0) != (rect.height == 0)) {
    return "tile rectangle has a zero width or height but not both";
  }
  return {};
}

std::string ImageData::out_of_range() const {
  const auto v = static_cast<unsigned>(encoding);
  return v > 2 ? "encoding " + std::to_string(v) + " is not 0 (raw), 1 (jpeg) or 2 (depth)" : "";
}

std::string GetDataset::out_of_range() const {
  const auto e = static_cast<unsigned>(encoding);
  return e > 1 ? "wanted encoding " + std::to_string(e) + " is not 0 (stored) or 1 (raw)" : "";
}

std::string Render::out_of_range() const {
  if (scheme > 4) return "scheme " + std::to_string(scheme) + " is not 0..4";
  if (std::string p =
          first_of({image_encoding_problem(encoding), subsampling_problem(subsampling)});
      !p.empty()) {
    return p;
  }
  if (width < 1 || height < 1 || width > 16384 || height > 16384) {
    return "frame size " + std::to_string(width) + "x" + std::to_string(height) +
           " is outside 1..16384";
  }
  if (encoding == ImageEncoding::kJpeg && (jpeg_quality < 1 || jpeg_quality > 100)) {
    return "JPEG quality " + std::to_string(jpeg_quality) + " is outside 1..100";
  }
  return {};
}

std::string Frame::out_of_range() const {
  return image_encoding_problem(encoding);
}

std::string WantedFrame::out_of_range() const {
  if (width == 0 && height == 0) return {};  // the viewpoints alone
  Render as_render;
  as_render.width = width;
  as_render.height = height;
  as_render.scheme = scheme;
  as_render.encoding = encoding;
  as_render.jpeg_quality = jpeg_quality;
  as_render.subsampling = subsampling;
  return as_render.out_of_range();
}

namespace {

std::string policy_problem(RoomPolicy policy) {
  const auto p = static_cast<unsigned>(policy);
  return p > 1
             ? "room policy " + std::to_string(p) + " is not 0 (single controller) or 1 (multiple)"
             : "";
}

std::string role_problem(RoomRole role) {
  const auto r = static_cast<unsigned>(role);
  return r > 1 ? "room role " + std::to_string(r) + " is not 0 (viewer) or 1 (controller)" : "";
}

}  // namespace

std::string CreateRoom::out_of_range() const {
  return first_of({policy_problem(policy), role_problem(role), wanted.out_of_range()});
}

std::string JoinRoom::out_of_range() const {
  return first_of({role_problem(role), wanted.out_of_range()});
}

std::string RoomJoined::out_of_range() const {
  return first_of({policy_problem(policy), role_problem(role)});
}

std::string Holders::out_of_range() const {
  std::uint32_t next = 0;
  for (const HolderPart& p : parts) {
    if (p.first_camera != next || p.end_camera <= p.first_camera) {
      return "part [" + std::to_string(p.first_camera) + ", " + std::to_string(p.end_camera) +
             ") does not follow camera " + std::to_string(next) + " without a gap or overlap";
    }
    if (p.here > 1) return "here " + std::to_string(p.here) + " is not 0 or 1";
    next = p.end_camera;
  }
  return {};
}

// ---- Names ---------------------------------------------------------------------------------

std::string to_string(ErrorCode code) {
  switch (code) {
    case ErrorCode::kBadMagic:
      return "bad magic";
    case ErrorCode::kUnsupportedVersion:
      return "unsupported version";
    case ErrorCode::kUnknownType:
      return "unknown message type";
    case ErrorCode::kFrameTooLarge:
      return "frame too large";
    case ErrorCode::kMalformed:
      return "malformed message";
    case ErrorCode::kOutOfRange:
      return "field out of range";
    case ErrorCode::kUnknownDataset:
      return "unknown dataset";
    case ErrorCode::kUnknownCamera:
      return "unknown camera";
    case ErrorCode::kInvalidViewpoint:
      return "invalid viewpoint";
    case ErrorCode::kUnauthorized:
      return "unauthorized";
    case ErrorCode::kHelloRequired:
      return "hello required";
    case ErrorCode::kBusy:
      return "server busy";
    case ErrorCode::kInternal:
      return "internal error";
    case ErrorCode::kShuttingDown:
      return "shutting down";
    case ErrorCode::kTimeout:
      return "timeout";
    case ErrorCode::kNotHeld:
      return "not held";
    case ErrorCode::kSuperseded:
      return "superseded";
    case ErrorCode::kForbidden:
      return "forbidden";
    case ErrorCode::kUnknownRoom:
      return "unknown room";
    case ErrorCode::kRoomMembership:
      return "room membership";
  }
  return "error " + std::to_string(static_cast<int>(code));
}

MessageType type_of(const Message& message) {
  return std::visit([](const auto& m) { return std::decay_t<decltype(m)>::kType; }, message);
}

const char* name_of(MessageType type) {
  const char* name = kTypes.names[static_cast<std::size_t>(type)];
  return name != nullptr ? name : "UNKNOWN";
}

namespace {

// The length of the well-formed UTF-8 character at the start of `s` (not empty), or 0.
std::size_t utf8_character(std::string_view s) {
  const auto byte = [&](std::size_t i) { return static_cast<unsigned char>(s[i]); };
  const unsigned lead = byte(0);
  if (lead < 0x80) return 1;
  std::size_t n = 0;
  unsigned low = 0x80, high = 0xBF;  // the range of the second byte
  if (lead >= 0xC2 && lead <= 0xDF) {
    n = 2;
  } else if (lead >= 0xE0 && lead <= 0xEF) {
    n = 3;
    if (lead == 0xE0) low = 0xA0;   // no overlong forms
    if (lead == 0xED) high = 0x9F;  // no surrogates
  } else if (lead >= 0xF0 && lead <= 0xF4) {
    n = 4;
    if (lead == 0xF0) low = 0x90;   // no overlong forms
    if (lead == 0xF4) high = 0x8F;  // nothing over U+10FFFF
  } else {
    return 0;
  }
  if (s.size() < n || byte(1) < low || byte(1) > high) return 0;
  for (std::size_t i = 2; i < n; ++i) {
    if (byte(i) < 0x80 || byte(i) > 0xBF) return 0;
  }
  return n;
}

}  // namespace

std::string valid_utf8(std::string_view text, std::size_t max_bytes) {
  static constexpr std::string_view kReplacement = "\xEF\xBF\xBD";  // U+FFFD
  std::string out;
  out.reserve(std::min(text.size(), max_bytes));
  while (!text.empty()) {
    const std::size_t n = utf8_character(text);
    const std::string_view character = n > 0 ? text.substr(0, n) : kReplacement;
    if (out.size() + character.size() > max_bytes) break;
    out += character;
    text.remove_prefix(n > 0 ? n : 1);
  }
  return out;
}

// ---- Encoding ------------------------------------------------------------------------------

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

void append_frame(std::vector<std::uint8_t>& out, std::uint32_t request_id, const Message& message,
                  std::uint16_t flags) {
  std::visit([&](const auto& m) { append_message(out, request_id, m, flags, true); }, message);
}

std::vector<std::uint8_t> encode_frame(std::uint32_t request_id, const Message& message,
                                       std::uint16_t flags) {
  std::vector<std::uint8_t> out;
  append_frame(out, request_id, message, flags);
  return out;
}

std::vector<std::uint8_t> encode_prefix(std::uint32_t request_id, const ImageData& image) {
  std::vector<std::uint8_t> out;
  out.reserve(kHeaderBytes + 24);
  append_prefix(out, request_id, image);
  return out;
}

std::vector<std::uint8_t> encode_prefix(std::uint32_t request_id, const Frame& frame) {
  std::vector<std::uint8_t> out;
  out.reserve(kHeaderBytes + 32);
  append_prefix(out, request_id, frame);
  return out;
}

void append_prefix(std::vector<std::uint8_t>& out, std::uint32_t request_id,
                   const ImageData& image) {
  append_message(out, request_id, image, 0, false);
}

void append_prefix(std::vector<std::uint8_t>& out, std::uint32_t request_id, const Frame& frame) {
  append_message(out, request_id, frame, 0, false);
}

// ---- Decoding ------------------------------------------------------------------------------

HeaderStatus parse_header(std::span<const std::uint8_t> bytes, FrameHeader& header,
                          std::uint32_t max_payload) {
  // A wrong magic is reported as soon as the bytes present disagree with it.
  const std::size_t have = std::min(bytes.size(), kMagic.size());
  if (!std::equal(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(have),
                  kMagic.begin())) {
    return HeaderStatus::kBadMagic;
  }
  if (bytes.size() < kHeaderBytes) return HeaderStatus::kNeedMore;
  Reader r(bytes.subspan(4, kHeaderBytes - 4));
  header.version = r.u8();
  header.type = static_cast<MessageType>(r.u8());
  header.flags = r.u16();
  header.request_id = r.u32();
  header.payload_length = r.u32();
  if (header.version != kVersion) return HeaderStatus::kBadVersion;
  if (header.payload_length > std::min(max_payload, kMaxPayloadBytes)) {
    return HeaderStatus::kTooLarge;
  }
  return HeaderStatus::kOk;
}

Decoded decode_payload(const FrameHeader& header, std::span<const std::uint8_t> payload) {
  const DecodeFunction decode = kTypes.decoders[static_cast<std::size_t>(header.type)];
  if (decode != nullptr) return decode(payload);
  Decoded out;
  out.error = ErrorCode::kUnknownType;
  out.what = "message type " + std::to_string(static_cast<unsigned>(header.type)) + " is unknown";
  return out;
}

}  // namespace lf::protocol
