#include "server/handlers.h"

#include <spdlog/spdlog.h>

#include "common/crc32.h"
#include "common/error.h"
#include "convert/convert.h"
#include "render/footprint.h"
#include "render/render.h"
#include "server/connection.h"
#include "server/frame_render.h"
#include "server/partition_map.h"
#include "server/request.h"
#include "server/room_handlers.h"

namespace lf::server {
namespace {

namespace proto = protocol;
using Clock = std::chrono::steady_clock;

// The catalog index of a dataset, or -1 after answering UNKNOWN_DATASET.
int find_dataset(Connection& c, std::uint32_t id, const std::string& name) {
  const int index = c.shared().catalog.find(name);
  if (index < 0) {
    c.reply_error(id, proto::ErrorCode::kUnknownDataset, "no dataset named \"" + name + "\"");
  }
  return index;
}

const Dataset& dataset_at(const Connection& c, int index) {
  return *c.shared().catalog.at(index).dataset;
}

// ---- HELLO, and the replies that need no work -----------------------------------------------

void handle(Connection& c, const Request& r, const proto::Hello& m) {
  if (c.hello_done) {
    c.reply_error(r.id, proto::ErrorCode::kMalformed,
                  "HELLO was already received on this connection");
    return;
  }
  if (m.min_version > proto::kVersion || m.max_version < proto::kVersion ||
      m.min_version > m.max_version) {
    c.reply_error(r.id, proto::ErrorCode::kUnsupportedVersion,
                  "client speaks versions " + std::to_string(m.min_version) + ".." +
                      std::to_string(m.max_version) + ", this server speaks 1",
                  true);
    return;
  }
  Admission admission = c.shared().gate()->admit(m.access_token, auth::unix_now_s());
  if (!admission.admitted) {
    c.reply_error(r.id, proto::ErrorCode::kUnauthorized, admission.refusal, true);
    return;
  }
  // Over mutual TLS a signed token must be the certificate's own.
  if (admission.claims && !c.certificate_subject.empty() &&
      admission.claims->subject != c.certificate_subject) {
    c.reply_error(r.id, proto::ErrorCode::kUnauthorized,
                  "token for " + admission.claims->subject + " presented with the certificate of " +
                      c.certificate_subject,
                  true);
    return;
  }
  // The subject the per-subject limits count: the token's, else the certificate's, else the
  // peer's address.
  std::string subject = c.peer().substr(0, c.peer().rfind(':'));
  if (!c.certificate_subject.empty()) subject = c.certificate_subject;
  if (admission.claims) subject = admission.claims->subject;
  if (!c.shared().limits.open(subject)) {
    c.reply_error(r.id, proto::ErrorCode::kBusy,
                  subject + " has " + std::to_string(c.shared().limits.settings().max_connections) +
                      " connections open, the limit per subject (max-connections-per-subject)",
                  true);
    return;
  }
  c.subject = subject;
  c.subject_counted = true;
  c.hello_done = true;
  c.claims = std::move(admission.claims);
  if (c.claims) {
    c.log_access("hello client=\"{}\" subject=\"{}\" rights={}", m.client_name, c.claims->subject,
                 auth::rights_string(c.claims->rights));
  } else {
    c.log_access("hello client=\"{}\"", m.client_name);
  }
  c.reply(r.id, proto::Welcome{
                    .version = proto::kVersion,
                    .capabilities = proto::kCapabilityTiles | proto::kCapabilityJpegFrames |
                                    proto::kCapabilityDatasetStream | proto::kCapabilityStats |
                                    proto::kCapabilityPartitions | proto::kCapabilityRooms,
                    .max_request_bytes = c.config().max_request_bytes,
                    .max_in_flight = static_cast<std::uint32_t>(c.config().max_in_flight),
                    .server_name = c.config().server_name,
                });
}

void handle(Connection& c, const Request& r, const proto::Ping& m) {
  c.reply(r.id, proto::Pong{m.payload, micros_between(c.shared().started, Clock::now())});
}

void handle(Connection& c, const Request& r, const proto::ListDatasets&) {
  proto::DatasetList list;
  for (const CatalogEntry& e : c.shared().catalog.entries()) {
    if (c.claims && !c.claims->allows_dataset(e.name)) continue;  // only those it may read
    list.datasets.push_back(convert::summary_of(e.name, *e.dataset));
  }
  c.reply(r.id, list);
}

void handle(Connection& c, const Request& r, const proto::GetMetadata& m) {
  const int index = find_dataset(c, r.id, m.dataset);
  if (index < 0) return;
  c.reply(r.id, convert::metadata_of(m.dataset, dataset_at(c, index)));
}

void handle(Connection& c, const Request& r, const proto::GetStats&) {
  c.reply(r.id, c.shared().stats());
}

void handle(Connection& c, const Request& r, const proto::GetHolders& m) {
  const int index = find_dataset(c, r.id, m.dataset);
  if (index < 0) return;
  const CatalogEntry& e = c.shared().catalog.at(index);
  const CameraRange held = e.dataset->part();
  proto::Holders holders{.dataset = m.dataset, .parts = {}};
  if (e.holders.empty()) {
    holders.parts.push_back({0, static_cast<std::uint32_t>(held.end), 1, {}});
  }
  for (const HolderRange& h : e.holders) {
    holders.parts.push_back({
        .first_camera = static_cast<std::uint32_t>(h.cameras.first),
        .end_camera = static_cast<std::uint32_t>(h.cameras.end),
        .here =
            static_cast<std::uint8_t>(held.first <= h.cameras.first && h.cameras.end <= held.end),
        .servers = h.servers,
    });
  }
  c.reply(r.id, holders);
}

void handle(Connection& c, const Request& r, const proto::Bye&) {
  c.bye = r.id;  // answered by the writer once everything else is sent
  c.begin_shutdown();
}

// ---- GET_IMAGE ------------------------------------------------------------------------------

// A stored tile, straight from the dataset's mapping.
void send_stored_tile(Connection& c, std::uint32_t id, const Dataset& d, int camera, int tile,
                      proto::ImageLayer layer = proto::ImageLayer::kImage) {
  const SlabGeometry& g = d.geometry();
  const bool depth = layer == proto::ImageLayer::kDepth;
  const proto::ImageData image{
      .camera_j = static_cast<std::uint16_t>(camera % g.cameras_u),
      .camera_k = static_cast<std::uint16_t>(camera / g.cameras_u),
      .rect = convert::wire_rect(d.tile_grid().rect(tile)),
      .encoding =
          depth ? proto::ImageEncoding::kDepthDeflate : convert::wire_encoding(d.spec().encoding),
      .crc32 = depth ? d.depth_tile_crc(camera, tile) : d.tile_crc(camera, tile),
      .data = depth ? d.depth_tile_bytes(camera, tile) : d.tile_bytes(camera, tile),
  };
  std::vector<std::uint8_t> head = c.loop().take_head();
  proto::append_prefix(head, id, image);
  c.enqueue({std::move(head), {}, image.data});
  c.loop().stats().add(c.loop().stats().image_parts);
}

// A rectangle of one camera image, decoded through the loop's cache and re-encoded: a job.
struct CutImage {
  std::uint32_t id;
  int dataset;
  int camera;
  proto::PixelRect rect;
  proto::ImageEncoding encoding;
  std::size_t reserved;  // Connection::reserve: the raw cut's footprint
};

void cut_image(Connection& c, const CutImage& job) {
  Reserved reserved(c, job.reserved);
  Loop& loop = c.loop();
  const Dataset& d = dataset_at(c, job.dataset);
  const SlabGeometry& g = d.geometry();
  const TileRect rect = convert::tile_rect(job.rect);
  const CacheCounts before = counts_of(loop.cache());
  Image cut;
  loop.cache().cut(job.dataset, d, job.camera, rect, cut, loop.codec());
  count_cache(loop, before);
  std::vector<std::uint8_t> body = loop.take_buffer();
  if (job.encoding == proto::ImageEncoding::kRaw) {
    body.assign(cut.pixels.begin(), cut.pixels.end());
  } else {
    const int quality = d.spec().encoding == Encoding::kJpeg ? d.spec().jpeg_quality : 90;
    loop.codec().encode_into(cut.pixels.data(), cut.width, cut.height, quality,
                             d.spec().subsampling, body);
  }
  const proto::ImageData image{
      .camera_j = static_cast<std::uint16_t>(job.camera % g.cameras_u),
      .camera_k = static_cast<std::uint16_t>(job.camera / g.cameras_u),
      .rect = job.rect,
      .encoding = job.encoding,
      .crc32 = crc32(body),
      .data = body,
  };
  std::vector<std::uint8_t> head = loop.take_head();
  proto::append_prefix(head, job.id, image);
  reserved.release();
  c.enqueue({std::move(head), std::move(body), {}});
  loop.stats().add(loop.stats().image_parts);
  c.end_request();
}

// The encoding a GET_IMAGE is answered in.
proto::ImageEncoding answer_encoding(proto::WantedEncoding wanted, proto::ImageEncoding stored) {
  switch (wanted) {
    case proto::WantedEncoding::kStored:
      return stored;
    case proto::WantedEncoding::kRaw:
      return proto::ImageEncoding::kRaw;
    case proto::WantedEncoding::kJpeg:
      return proto::ImageEncoding::kJpeg;
  }
  return stored;
}

// Why a GET_IMAGE names no camera of the dataset, or "" when it does.
std::string camera_problem(const proto::GetImage& m, const SlabGeometry& g) {
  if (m.camera_j >= g.cameras_u || m.camera_k >= g.cameras_v) {
    return "camera (" + std::to_string(m.camera_j) + "," + std::to_string(m.camera_k) +
           ") is outside the " + std::to_string(g.cameras_u) + "x" + std::to_string(g.cameras_v) +
           " grid";
  }
  return {};
}

// Why a GET_IMAGE's rectangle leaves the image, or "" when it does not.
std::string rect_problem(const proto::PixelRect& rect, const SlabGeometry& g) {
  if (rect.whole() ||
      (rect.x + rect.width <= g.image_width && rect.y + rect.height <= g.image_height)) {
    return {};
  }
  return "rectangle " + std::to_string(rect.width) + "x" + std::to_string(rect.height) + " at (" +
         std::to_string(rect.x) + "," + std::to_string(rect.y) + ") leaves the " +
         std::to_string(g.image_width) + "x" + std::to_string(g.image_height) + " image";
}

// Answers a GET_IMAGE straight from the mapping when it asks for what is stored: the whole raster
// (every stored tile of it, one IMAGE each) or exactly one stored tile of the layer. Returns false,
// having sent nothing, for any other rect.
bool send_stored(Connection& c, const Request& r, const proto::GetImage& m, const Dataset& d,
                 int camera) {
  const TileGrid& grid = d.tile_grid();
  const bool depth = m.layer == proto::ImageLayer::kDepth;
  if (m.rect.whole()) {
    for (int t = 0; t < grid.count(); ++t) send_stored_tile(c, r.id, d, camera, t, m.layer);
    c.log_access("{} {} ({},{})", depth ? "depth" : "image", m.dataset, m.camera_j, m.camera_k);
    return true;
  }
  const int tile = grid.tile_at(m.rect.x, m.rect.y);
  if (convert::wire_rect(grid.rect(tile)) != m.rect) return false;
  send_stored_tile(c, r.id, d, camera, tile, m.layer);
  c.log_access("{} {} ({},{}) #{}", depth ? "depth tile" : "tile", m.dataset, m.camera_j,
               m.camera_k, tile);
  return true;
}

void handle(Connection& c, const Request& r, const proto::GetImage& m) {
  const int index = find_dataset(c, r.id, m.dataset);
  if (index < 0) return;
  const Dataset& d = dataset_at(c, index);
  const SlabGeometry& g = d.geometry();
  if (std::string problem = camera_problem(m, g); !problem.empty()) {
    c.reply_error(r.id, proto::ErrorCode::kUnknownCamera, problem);
    return;
  }
  if (std::string problem = rect_problem(m.rect, g); !problem.empty()) {
    c.reply_error(r.id, proto::ErrorCode::kOutOfRange, problem);
    return;
  }
  const int camera = g.camera_index(m.camera_j, m.camera_k);
  if (!d.holds(camera)) {
    c.reply_error(r.id, proto::ErrorCode::kNotHeld,
                  not_held_message(c.shared().catalog.at(index), camera));
    return;
  }
  // Depth maps are served as stored only (GET_IMAGE's range check has made sure they are wanted
  // so).
  if (m.layer == proto::ImageLayer::kDepth) {
    if (!d.has_depth()) {
      c.reply_error(r.id, proto::ErrorCode::kOutOfRange,
                    "dataset " + m.dataset +
                        " has no depth maps (lfgen depth DATASET estimates them from its images)");
    } else if (!send_stored(c, r, m, d, camera)) {
      c.reply_error(r.id, proto::ErrorCode::kOutOfRange,
                    "depth maps are sent whole or in their stored tiles only (" +
                        std::to_string(d.tile_grid().tile_size()) + " px, from the top left)");
    }
    return;
  }
  const proto::ImageEncoding stored = convert::wire_encoding(d.spec().encoding);
  const proto::ImageEncoding wanted = answer_encoding(m.encoding, stored);
  if (wanted == stored && send_stored(c, r, m, d, camera)) return;
  // Anything else is cut or transcoded: CPU work, queued behind the loop's other work.
  const proto::PixelRect rect =
      m.rect.whole() ? convert::wire_rect({0, 0, g.image_width, g.image_height}) : m.rect;
  const std::size_t reserved =
      reply_footprint(static_cast<std::size_t>(rect.width) * rect.height * 3);
  c.reserve(reserved);
  c.begin_request();
  c.run_job(r.id, "cutting an image",
            [job = CutImage{r.id, index, camera, rect, wanted, reserved}](Connection& on) {
              cut_image(on, job);
            });
}

// ---- GET_DATASET ----------------------------------------------------------------------------

// The next image of a JPEG dataset streamed as raw: decoded by a job.
void send_transcoded_image(Connection& c) {
  if (!c.dataset_stream) return;
  DatasetStream& s = *c.dataset_stream;
  const Dataset& d = dataset_at(c, s.dataset);
  const SlabGeometry& g = d.geometry();
  Image decoded;
  decoded.pixels = c.loop().take_buffer();
  d.decode_image(s.camera, decoded, c.loop().codec());
  const proto::ImageData image{
      .camera_j = static_cast<std::uint16_t>(s.camera % g.cameras_u),
      .camera_k = static_cast<std::uint16_t>(s.camera / g.cameras_u),
      .rect = convert::wire_rect({0, 0, g.image_width, g.image_height}),
      .encoding = proto::ImageEncoding::kRaw,
      .crc32 = crc32(decoded.pixels),
      .data = decoded.pixels,
  };
  std::vector<std::uint8_t> head = c.loop().take_head();
  proto::append_prefix(head, s.request_id, image);
  ++s.parts;
  s.bytes += decoded.pixels.size();
  c.enqueue({std::move(head), std::move(decoded.pixels), {}});
  c.loop().stats().add(c.loop().stats().image_parts);
  ++s.camera;
  s.job_pending = false;
}

void handle(Connection& c, const Request& r, const proto::GetDataset& m) {
  const int index = find_dataset(c, r.id, m.dataset);
  if (index < 0) return;
  if (c.dataset_stream) {
    c.reply_error(r.id, proto::ErrorCode::kBusy,
                  "a dataset stream is already running on this connection");
    return;
  }
  const Dataset& d = dataset_at(c, index);
  // A part streams the cameras it holds.
  c.dataset_stream = DatasetStream{
      .request_id = r.id,
      .dataset = index,
      .transcode =
          m.encoding == proto::WantedEncoding::kRaw && d.spec().encoding == Encoding::kJpeg,
      .camera = d.part().first,
  };
  c.begin_request();
  c.log_access("dataset {}", m.dataset);
  pump_stream(c);
}

// ---- RENDER ---------------------------------------------------------------------------------

// A render, as its job needs it once the request's bytes are gone (not the dataset's name: a
// long one would cost the job an allocation).
struct RenderRequest {
  std::uint32_t id;
  FrameJob frame;
  std::uint64_t spoilable;  // its number among the connection's spoilable renders, or 0
  std::size_t reserved;     // Connection::reserve: the raw frame's footprint
};

void render_frame(Connection& c, const RenderRequest& job) {
  Reserved reserved(c, job.reserved);
  Loop& loop = c.loop();
  if (job.spoilable != 0 && job.spoilable != c.spoilable_renders) {
    loop.stats().add(loop.stats().spoiled_frames);
    reserved.release();
    c.reply_error(job.id, proto::ErrorCode::kSuperseded,
                  "superseded by a newer render before its work started");
    c.end_request();
    return;
  }
  const Dataset& ds = dataset_at(c, job.frame.dataset);
  RenderedFrame frame = render_frame_for(loop, ds, job.frame, c.config().jpeg_dct);
  if (c.shared().access_log) {  // its arguments alone would cost allocations
    c.log_access("render {} eye ({:.6g},{:.6g},{:.6g}) {}x{} {} queued {} us served {} us {} bytes",
                 ds.name(), job.frame.viewer.eye.x, job.frame.viewer.eye.y, job.frame.viewer.eye.z,
                 frame.reply.width, frame.reply.height, to_string(job.frame.scheme),
                 frame.reply.queued_us, frame.served_us, frame.body.size());
  }
  std::vector<std::uint8_t> head = loop.take_head();
  proto::append_prefix(head, job.id, frame.reply);
  reserved.release();
  c.enqueue({std::move(head), std::move(frame.body), {}});
  c.end_request();
}

void handle(Connection& c, const Request& r, const proto::Render& m) {
  const int index = find_dataset(c, r.id, m.dataset);
  if (index < 0) return;
  if (dataset_at(c, index).is_part()) {
    c.reply_error(r.id, proto::ErrorCode::kNotHeld,
                  render_not_held_message(c.shared().catalog.at(index)));
    return;
  }
  const Viewer viewer = convert::viewer_of(m);
  if (!frame_size_allowed(c, r, m.width, m.height) ||
      !viewer_valid(c, r, dataset_at(c, index).geometry(), viewer) ||
      !scheme_available(c, r, index, convert::scheme_of(m)) || !c.render_allowed(r.id, r.arrival)) {
    return;
  }
  const std::uint64_t pixels = std::uint64_t{m.width} * m.height;
  // The frame counts against the queue limit from now: a client that asks for frames and does
  // not read them stops being read before they are rendered, not after.
  const std::size_t reserved = reply_footprint(pixels * 3);
  c.reserve(reserved);
  c.begin_request();
  const RenderRequest job{
      .id = r.id,
      .frame = {.dataset = index,
                .viewer = viewer,
                .scheme = convert::scheme_of(m),
                .format = {.encoding = m.encoding,
                           .jpeg_quality = m.jpeg_quality,
                           .subsampling = m.subsampling},
                .checksum = (r.flags & proto::kFlagFrameChecksum) != 0,
                .arrival = r.arrival},
      .spoilable = (r.flags & proto::kFlagSpoilable) != 0 ? ++c.spoilable_renders : 0,
      .reserved = reserved,
  };
  c.run_job(r.id, "render", [job](Connection& on) { render_frame(on, job); });
}

// ---- What a signed token must allow ---------------------------------------------------------

Need need_of(const proto::Hello&) {
  return {};
}
Need need_of(const proto::Ping&) {
  return {};
}
Need need_of(const proto::Bye&) {
  return {};
}
Need need_of(const proto::ListDatasets&) {
  return {rights_of(auth::Right::kRead), {}};
}
Need need_of(const proto::GetMetadata& m) {
  return {rights_of(auth::Right::kRead), m.dataset};
}
Need need_of(const proto::GetImage& m) {
  return {rights_of(auth::Right::kRead), m.dataset};
}
Need need_of(const proto::GetDataset& m) {
  return {rights_of(auth::Right::kRead), m.dataset};
}
Need need_of(const proto::GetHolders& m) {
  return {rights_of(auth::Right::kRead), m.dataset};
}
Need need_of(const proto::Render& m) {
  return {rights_of(auth::Right::kRender), m.dataset};
}
Need need_of(const proto::GetStats&) {
  return {rights_of(auth::Right::kStats), {}};
}

// The types the server handles, and the types the protocol knows: one it knows and does not
// handle is a server-to-client message, answered UNKNOWN_TYPE before its payload is looked at.
struct TypeKinds {
  std::array<bool, 256> known{}, handled{};
};
template <class... Ms>
constexpr TypeKinds type_kinds(std::variant<Ms...>*) {
  TypeKinds kinds;
  ((kinds.known[static_cast<std::size_t>(Ms::kType)] = true), ...);
  ((kinds.handled[static_cast<std::size_t>(Ms::kType)] =
        requires(Connection & c, const Request& r, const Ms& m) { handle(c, r, m); }),
   ...);
  return kinds;
}
constexpr TypeKinds kTypeKinds = type_kinds(static_cast<proto::Message*>(nullptr));

}  // namespace

bool frame_size_allowed(Connection& c, const Request& r, int width, int height) {
  const std::uint64_t pixels = std::uint64_t(width) * std::uint64_t(height);
  if (pixels <= c.config().max_frame_pixels) return true;
  c.reply_error(r.id, proto::ErrorCode::kOutOfRange,
                "frame size " + std::to_string(width) + "x" + std::to_string(height) + " is " +
                    std::to_string(pixels) + " pixels, over this server's limit of " +
                    std::to_string(c.config().max_frame_pixels) + " (max-frame-pixels)");
  return false;
}

bool viewer_valid(Connection& c, const Request& r, const SlabGeometry& geometry,
                  const Viewer& viewer) {
  try {
    validate(geometry, viewer);
    return true;
  } catch (const Error& e) {
    c.reply_error(r.id, proto::ErrorCode::kInvalidViewpoint, e.what());
    return false;
  }
}

bool scheme_available(Connection& c, const Request& r, int index, Scheme scheme) {
  if (!needs_depth(scheme)) return true;
  const Dataset& ds = dataset_at(c, index);
  const auto refuse = [&](const std::string& why) {
    c.reply_error(r.id, proto::ErrorCode::kOutOfRange, why);
    return false;
  };
  if (!ds.has_depth()) {
    return refuse("dataset " + ds.name() + " has no depth maps, which the " + to_string(scheme) +
                  " scheme needs");
  }
  if (renders_from_mapping(ds)) {
    return refuse("dataset " + ds.name() +
                  " is raw and untiled, rendered from its mapping without "
                  "its depth maps: the " +
                  to_string(scheme) + " scheme needs it stored tiled or as JPEG (lfgen convert)");
  }
  ImageCache& cache = c.loop().cache();
  if (!cache.holds_whole(index, ds)) {
    return refuse("dataset " + ds.name() + " does not fit whole in this server's cache, and the " +
                  to_string(scheme) +
                  " scheme renders only from light fields held whole "
                  "(cache-bytes)");
  }
  const auto busy = [&](const std::string& what) {
    c.reply_error(r.id, proto::ErrorCode::kBusy,
                  "dataset " + ds.name() + " is still being decoded whole" + what + " for the " +
                      to_string(scheme) + " scheme",
                  false, 0.25);
    return false;
  };
  if (!cache.complete(index, ds)) {
    c.loop().complete_in_background(index, ds);  // (a plane scheme's frame would have started it)
    return busy("");
  }
  DepthState depth = DepthState::kBusy;
  try {
    depth = cache.build_depth(index);  // once per dataset, on the first such frame
  } catch (const std::exception& e) {
    c.report_failure(r.id, "decoding the depth maps", e);
    return false;
  }
  switch (depth) {
    case DepthState::kReady:
      return true;
    case DepthState::kBusy:
      return busy(" with its depth maps");
    case DepthState::kTooLarge:
      return refuse("the depth maps of dataset " + ds.name() +
                    " do not fit beside the light fields this server holds whole, and the " +
                    to_string(scheme) + " scheme needs them (cache-bytes)");
    case DepthState::kFailed:
      break;
  }
  return refuse("the depth maps of dataset " + ds.name() + " could not be decoded");
}

bool permitted(Connection& c, const Request& r, const Need& need) {
  if (!c.claims || need.rights == 0) return true;
  const auth::Claims& claims = *c.claims;
  if (auth::unix_now_s() >= claims.expiry_s) {
    c.reply_error(
        r.id, proto::ErrorCode::kUnauthorized,
        "token for " + claims.subject + " expired at " + auth::format_utc(claims.expiry_s), true);
    return false;
  }
  for (const auth::Right right :
       {auth::Right::kRead, auth::Right::kRender, auth::Right::kControl, auth::Right::kStats}) {
    if ((need.rights & rights_of(right)) == 0) continue;
    if (const std::string why = forbidden(claims, right, need.dataset); !why.empty()) {
      c.reply_error(r.id, proto::ErrorCode::kForbidden, why);
      return false;
    }
  }
  return true;
}

void pump_stream(Connection& c) {
  // Tops the reply queue up to half its limit, so a stream never holds more than that in
  // memory (stored tiles are only referenced) and other replies interleave with it.
  while (c.dataset_stream && !c.dataset_stream->job_pending &&
         c.queued_bytes() < c.config().max_queued_bytes / 2 && !c.closed()) {
    DatasetStream& s = *c.dataset_stream;
    const Dataset& d = dataset_at(c, s.dataset);
    if (s.camera == d.part().end) {
      c.reply(s.request_id,
              proto::DatasetEnd{static_cast<std::uint32_t>(d.part().count()), s.parts, s.bytes});
      c.end_stream();
      return;
    }
    if (s.transcode) {
      // JPEG sent as raw: decoding is CPU work, queued like any other.
      s.job_pending = true;
      c.run_job(s.request_id, "dataset stream", send_transcoded_image, &Connection::end_stream);
      return;
    }
    send_stored_tile(c, s.request_id, d, s.camera, s.tile);
    ++s.parts;
    s.bytes += d.tile_bytes(s.camera, s.tile).size();
    if (++s.tile == d.tile_grid().count()) {
      s.tile = 0;
      ++s.camera;
    }
  }
}

void handle_frame(Connection& c, const proto::FrameHeader& header,
                  std::span<const std::uint8_t> payload, Clock::time_point arrival) {
  const Request request{header.request_id, header.flags, arrival};
  if (!c.hello_done && header.type != proto::Hello::kType) {
    c.reply_error(request.id, proto::ErrorCode::kHelloRequired, "the first message must be HELLO",
                  true);
    return;
  }
  const auto type = static_cast<std::size_t>(header.type);
  if (kTypeKinds.known[type] && !kTypeKinds.handled[type]) {
    c.reply_error(request.id, proto::ErrorCode::kUnknownType,
                  std::string(proto::name_of(header.type)) + " is a server-to-client message");
    return;
  }
  proto::Decoded decoded = proto::decode_payload(header, payload);
  if (!decoded.ok) {
    c.reply_error(request.id, decoded.error, decoded.what);
    return;
  }
  try {
    std::visit(
        [&](const auto& m) {
          if constexpr (requires { handle(c, request, m); }) {
            if (permitted(c, request, need_of(m))) handle(c, request, m);
          } else {
            c.reply_error(request.id, proto::ErrorCode::kUnknownType,
                          std::string(m.kName) + " is a server-to-client message");
          }
        },
        decoded.message);
  } catch (const std::exception& e) {
    // A request that fails unexpectedly costs its client an error, never the server.
    c.report_failure(request.id, proto::name_of(header.type), e);
  }
}

}  // namespace lf::server
