// The lightfield-serve wire protocol (docs/protocol.md): frame header, messages, encoding and
// decoding. Pure functions over byte buffers, no I/O: the server, the client, the load
// generator, the tests and the fuzzer all use this code.
//
// Each message is declared once, as a struct holding its wire type (kType), its name (kName) and
// its payload layout (fields(), read by the encoder and the decoder alike); a message whose
// fields have ranges to check declares out_of_range(). The Message variant lists every message;
// type numbers, names, encoders and decoders are all derived from it. Adding a message is its
// struct here, its entry in Message, and its handler in the receiver (docs/architecture.md).
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "common/vec3.h"

namespace lf::protocol {

// ---- Frame header: 16 bytes, little-endian ----------------------------------------------------
//   0  4  magic "LFSV"
//   4  1  version (1)
//   5  1  message type
//   6  2  flags (see below; receivers ignore bits they do not know)
//   8  4  request id (chosen by the client, echoed in every reply to that request)
//  12  4  payload length in bytes
inline constexpr std::array<std::uint8_t, 4> kMagic = {'L', 'F', 'S', 'V'};
inline constexpr std::uint8_t kVersion = 1;
inline constexpr std::size_t kHeaderBytes = 16;
// No frame may be larger than this, whatever a peer's configured limit.
inline constexpr std::uint32_t kMaxPayloadBytes = 256u << 20;
inline constexpr std::size_t kMaxNameBytes = 255;      // dataset, client and server names
inline constexpr std::size_t kMaxTokenBytes = 1024;    // access tokens
inline constexpr std::size_t kMaxMessageBytes = 4096;  // error texts

// Header flag: on RENDER, compute the CRC-32 of the frame (otherwise FRAME.crc32 is 0).
inline constexpr std::uint16_t kFlagFrameChecksum = 1;
// Header flag: on RENDER, the frame may be spoiled (superseded): when a newer RENDER with this
// flag arrives on the connection before this one's work has started, this one is answered with
// ERROR SUPERSEDED instead of being rendered. A client that shows only the newest view asks for
// frames faster than the server renders them without a queue of stale ones building up.
inline constexpr std::uint16_t kFlagSpoilable = 2;

// Capability bits a server announces in WELCOME.
inline constexpr std::uint32_t kCapabilityTiles = 1;
inline constexpr std::uint32_t kCapabilityJpegFrames = 2;
inline constexpr std::uint32_t kCapabilityDatasetStream = 4;
inline constexpr std::uint32_t kCapabilityStats = 8;
inline constexpr std::uint32_t kCapabilityPartitions = 16;  // GET_HOLDERS
inline constexpr std::uint32_t kCapabilityRooms = 32;       // CREATE_ROOM and the rest

// The header's type byte. Its values are the messages' kType; a received header may carry any
// byte, including types this build does not know.
enum class MessageType : std::uint8_t {};

enum class ErrorCode : std::uint16_t {
  kBadMagic = 1,            // fatal: the connection is closed
  kUnsupportedVersion = 2,  // fatal
  kUnknownType = 3,
  kFrameTooLarge = 4,  // fatal
  kMalformed = 5,      // payload shorter or longer than its type needs, bad string
  kOutOfRange = 6,     // a field outside its documented range
  kUnknownDataset = 7,
  kUnknownCamera = 8,
  kInvalidViewpoint = 9,  // non-finite or geometrically unusable viewer
  kUnauthorized = 10,     // fatal: missing or wrong access token
  kHelloRequired = 11,    // fatal: a request before hello
  kBusy = 12,             // fatal: too many connections
  kInternal = 13,
  kShuttingDown = 14,
  kTimeout = 15,     // fatal: idle, or a frame that arrived too slowly
  kNotHeld = 16,     // a camera (or a whole dataset) this server holds no copy of: ask its holders
  kSuperseded = 17,  // a spoilable render replaced by a newer one before it started
  kForbidden = 18,   // the access token does not allow this request (a right or a dataset), or
                     // a room member's role does not (a viewer moving the view)
  kUnknownRoom = 19,
  kRoomMembership = 20,  // not in a room (MOVE_ROOM, LEAVE_ROOM), or already in one (CREATE, JOIN)
};
std::string to_string(ErrorCode code);

// kDepthDeflate: a depth tile as datasets store it (docs/dataset-format.md "Depth maps"); only in
// IMAGE, answering a GET_IMAGE of ImageLayer::kDepth.
enum class ImageEncoding : std::uint8_t { kRaw = 0, kJpeg = 1, kDepthDeflate = 2 };
// What a client wants an image sent as.
enum class WantedEncoding : std::uint8_t { kStored = 0, kRaw = 1, kJpeg = 2 };
enum class Subsampling : std::uint8_t { k420 = 0, k444 = 1 };
// Which of a camera's rasters GET_IMAGE asks for: its image, or its depth map.
enum class ImageLayer : std::uint8_t { kImage = 0, kDepth = 1 };

// A pixel rectangle of a camera image, raster coordinates; width = height = 0 means the whole
// image.
struct PixelRect {
  std::uint16_t x = 0, y = 0, width = 0, height = 0;
  bool whole() const { return width == 0 && height == 0; }
  friend bool operator==(PixelRect, PixelRect) = default;
};

// ---- Messages ---------------------------------------------------------------------------------
// fields(m, io) lists the payload in wire order; `io` is the encoder or the decoder, with
//   u8 u16 u32 u64 (integers, or enums of that width), f64, vec3 (3 x f64), rect (4 x u16),
//   string(s, max bytes) (u16 length, UTF-8; cut to max bytes when encoded),
//   data(span) (u32 length, bytes),
//   list(vector) (u16 count, each element's fields),
//   strings(vector, max bytes) (u16 count, each a string).
// Byte spans in decoded messages point into the buffer they were decoded from.

struct Hello {
  static constexpr MessageType kType{1};  // client -> server
  static constexpr const char* kName = "HELLO";
  std::uint16_t min_version = kVersion;
  std::uint16_t max_version = kVersion;
  std::uint32_t capabilities = 0;
  std::string client_name;
  std::string access_token;
  static void fields(auto& m, auto& io) {
    io.u16(m.min_version);
    io.u16(m.max_version);
    io.u32(m.capabilities);
    io.string(m.client_name, kMaxNameBytes);
    io.string(m.access_token, kMaxTokenBytes);
  }
  friend bool operator==(const Hello&, const Hello&) = default;
};

struct Welcome {
  static constexpr MessageType kType{2};  // server -> client
  static constexpr const char* kName = "WELCOME";
  std::uint16_t version = kVersion;
  std::uint32_t capabilities = 0;
  std::uint32_t max_request_bytes = 0;  // the server's limit on request payloads
  std::uint32_t max_in_flight = 0;      // requests a connection may have outstanding
  std::string server_name;
  static void fields(auto& m, auto& io) {
    io.u16(m.version);
    io.u32(m.capabilities);
    io.u32(m.max_request_bytes);
    io.u32(m.max_in_flight);
    io.string(m.server_name, kMaxNameBytes);
  }
  friend bool operator==(const Welcome&, const Welcome&) = default;
};

struct ListDatasets {
  static constexpr MessageType kType{3};  // client -> server
  static constexpr const char* kName = "LIST_DATASETS";
  static void fields(auto&, auto&) {}
  friend bool operator==(const ListDatasets&, const ListDatasets&) = default;
};

struct DatasetSummary {
  std::string name;
  std::uint16_t cameras_u = 0, cameras_v = 0;
  std::uint16_t image_width = 0, image_height = 0;
  ImageEncoding encoding = ImageEncoding::kRaw;
  std::uint16_t tile_size = 0;
  static void fields(auto& m, auto& io) {
    io.string(m.name, kMaxNameBytes);
    io.u16(m.cameras_u);
    io.u16(m.cameras_v);
    io.u16(m.image_width);
    io.u16(m.image_height);
    io.u8(m.encoding);
    io.u16(m.tile_size);
  }
  friend bool operator==(const DatasetSummary&, const DatasetSummary&) = default;
};

struct DatasetList {
  static constexpr MessageType kType{4};  // server -> client
  static constexpr const char* kName = "DATASET_LIST";
  std::vector<DatasetSummary> datasets;
  static void fields(auto& m, auto& io) { io.list(m.datasets); }
  std::string out_of_range() const;
  friend bool operator==(const DatasetList&, const DatasetList&) = default;
};

struct GetMetadata {
  static constexpr MessageType kType{5};  // client -> server
  static constexpr const char* kName = "GET_METADATA";
  std::string dataset;
  static void fields(auto& m, auto& io) { io.string(m.dataset, kMaxNameBytes); }
  friend bool operator==(const GetMetadata&, const GetMetadata&) = default;
};

struct Metadata {
  static constexpr MessageType kType{6};  // server -> client
  static constexpr const char* kName = "METADATA";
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
  // Optional, last (each 0 when absent): the focal depth the dataset recommends (dataset.h's
  // SceneFocus; 0, none); whether the dataset has depth maps (1) and the disparities they hold
  // (dataset.h's depth_disparity_range), which a client needs to know which depth tiles a frame
  // reads (render/footprint.h's compute_depth_footprint).
  double recommended_focal_depth = 0;
  std::uint8_t depth_maps = 0;
  double depth_disparity_low = 0, depth_disparity_high = 0;
  static void fields(auto& m, auto& io) {
    io.string(m.dataset, kMaxNameBytes);
    io.u16(m.cameras_u);
    io.u16(m.cameras_v);
    io.f64(m.camera_spacing_u);
    io.f64(m.camera_spacing_v);
    io.f64(m.focal_distance);
    io.u16(m.image_width);
    io.u16(m.image_height);
    io.f64(m.pixel_pitch_s);
    io.f64(m.pixel_pitch_t);
    io.u8(m.encoding);
    io.u8(m.jpeg_quality);
    io.u8(m.subsampling);
    io.u16(m.tile_size);
    for (auto& channel : m.background) io.u8(channel);
    io.u64(m.stored_bytes);
    io.trailing_f64(m.recommended_focal_depth);
    io.trailing_u8(m.depth_maps);
    io.trailing_f64(m.depth_disparity_low);
    io.trailing_f64(m.depth_disparity_high);
  }
  std::string out_of_range() const;
  friend bool operator==(const Metadata&, const Metadata&) = default;
};

struct GetImage {
  static constexpr MessageType kType{7};  // client -> server
  static constexpr const char* kName = "GET_IMAGE";
  std::string dataset;
  std::uint16_t camera_j = 0, camera_k = 0;
  PixelRect rect;
  WantedEncoding encoding = WantedEncoding::kStored;
  // Optional, last: the depth layer's tiles are sent as stored only (kStored).
  ImageLayer layer = ImageLayer::kImage;
  static void fields(auto& m, auto& io) {
    io.string(m.dataset, kMaxNameBytes);
    io.u16(m.camera_j);
    io.u16(m.camera_k);
    io.rect(m.rect);
    io.u8(m.encoding);
    io.trailing_u8(m.layer);
  }
  std::string out_of_range() const;
  friend bool operator==(const GetImage&, const GetImage&) = default;
};

// IMAGE: a whole image, a tile, or a part of a dataset stream.
struct ImageData {
  static constexpr MessageType kType{8};  // server -> client
  static constexpr const char* kName = "IMAGE";
  std::uint16_t camera_j = 0, camera_k = 0;
  PixelRect rect;  // never "whole" in a reply: the actual rectangle
  ImageEncoding encoding = ImageEncoding::kRaw;
  std::uint32_t crc32 = 0;  // of data
  std::span<const std::uint8_t> data;
  static void fields(auto& m, auto& io) {
    io.u16(m.camera_j);
    io.u16(m.camera_k);
    io.rect(m.rect);
    io.u8(m.encoding);
    io.u32(m.crc32);
    io.data(m.data);
  }
  std::string out_of_range() const;
  friend bool operator==(const ImageData& a, const ImageData& b) {
    return a.camera_j == b.camera_j && a.camera_k == b.camera_k && a.rect == b.rect &&
           a.encoding == b.encoding && a.crc32 == b.crc32 &&
           std::equal(a.data.begin(), a.data.end(), b.data.begin(), b.data.end());
  }
};

struct GetDataset {
  static constexpr MessageType kType{9};  // client -> server
  static constexpr const char* kName = "GET_DATASET";
  std::string dataset;
  WantedEncoding encoding = WantedEncoding::kStored;  // kStored or kRaw
  static void fields(auto& m, auto& io) {
    io.string(m.dataset, kMaxNameBytes);
    io.u8(m.encoding);
  }
  std::string out_of_range() const;
  friend bool operator==(const GetDataset&, const GetDataset&) = default;
};

struct DatasetEnd {
  static constexpr MessageType kType{10};  // server -> client: the end of a dataset stream
  static constexpr const char* kName = "DATASET_END";
  std::uint32_t images = 0;
  std::uint32_t parts = 0;  // image messages sent
  std::uint64_t bytes = 0;  // image data bytes sent
  static void fields(auto& m, auto& io) {
    io.u32(m.images);
    io.u32(m.parts);
    io.u64(m.bytes);
  }
  friend bool operator==(const DatasetEnd&, const DatasetEnd&) = default;
};

struct Render {
  static constexpr MessageType kType{11};  // client -> server
  static constexpr const char* kName = "RENDER";
  std::string dataset;
  Vec3 eye, look_at, up{0, 1, 0};
  double fov_y_degrees = 0;
  std::uint16_t width = 0, height = 0;
  std::uint8_t scheme =
      1;  // 0 nearest, 1 uv-bilinear, 2 st-bilinear, 3 quadrilinear, 4 depth-corrected
  ImageEncoding encoding = ImageEncoding::kRaw;
  std::uint8_t jpeg_quality = 90;
  Subsampling subsampling = Subsampling::k420;
  // Optional, last: the focal plane as its disparity (render/geometry.h's Viewer); 0, the slab's
  // own plane, is not sent.
  double focal_disparity = 0;
  static void fields(auto& m, auto& io) {
    io.string(m.dataset, kMaxNameBytes);
    io.vec3(m.eye);
    io.vec3(m.look_at);
    io.vec3(m.up);
    io.f64(m.fov_y_degrees);
    io.u16(m.width);
    io.u16(m.height);
    io.u8(m.scheme);
    io.u8(m.encoding);
    io.u8(m.jpeg_quality);
    io.u8(m.subsampling);
    io.trailing_f64(m.focal_disparity);
  }
  std::string out_of_range() const;
  friend bool operator==(const Render&, const Render&) = default;
};

// FRAME's four timings are adjacent fields of one type: build it with designated initialisers.
struct Frame {
  static constexpr MessageType kType{12};  // server -> client
  static constexpr const char* kName = "FRAME";
  std::uint16_t width = 0, height = 0;
  ImageEncoding encoding = ImageEncoding::kRaw;
  std::uint32_t queued_us = 0;  // from the request's arrival to the start of its work
  std::uint32_t cache_us = 0;   // loading and decoding the footprint's images
  std::uint32_t render_us = 0;  // footprint and interpolation
  std::uint32_t encode_us = 0;  // framebuffer encoding
  std::uint32_t crc32 = 0;      // of data
  std::span<const std::uint8_t> data;
  static void fields(auto& m, auto& io) {
    io.u16(m.width);
    io.u16(m.height);
    io.u8(m.encoding);
    io.u32(m.queued_us);
    io.u32(m.cache_us);
    io.u32(m.render_us);
    io.u32(m.encode_us);
    io.u32(m.crc32);
    io.data(m.data);
  }
  std::string out_of_range() const;
  friend bool operator==(const Frame& a, const Frame& b) {
    return a.width == b.width && a.height == b.height && a.encoding == b.encoding &&
           a.queued_us == b.queued_us && a.cache_us == b.cache_us && a.render_us == b.render_us &&
           a.encode_us == b.encode_us && a.crc32 == b.crc32 &&
           std::equal(a.data.begin(), a.data.end(), b.data.begin(), b.data.end());
  }
};

struct Ping {
  static constexpr MessageType kType{13};  // client -> server
  static constexpr const char* kName = "PING";
  std::uint64_t payload = 0;  // echoed
  static void fields(auto& m, auto& io) { io.u64(m.payload); }
  friend bool operator==(const Ping&, const Ping&) = default;
};

struct Pong {
  static constexpr MessageType kType{14};  // server -> client
  static constexpr const char* kName = "PONG";
  std::uint64_t payload = 0;
  std::uint64_t server_time_us = 0;  // the server's steady clock
  static void fields(auto& m, auto& io) {
    io.u64(m.payload);
    io.u64(m.server_time_us);
  }
  friend bool operator==(const Pong&, const Pong&) = default;
};

struct ErrorReply {
  static constexpr MessageType kType{15};  // server -> client
  static constexpr const char* kName = "ERROR";
  ErrorCode code = ErrorCode::kInternal;
  std::string message;  // cut to kMaxMessageBytes when encoded
  // Optional, last: when a BUSY request may be tried again, in seconds (a per-subject rate
  // limit); 0, none, is not sent.
  double retry_after_s = 0;
  static void fields(auto& m, auto& io) {
    io.u16(m.code);
    io.string(m.message, kMaxMessageBytes);
    io.trailing_f64(m.retry_after_s);
  }
  friend bool operator==(const ErrorReply&, const ErrorReply&) = default;
};

struct Bye {
  static constexpr MessageType kType{16};  // either way
  static constexpr const char* kName = "BYE";
  static void fields(auto&, auto&) {}
  friend bool operator==(const Bye&, const Bye&) = default;
};

struct GetStats {
  static constexpr MessageType kType{17};  // client -> server
  static constexpr const char* kName = "GET_STATS";
  static void fields(auto&, auto&) {}
  friend bool operator==(const GetStats&, const GetStats&) = default;
};

struct Stats {
  static constexpr MessageType kType{18};  // server -> client
  static constexpr const char* kName = "STATS";
  std::uint64_t uptime_ms = 0;
  std::uint32_t loops = 0;
  std::uint32_t connections_open = 0;
  std::uint64_t connections_total = 0;
  std::uint64_t requests = 0;
  std::uint64_t errors = 0;
  std::uint64_t renders = 0;
  std::uint64_t image_parts = 0;  // images and tiles sent, streams included
  std::uint64_t bytes_in = 0, bytes_out = 0;
  std::uint64_t cache_hits = 0, cache_misses = 0;    // decoded tiles for rendering
  std::uint32_t queue_p50_us = 0, queue_p99_us = 0;  // since start
  std::uint32_t render_p50_us = 0, render_p99_us = 0;
  static void fields(auto& m, auto& io) {
    io.u64(m.uptime_ms);
    io.u32(m.loops);
    io.u32(m.connections_open);
    io.u64(m.connections_total);
    io.u64(m.requests);
    io.u64(m.errors);
    io.u64(m.renders);
    io.u64(m.image_parts);
    io.u64(m.bytes_in);
    io.u64(m.bytes_out);
    io.u64(m.cache_hits);
    io.u64(m.cache_misses);
    io.u32(m.queue_p50_us);
    io.u32(m.queue_p99_us);
    io.u32(m.render_p50_us);
    io.u32(m.render_p99_us);
  }
  friend bool operator==(const Stats&, const Stats&) = default;
};

// Which servers hold which cameras of a dataset split over several (docs/operations.md,
// "Partitioning a dataset over servers").
struct GetHolders {
  static constexpr MessageType kType{19};  // client -> server
  static constexpr const char* kName = "GET_HOLDERS";
  std::string dataset;
  static void fields(auto& m, auto& io) { io.string(m.dataset, kMaxNameBytes); }
  friend bool operator==(const GetHolders&, const GetHolders&) = default;
};

// The cameras [first_camera, end_camera) (index k * U + j) and the servers ("host:port") that
// hold them; here = 1 when the answering server does.
struct HolderPart {
  std::uint32_t first_camera = 0, end_camera = 0;
  std::uint8_t here = 0;
  std::vector<std::string> servers;
  static void fields(auto& m, auto& io) {
    io.u32(m.first_camera);
    io.u32(m.end_camera);
    io.u8(m.here);
    io.strings(m.servers, kMaxNameBytes);
  }
  friend bool operator==(const HolderPart&, const HolderPart&) = default;
};

struct Holders {
  static constexpr MessageType kType{20};  // server -> client
  static constexpr const char* kName = "HOLDERS";
  std::string dataset;
  std::vector<HolderPart> parts;  // in camera order, covering [0, U * V)
  static void fields(auto& m, auto& io) {
    io.string(m.dataset, kMaxNameBytes);
    io.list(m.parts);
  }
  std::string out_of_range() const;
  friend bool operator==(const Holders&, const Holders&) = default;
};

// ---- Rooms: a viewpoint shared by several clients (docs/protocol.md, "Rooms") ----------------

enum class RoomPolicy : std::uint8_t {
  kSingleController = 0,     // one member moves the view; control passes on when it leaves
  kMultipleControllers = 1,  // every controller moves it; the server orders the moves
};
enum class RoomRole : std::uint8_t { kViewer = 0, kController = 1 };

// A room's shared viewpoint: a RENDER's view without its frame's size and format.
struct RoomView {
  Vec3 eye, look_at, up{0, 1, 0};
  double fov_y_degrees = 0;
  double focal_disparity = 0;  // as RENDER's; 0 the slab's own plane
  static void fields(auto& m, auto& io) {
    io.vec3(m.eye);
    io.vec3(m.look_at);
    io.vec3(m.up);
    io.f64(m.fov_y_degrees);
    io.f64(m.focal_disparity);
  }
  friend bool operator==(const RoomView&, const RoomView&) = default;
};

// What a member receives with each viewpoint: width = height = 0, the viewpoint alone (a member
// that renders itself); otherwise also the frame the server renders of it, as RENDER's fields.
struct WantedFrame {
  std::uint16_t width = 0, height = 0;
  std::uint8_t scheme = 1;
  ImageEncoding encoding = ImageEncoding::kJpeg;
  std::uint8_t jpeg_quality = 90;
  Subsampling subsampling = Subsampling::k420;
  bool frames() const { return width != 0; }
  static void fields(auto& m, auto& io) {
    io.u16(m.width);
    io.u16(m.height);
    io.u8(m.scheme);
    io.u8(m.encoding);
    io.u8(m.jpeg_quality);
    io.u8(m.subsampling);
  }
  std::string out_of_range() const;
  friend bool operator==(const WantedFrame&, const WantedFrame&) = default;
};

// Creates a room on a dataset with its first view, and joins it (as JOIN_ROOM): answered by
// ROOM_JOINED, then the room's views.
struct CreateRoom {
  static constexpr MessageType kType{21};  // client -> server
  static constexpr const char* kName = "CREATE_ROOM";
  std::string dataset;
  RoomPolicy policy = RoomPolicy::kSingleController;
  RoomRole role = RoomRole::kController;
  WantedFrame wanted{};
  RoomView view{};
  static void fields(auto& m, auto& io) {
    io.string(m.dataset, kMaxNameBytes);
    io.u8(m.policy);
    io.u8(m.role);
    WantedFrame::fields(m.wanted, io);
    RoomView::fields(m.view, io);
  }
  std::string out_of_range() const;
  friend bool operator==(const CreateRoom&, const CreateRoom&) = default;
};

// Joins a room by its name: answered by ROOM_JOINED, then ROOM_VIEW (with its FRAME, for a
// member that wants frames) for the current view and each one after it, all with this request's
// id, until LEAVE_ROOM or the connection's end. A connection is in one room at a time.
struct JoinRoom {
  static constexpr MessageType kType{22};  // client -> server
  static constexpr const char* kName = "JOIN_ROOM";
  std::string room;
  RoomRole role = RoomRole::kViewer;
  WantedFrame wanted{};
  static void fields(auto& m, auto& io) {
    io.string(m.room, kMaxNameBytes);
    io.u8(m.role);
    WantedFrame::fields(m.wanted, io);
  }
  std::string out_of_range() const;
  friend bool operator==(const JoinRoom&, const JoinRoom&) = default;
};

struct RoomJoined {
  static constexpr MessageType kType{23};  // server -> client
  static constexpr const char* kName = "ROOM_JOINED";
  std::string room;  // its name: what others join it by
  std::string dataset;
  RoomPolicy policy = RoomPolicy::kSingleController;
  RoomRole role = RoomRole::kViewer;  // as asked
  std::uint32_t member = 0;           // this member's number in the room (from 1)
  std::uint32_t controller = 0;       // the member in control (single controller), or 0
  std::uint32_t members = 0;
  static void fields(auto& m, auto& io) {
    io.string(m.room, kMaxNameBytes);
    io.string(m.dataset, kMaxNameBytes);
    io.u8(m.policy);
    io.u8(m.role);
    io.u32(m.member);
    io.u32(m.controller);
    io.u32(m.members);
  }
  std::string out_of_range() const;
  friend bool operator==(const RoomJoined&, const RoomJoined&) = default;
};

// A controller moves the room's view: answered by the ROOM_VIEW it became (its sequence number),
// which every member then receives on its join's stream.
struct MoveRoom {
  static constexpr MessageType kType{24};  // client -> server
  static constexpr const char* kName = "MOVE_ROOM";
  RoomView view;
  static void fields(auto& m, auto& io) { RoomView::fields(m.view, io); }
  friend bool operator==(const MoveRoom&, const MoveRoom&) = default;
};

// One view of a room, in the order the server accepted them: sequence numbers rise by one per
// view (a member that is sent only the newest sees gaps). For a member that wants frames, its
// FRAME follows at once, with the same request id.
struct RoomViewUpdate {
  static constexpr MessageType kType{25};  // server -> client
  static constexpr const char* kName = "ROOM_VIEW";
  std::uint64_t sequence = 0;
  std::uint32_t author = 0;      // the member that moved it; 0: the server (control passed on)
  std::uint32_t controller = 0;  // the member in control now (single controller), or 0
  std::uint32_t members = 0;
  std::uint64_t accepted_us = 0;  // when the server accepted it: its clock, as PONG's
  RoomView view;
  static void fields(auto& m, auto& io) {
    io.u64(m.sequence);
    io.u32(m.author);
    io.u32(m.controller);
    io.u32(m.members);
    io.u64(m.accepted_us);
    RoomView::fields(m.view, io);
  }
  friend bool operator==(const RoomViewUpdate&, const RoomViewUpdate&) = default;
};

struct LeaveRoom {
  static constexpr MessageType kType{26};  // client -> server
  static constexpr const char* kName = "LEAVE_ROOM";
  static void fields(auto&, auto&) {}
  friend bool operator==(const LeaveRoom&, const LeaveRoom&) = default;
};

// The answer to LEAVE_ROOM: nothing more follows on the join's stream. What the member was sent,
// and the views it was not sent because a newer one replaced them while it was still reading an
// older one (spoiled).
struct RoomLeft {
  static constexpr MessageType kType{27};  // server -> client
  static constexpr const char* kName = "ROOM_LEFT";
  std::uint64_t views = 0;
  std::uint64_t frames = 0;
  std::uint64_t spoiled = 0;
  static void fields(auto& m, auto& io) {
    io.u64(m.views);
    io.u64(m.frames);
    io.u64(m.spoiled);
  }
  friend bool operator==(const RoomLeft&, const RoomLeft&) = default;
};

// Every message of the protocol: the one list from which type numbers, names, encoders and
// decoders are derived.
using Message = std::variant<Hello, Welcome, ListDatasets, DatasetList, GetMetadata, Metadata,
                             GetImage, ImageData, GetDataset, DatasetEnd, Render, Frame, Ping, Pong,
                             ErrorReply, Bye, GetStats, Stats, GetHolders, Holders, CreateRoom,
                             JoinRoom, RoomJoined, MoveRoom, RoomViewUpdate, LeaveRoom, RoomLeft>;

MessageType type_of(const Message& message);
// The message's name ("RENDER"), or "UNKNOWN" for a type no message has.
const char* name_of(MessageType type);

// `text` as valid UTF-8 of at most `max_bytes`: each byte that does not belong to a well-formed
// character (RFC 3629: no overlong forms, surrogates or code points over U+10FFFF) replaced by
// U+FFFD, and the result cut at a character boundary. What a sender applies to a string that may
// hold a peer's bytes (an ERROR echoing a dataset name).
std::string valid_utf8(std::string_view text, std::size_t max_bytes);

// ---- Encoding ---------------------------------------------------------------------------------

// Appends one whole frame (header and payload).
void append_frame(std::vector<std::uint8_t>& out, std::uint32_t request_id, const Message& message,
                  std::uint16_t flags = 0);
std::vector<std::uint8_t> encode_frame(std::uint32_t request_id, const Message& message,
                                       std::uint16_t flags = 0);

// The header and fixed fields of an image or frame reply whose `data` follows separately (the
// server writes stored bytes straight from its mapping): the bytes before the data.
std::vector<std::uint8_t> encode_prefix(std::uint32_t request_id, const ImageData& image);
std::vector<std::uint8_t> encode_prefix(std::uint32_t request_id, const Frame& frame);
// The same appended to `out`, so that a reused buffer costs no allocation.
void append_prefix(std::vector<std::uint8_t>& out, std::uint32_t request_id,
                   const ImageData& image);
void append_prefix(std::vector<std::uint8_t>& out, std::uint32_t request_id, const Frame& frame);

// Writes a header (used by encoders; exposed for tests of malformed frames).
void append_header(std::vector<std::uint8_t>& out, MessageType type, std::uint32_t request_id,
                   std::uint32_t payload_length, std::uint16_t flags = 0);

// ---- Decoding ---------------------------------------------------------------------------------

struct FrameHeader {
  std::uint8_t version = kVersion;
  MessageType type{};  // may be a type this build does not know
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

}  // namespace lf::protocol
