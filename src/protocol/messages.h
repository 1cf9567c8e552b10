// The lightfield-serve wire protocol (docs/protocol.md): frame header, message types and their
// payloads, encoding and decoding. Pure functions over byte buffers, no I/O: the server, the
// client, the load generator, the tests and the fuzzer all use this code.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "common/vec3.h"

namespace lf::protocol {

// ---- Frame header: 16 bytes, little-endian ----------------------------------------------------
//   0  4  magic "LFSV"
//   4  1  version (1)
//   5  1  message type
//   6  2  flags (none defined in version 1: senders write 0, receivers ignore them)
//   8  4  request id (chosen by the client, echoed in every reply to that request)
//  12  4  payload length in bytes
inline constexpr std::array<std::uint8_t, 4> kMagic = {'L', 'F', 'S', 'V'};
inline constexpr std::uint8_t kVersion = 1;
inline constexpr std::size_t kHeaderBytes = 16;
// No frame may be larger than this, whatever a peer's configured limit.
inline constexpr std::uint32_t kMaxPayloadBytes = 256u << 20;
inline constexpr std::size_t kMaxNameBytes = 255;    // dataset, client and server names
inline constexpr std::size_t kMaxTokenBytes = 1024;  // access tokens
inline constexpr std::size_t kMaxMessageBytes = 4096;  // error texts, provenance is not sent

enum class MessageType : std::uint8_t {
  kHello = 1,          // client -> server
  kWelcome = 2,        // server -> client
  kListDatasets = 3,   // client -> server
  kDatasetList = 4,    // server -> client
  kGetMetadata = 5,    // client -> server
  kMetadata = 6,       // server -> client
  kGetImage = 7,       // client -> server
  kImage = 8,          // server -> client (also each part of a dataset stream)
  kGetDataset = 9,     // client -> server
  kDatasetEnd = 10,    // server -> client: the end of a dataset stream
  kRender = 11,        // client -> server
  kFrame = 12,         // server -> client
  kPing = 13,          // client -> server
  kPong = 14,          // server -> client
  kError = 15,         // server -> client
  kBye = 16,           // either way
  kGetStats = 17,      // client -> server
  kStats = 18,         // server -> client
};

enum class ErrorCode : std::uint16_t {
  kBadMagic = 1,            // fatal: the connection is closed
  kUnsupportedVersion = 2,  // fatal
  kUnknownType = 3,
  kFrameTooLarge = 4,       // fatal
  kMalformed = 5,           // payload shorter or longer than its type needs, bad string
  kOutOfRange = 6,          // a field outside its documented range
  kUnknownDataset = 7,
  kUnknownCamera = 8,
  kInvalidViewpoint = 9,    // non-finite or geometrically unusable viewer
  kUnauthorized = 10,       // fatal: missing or wrong access token
  kHelloRequired = 11,      // fatal: a request before hello
  kBusy = 12,               // fatal: too many connections
  kInternal = 13,
  kShuttingDown = 14,
  kTimeout = 15,            // fatal: idle, or a frame that arrived too slowly
};
std::string to_string(ErrorCode code);

enum class ImageEncoding : std::uint8_t { kRaw = 0, kJpeg = 1 };
// What a client wants an image sent as.
enum class WantedEncoding : std::uint8_t { kStored = 0, kRaw = 1, kJpeg = 2 };
enum class Subsampling : std::uint8_t { k420 = 0, k444 = 1 };

// A pixel rectangle of a camera image, raster coordinates; width = height = 0 means the whole image.
struct PixelRect {
  std::uint16_t x = 0, y = 0, width = 0, height = 0;
  bool whole() const { return width == 0 && height == 0; }
  friend bool operator==(PixelRect, PixelRect) = default;
};

// ---- Messages ---------------------------------------------------------------------------------
// Byte spans in decoded messages point into the buffer they were decoded from.

struct Hello {
  std::uint16_t min_version = kVersion;
  std::uint16_t max_version = kVersion;
  std::uint32_t capabilities = 0;
  std::string client_name;
  std::string access_token;
  friend bool operator==(const Hello&, const Hello&) = default;
};

struct Welcome {
  std::uint16_t version = kVersion;
  std::uint32_t capabilities = 0;
  std::uint32_t max_request_bytes = 0;  // the server's limit on request payloads
  std::uint32_t max_in_flight = 0;      // requests a connection may have outstanding
  std::string server_name;
  friend bool operator==(const Welcome&, const Welcome&) = default;
};

struct ListDatasets {
  friend bool operator==(const ListDatasets&, const ListDatasets&) = default;
};

struct DatasetSummary {
  std::string name;
  std::uint16_t cameras_u = 0, cameras_v = 0;
  std::uint16_t image_width = 0, image_height = 0;
  ImageEncoding encoding = ImageEncoding::kRaw;
  std::uint16_t tile_size = 0;
  friend bool operator==(const DatasetSummary&, const DatasetSummary&) = default;
};

struct DatasetList {
  std::vector<DatasetSummary> datasets;
  friend bool operator==(const DatasetList&, const DatasetList&) = default;
};

struct GetMetadata {
  std::string dataset;
  friend bool operator==(const GetMetadata&, const GetMetadata&) = default;
};

struct Metadata {
  std::string dataset;
  std::uint16_t cameras_u = 0, cameras_v = 0;
  double camera_spacing_u = 0, camera_spacing_v = 0;
  double focal_distance = 0;
  std::uint16_t image_width = 0, image_height = 0;
  double pixel_pitch_s = 0, pixel_pitch_t = 0;
  ImageEncoding encoding = ImageEncoding::kRaw;
  std::uint8_t jpeg_quality = 0;
  Subsampling subsampling = Subsampling::k420;
  std::uint16_t tile_size = 0;  // 0: images stored whole
  std::array<std::uint8_t, 3> background{};
  std::uint64_t stored_bytes = 0;  // all images as stored: what a dataset stream carries
  friend bool operator==(const Metadata&, const Metadata&) = default;
};

struct GetImage {
  std::string dataset;
  std::uint16_t camera_j = 0, camera_k = 0;
  PixelRect rect;
  WantedEncoding encoding = WantedEncoding::kStored;
  friend bool operator==(const GetImage&, const GetImage&) = default;
};

struct ImageData {
  std::uint16_t camera_j = 0, camera_k = 0;
  PixelRect rect;  // never "whole" in a reply: the actual rectangle
  ImageEncoding encoding = ImageEncoding::kRaw;
  std::uint32_t crc32 = 0;  // of data
  std::span<const std::uint8_t> data;
  friend bool operator==(const ImageData& a, const ImageData& b) {
    return a.camera_j == b.camera_j && a.camera_k == b.camera_k && a.rect == b.rect && a.encoding == b.encoding &&
           a.crc32 == b.crc32 && std::equal(a.data.begin(), a.data.end(), b.data.begin(), b.data.end());
  }
};

struct GetDataset {
  std::string dataset;
  WantedEncoding encoding = WantedEncoding::kStored;  // kStored or kRaw
  friend bool operator==(const GetDataset&, const GetDataset&) = default;
};

struct DatasetEnd {
  std::uint32_t images = 0;
  std::uint32_t parts = 0;  // image messages sent
  std::uint64_t bytes = 0;  // image data bytes sent
  friend bool operator==(const DatasetEnd&, const DatasetEnd&) = default;
};

struct Render {
  std::string dataset;
  Vec3 eye, look_at, up{0, 1, 0};
  double fov_y_degrees = 0;
  std::uint16_t width = 0, height = 0;
  std::uint8_t scheme = 1;  // 0 nearest, 1 uv-bilinear, 2 st-bilinear, 3 quadrilinear
  ImageEncoding encoding = ImageEncoding::kRaw;
  std::uint8_t jpeg_quality = 90;
  Subsampling subsampling = Subsampling::k420;
  friend bool operator==(const Render&, const Render&) = default;
};

struct Frame {
  std::uint16_t width = 0, height = 0;
  ImageEncoding encoding = ImageEncoding::kRaw;
  std::uint32_t queued_us = 0;  // from the request's arrival to the start of its work
  std::uint32_t cache_us = 0;   // loading and decoding the footprint's images
  std::uint32_t render_us = 0;  // footprint and interpolation
  std::uint32_t encode_us = 0;  // framebuffer encoding
  std::uint32_t crc32 = 0;      // of data
  std::span<const std::uint8_t> data;
  friend bool operator==(const Frame& a, const Frame& b) {
    return a.width == b.width && a.height == b.height && a.encoding == b.encoding && a.queued_us == b.queued_us &&
           a.cache_us == b.cache_us && a.render_us == b.render_us && a.encode_us == b.encode_us && a.crc32 == b.crc32 &&
           std::equal(a.data.begin(), a.data.end(), b.data.begin(), b.data.end());
  }
};

struct Ping {
  std::uint64_t payload = 0;  // echoed
  friend bool operator==(const Ping&, const Ping&) = default;
};

struct Pong {
  std::uint64_t payload = 0;
  std::uint64_t server_time_us = 0;  // the server's steady clock
  friend bool operator==(const Pong&, const Pong&) = default;
};

struct ErrorReply {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;
  friend bool operator==(const ErrorReply&, const ErrorReply&) = default;
};

struct Bye {
  friend bool operator==(const Bye&, const Bye&) = default;
};

struct GetStats {
  friend bool operator==(const GetStats&, const GetStats&) = default;
};

struct Stats {
  std::uint64_t uptime_ms = 0;
  std::uint32_t loops = 0;
  std::uint32_t connections_open = 0;
  std::uint64_t connections_total = 0;
  std::uint64_t requests = 0;
  std::uint64_t errors = 0;
  std::uint64_t renders = 0;
  std::uint64_t image_parts = 0;  // images and tiles sent, streams included
  std::uint64_t bytes_in = 0, bytes_out = 0;
  std::uint64_t cache_hits = 0, cache_misses = 0;  // decoded tiles for rendering
  std::uint32_t queue_p50_us = 0, queue_p99_us = 0;  // since start
  std::uint32_t render_p50_us = 0, render_p99_us = 0;
  friend bool operator==(const Stats&, const Stats&) = default;
};

using Message = std::variant<Hello, Welcome, ListDatasets, DatasetList, GetMetadata, Metadata, GetImage, ImageData,
                             GetDataset, DatasetEnd, Render, Frame, Ping, Pong, ErrorReply, Bye, GetStats, Stats>;

MessageType type_of(const Message& message);
const char* name_of(MessageType type);

// ---- Encoding ---------------------------------------------------------------------------------

// Appends one whole frame (header and payload).
void append_frame(std::vector<std::uint8_t>& out, std::uint32_t request_id, const Message& message);
std::vector<std::uint8_t> encode_frame(std::uint32_t request_id, const Message& message);

// The header and fixed fields of an image or frame reply whose `data` follows separately (the
// server writes stored bytes straight from its mapping): the bytes before the data.
std::vector<std::uint8_t> encode_prefix(std::uint32_t request_id, const ImageData& image);
std::vector<std::uint8_t> encode_prefix(std::uint32_t request_id, const Frame& frame);

// ---- Decoding ---------------------------------------------------------------------------------

struct FrameHeader {
  std::uint8_t version = kVersion;
  std::uint8_t type = 0;  // raw: may be a type this build does not know
  std::uint16_t flags = 0;
  std::uint32_t request_id = 0;
  std::uint32_t payload_length = 0;
};

enum class HeaderStatus { kOk, kNeedMore, kBadMagic, kBadVersion, kTooLarge };

// Reads a header from the start of `bytes`. kTooLarge when the payload exceeds `max_payload`
// (itself capped at kMaxPayloadBytes).
HeaderStatus parse_header(std::span<const std::uint8_t> bytes, FrameHeader& header,
                          std::uint32_t max_payload = kMaxPayloadBytes);

struct Decoded {
  bool ok = false;
  Message message;
  ErrorCode error = ErrorCode::kMalformed;  // when !ok
  std::string what;                         // when !ok: which field, what is wrong
};

// Decodes one payload of the header's type. Checks lengths and ranges that do not depend on a
// dataset (enums, string lengths, sizes); the receiver checks the rest.
Decoded decode_payload(const FrameHeader& header, std::span<const std::uint8_t> payload);

// Writes a header (used by encoders; exposed for tests of malformed frames).
void append_header(std::vector<std::uint8_t>& out, MessageType type, std::uint32_t request_id,
                   std::uint32_t payload_length, std::uint16_t flags = 0);

}  // namespace lf::protocol
