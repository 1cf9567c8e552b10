#include "server/session.h"

#include <spdlog/spdlog.h>

#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/redirect_error.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>
#include <cmath>

#include "common/crc32.h"
#include "common/error.h"
#include "render/footprint.h"
#include "render/render.h"

namespace lf::server {

namespace asio = boost::asio;
using asio::use_awaitable;
using asio::ip::tcp;
using boost::system::error_code;
namespace proto = protocol;

namespace {

std::chrono::steady_clock::duration seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
}

std::string peer_name(const tcp::socket& socket) {
  error_code ec;
  const auto endpoint = socket.remote_endpoint(ec);
  return ec ? std::string("?") : endpoint.address().to_string() + ":" + std::to_string(endpoint.port());
}

proto::ImageEncoding wire_encoding(Encoding e) {
  return e == Encoding::kRaw ? proto::ImageEncoding::kRaw : proto::ImageEncoding::kJpeg;
}

proto::PixelRect wire_rect(const TileRect& r) {
  return {static_cast<std::uint16_t>(r.x), static_cast<std::uint16_t>(r.y), static_cast<std::uint16_t>(r.width),
          static_cast<std::uint16_t>(r.height)};
}

}  // namespace

Session::Session(Loop& loop, Shared& shared, tcp::socket socket)
    : loop_(loop),
      shared_(shared),
      socket_(std::move(socket)),
      peer_(peer_name(socket_)),
      reader_wake_(loop.io()),
      writer_wake_(loop.io()),
      watchdog_(loop.io()) {
  loop_.sessions().insert(this);
  loop_.stats().connections_open.fetch_add(1, std::memory_order_relaxed);
  loop_.stats().add(loop_.stats().connections_total);
  error_code ignored;
  socket_.set_option(tcp::no_delay(true), ignored);
}

Session::~Session() {
  loop_.sessions().erase(this);
  loop_.stats().connections_open.fetch_sub(1, std::memory_order_relaxed);
  shared_.open_connections.fetch_sub(1, std::memory_order_relaxed);
}

void Session::start() {
  log_access("connect");
  asio::co_spawn(loop_.io(), read_loop(shared_from_this()), asio::detached);
  asio::co_spawn(loop_.io(), write_loop(shared_from_this()), asio::detached);
  asio::co_spawn(loop_.io(), watchdog(shared_from_this()), asio::detached);
}

void Session::begin_shutdown() {
  if (closed_ || reading_done_) return;
  reading_done_ = true;
  error_code ignored;
  socket_.shutdown(tcp::socket::shutdown_receive, ignored);  // ends a pending read
  reader_wake_.cancel();
  writer_wake_.cancel();
}

void Session::close() {
  if (closed_) return;
  closed_ = true;
  reading_done_ = true;
  error_code ignored;
  socket_.shutdown(tcp::socket::shutdown_both, ignored);
  socket_.close(ignored);
  reader_wake_.cancel();
  writer_wake_.cancel();
  watchdog_.cancel();
  log_access("close");
}

bool Session::may_read() const {
  return in_flight_ < shared_.config.max_in_flight && queued_bytes_ <= shared_.config.max_queued_bytes;
}

void Session::set_read_deadline(Clock::time_point t) {
  read_deadline_ = t;
  if (t < watchdog_.expiry()) watchdog_.cancel();
}

void Session::set_write_deadline(Clock::time_point t) {
  write_deadline_ = t;
  if (t < watchdog_.expiry()) watchdog_.cancel();
}

// ---- Coroutines ----------------------------------------------------------------------------------

asio::awaitable<void> Session::read_loop(std::shared_ptr<Session>) {
  const ServerConfig& config = shared_.config;
  // Frames are parsed out of one buffer, every complete frame of a read dispatched before the
  // next read: a burst of pipelined requests is seen at once, so quick replies (a pong) are
  // not held behind queued work (renders) that arrived in the same burst.
  std::vector<std::uint8_t>& buffer = read_buffer_;
  buffer.resize(std::max<std::size_t>(64 * 1024, proto::kHeaderBytes + config.max_request_bytes));
  std::size_t begin = 0, end = 0;
  bool frame_started = false;
  error_code ec;
  while (!reading_done_) {
    // Dispatch what is complete, as long as back-pressure allows.
    while (may_read() && !reading_done_) {
      const std::span<const std::uint8_t> have(buffer.data() + begin, end - begin);
      proto::FrameHeader header;
      const proto::HeaderStatus status = proto::parse_header(have, header, config.max_request_bytes);
      if (status == proto::HeaderStatus::kNeedMore) break;
      if (status == proto::HeaderStatus::kBadMagic) {
        reply_error(0, proto::ErrorCode::kBadMagic, "frames must start with \"LFSV\"", true);
        co_return;
      }
      if (status == proto::HeaderStatus::kBadVersion) {
        reply_error(header.request_id, proto::ErrorCode::kUnsupportedVersion,
                    "frame version " + std::to_string(header.version) + " is not supported (this server speaks 1)", true);
        co_return;
      }
      if (status == proto::HeaderStatus::kTooLarge) {
        reply_error(header.request_id, proto::ErrorCode::kFrameTooLarge,
                    "payload of " + std::to_string(header.payload_length) + " bytes exceeds the limit of " +
                        std::to_string(config.max_request_bytes),
                    true);
        co_return;
      }
      const std::size_t size = proto::kHeaderBytes + header.payload_length;
      if (have.size() < size) break;
      loop_.stats().add(loop_.stats().bytes_in, size);
      loop_.stats().add(loop_.stats().requests);
      dispatch(header, have.subspan(proto::kHeaderBytes, header.payload_length), Clock::now());
      begin += size;
      frame_started = false;
    }
    if (reading_done_) break;
    if (!may_read()) {
      // A client that does not read its replies, or has too much outstanding, is not read
      // from until that drains.
      read_deadline_ = Clock::time_point::max();
      reader_wake_.expires_at(Clock::time_point::max());
      co_await reader_wake_.async_wait(asio::redirect_error(use_awaitable, ec));
      continue;
    }
    if (begin == end) begin = end = 0;
    if (begin > 0 && buffer.size() - end < proto::kHeaderBytes + config.max_request_bytes) {
      std::copy(buffer.begin() + static_cast<std::ptrdiff_t>(begin), buffer.begin() + static_cast<std::ptrdiff_t>(end),
                buffer.begin());
      end -= begin;
      begin = 0;
    }
    // Between frames a client may stay quiet up to the idle timeout; once a frame has started,
    // all of it must arrive within the read timeout from its first byte (a client trickling
    // bytes is dropped).
    if (begin == end) {
      set_read_deadline(Clock::now() + seconds(config.idle_timeout_s));
      frame_started = false;
    } else if (!frame_started) {
      set_read_deadline(Clock::now() + seconds(config.read_timeout_s));
      frame_started = true;
    }
    const std::size_t n = co_await socket_.async_read_some(asio::buffer(buffer.data() + end, buffer.size() - end),
                                                           asio::redirect_error(use_awaitable, ec));
    if (ec) break;
    end += n;
  }
  // The client closed its side, vanished, or we stopped reading: the writer finishes what is
  // in flight and closes.
  reading_done_ = true;
  read_deadline_ = Clock::time_point::max();
  writer_wake_.cancel();
}

asio::awaitable<void> Session::write_loop(std::shared_ptr<Session>) {
  const ServerConfig& config = shared_.config;
  std::vector<asio::const_buffer> buffers;
  error_code ec;
  while (!closed_) {
    if (queue_.empty() && stream_) pump_stream();
    if (queue_.empty()) {
      const bool finished = reading_done_ && in_flight_ == 0 && !stream_;
      if (finished && bye_ && !abort_) {
        reply(*bye_, proto::Bye{});
        bye_.reset();
        continue;
      }
      if (abort_ || finished) break;
      writer_wake_.expires_at(Clock::time_point::max());
      co_await writer_wake_.async_wait(asio::redirect_error(use_awaitable, ec));
      continue;
    }
    // Gather what is queued, up to a bound, into one write.
    buffers.clear();
    std::size_t count = 0, bytes = 0;
    for (const Outgoing& o : queue_) {
      if (count == 64 || (count > 0 && bytes > (4u << 20))) break;
      buffers.emplace_back(asio::buffer(o.head));
      if (!o.body.empty()) buffers.emplace_back(asio::buffer(o.body));
      if (!o.mapped.empty()) buffers.emplace_back(asio::buffer(o.mapped.data(), o.mapped.size()));
      bytes += o.size();
      ++count;
    }
    set_write_deadline(Clock::now() + seconds(config.write_timeout_s));
    co_await asio::async_write(socket_, buffers, asio::redirect_error(use_awaitable, ec));
    write_deadline_ = Clock::time_point::max();
    if (ec) break;  // the client vanished mid-transfer
    for (std::size_t i = 0; i < count; ++i) {
      if (queue_.front().body.capacity() > 0) loop_.give_buffer(std::move(queue_.front().body));
      queue_.pop_front();
    }
    queued_bytes_ -= bytes;
    loop_.stats().add(loop_.stats().bytes_out, bytes);
    if (may_read()) reader_wake_.cancel();
    if (stream_) pump_stream();
  }
  close();
}

asio::awaitable<void> Session::watchdog(std::shared_ptr<Session>) {
  error_code ec;
  while (!closed_) {
    watchdog_.expires_at(std::min(read_deadline_, write_deadline_));
    co_await watchdog_.async_wait(asio::redirect_error(use_awaitable, ec));
    if (closed_) break;
    const auto now = Clock::now();
    if (now >= write_deadline_) {
      spdlog::debug("{}: replies not read within {} s, closing", peer_, shared_.config.write_timeout_s);
      close();
      break;
    }
    if (now >= read_deadline_) {
      read_deadline_ = Clock::time_point::max();
      reply_error(0, proto::ErrorCode::kTimeout, "timed out waiting for a request or for the rest of a frame", true);
      begin_shutdown();
    }
  }
}

// ---- Requests ------------------------------------------------------------------------------------

void Session::dispatch(const proto::FrameHeader& header, std::span<const std::uint8_t> payload, Clock::time_point arrival) {
  const std::uint32_t id = header.request_id;
  const auto type = static_cast<proto::MessageType>(header.type);
  if (!hello_done_ && type != proto::MessageType::kHello) {
    reply_error(id, proto::ErrorCode::kHelloRequired, "the first message must be HELLO", true);
    return;
  }
  proto::Decoded decoded = proto::decode_payload(header, payload);
  if (!decoded.ok) {
    reply_error(id, decoded.error, decoded.what);
    return;
  }
  try {
    std::visit(
        [&](auto& m) {
          using T = std::decay_t<decltype(m)>;
          if constexpr (std::is_same_v<T, proto::Hello>) {
            on_hello(id, m);
          } else if constexpr (std::is_same_v<T, proto::Ping>) {
            reply(id, proto::Pong{m.payload, micros_between(shared_.started, Clock::now())});
          } else if constexpr (std::is_same_v<T, proto::ListDatasets>) {
            proto::DatasetList list;
            for (const CatalogEntry& e : shared_.catalog.entries()) {
              const SlabGeometry& g = e.dataset->geometry();
              list.datasets.push_back({e.name, static_cast<std::uint16_t>(g.cameras_u), static_cast<std::uint16_t>(g.cameras_v),
                                       static_cast<std::uint16_t>(g.image_width), static_cast<std::uint16_t>(g.image_height),
                                       wire_encoding(e.dataset->spec().encoding),
                                       static_cast<std::uint16_t>(e.dataset->spec().tile_size)});
            }
            reply(id, list);
          } else if constexpr (std::is_same_v<T, proto::GetMetadata>) {
            on_metadata(id, m);
          } else if constexpr (std::is_same_v<T, proto::GetImage>) {
            on_get_image(id, m);
          } else if constexpr (std::is_same_v<T, proto::GetDataset>) {
            on_get_dataset(id, m);
          } else if constexpr (std::is_same_v<T, proto::Render>) {
            on_render(id, m, (header.flags & kFlagFrameChecksum) != 0, arrival);
          } else if constexpr (std::is_same_v<T, proto::GetStats>) {
            reply(id, shared_.stats());
          } else if constexpr (std::is_same_v<T, proto::Bye>) {
            bye_ = id;  // answered by the writer once everything else is sent
            begin_shutdown();
          } else {
            reply_error(id, proto::ErrorCode::kUnknownType,
                        std::string(proto::name_of(type)) + " is a server-to-client message");
          }
        },
        decoded.message);
  } catch (const std::exception& e) {
    // A request that fails unexpectedly costs its client an error, never the server.
    spdlog::error("{}: {} failed: {}", peer_, proto::name_of(type), e.what());
    reply_error(id, proto::ErrorCode::kInternal, e.what());
  }
}

int Session::find_dataset(std::uint32_t id, const std::string& name) {
  const int index = shared_.catalog.find(name);
  if (index < 0) reply_error(id, proto::ErrorCode::kUnknownDataset, "no dataset named \"" + name + "\"");
  return index;
}

void Session::on_hello(std::uint32_t id, const proto::Hello& m) {
  if (hello_done_) {
    reply_error(id, proto::ErrorCode::kMalformed, "HELLO was already received on this connection");
    return;
  }
  if (m.min_version > proto::kVersion || m.max_version < proto::kVersion || m.min_version > m.max_version) {
    reply_error(id, proto::ErrorCode::kUnsupportedVersion,
                "client speaks versions " + std::to_string(m.min_version) + ".." + std::to_string(m.max_version) +
                    ", this server speaks 1",
                true);
    return;
  }
  if (!shared_.config.access_token.empty() && m.access_token != shared_.config.access_token) {
    reply_error(id, proto::ErrorCode::kUnauthorized, m.access_token.empty() ? "an access token is required" : "wrong access token", true);
    return;
  }
  hello_done_ = true;
  log_access("hello client=\"{}\"", m.client_name);
  reply(id, proto::Welcome{proto::kVersion,
                           kCapabilityTiles | kCapabilityJpegFrames | kCapabilityDatasetStream | kCapabilityStats,
                           shared_.config.max_request_bytes, static_cast<std::uint32_t>(shared_.config.max_in_flight),
                           shared_.config.server_name});
}

void Session::on_metadata(std::uint32_t id, const proto::GetMetadata& m) {
  const int index = find_dataset(id, m.dataset);
  if (index < 0) return;
  const Dataset& d = *shared_.catalog.at(index).dataset;
  const SlabGeometry& g = d.geometry();
  const DatasetSpec& s = d.spec();
  proto::Metadata out;
  out.dataset = m.dataset;
  out.cameras_u = static_cast<std::uint16_t>(g.cameras_u);
  out.cameras_v = static_cast<std::uint16_t>(g.cameras_v);
  out.camera_spacing_u = g.camera_spacing_u;
  out.camera_spacing_v = g.camera_spacing_v;
  out.focal_distance = g.focal_distance;
  out.image_width = static_cast<std::uint16_t>(g.image_width);
  out.image_height = static_cast<std::uint16_t>(g.image_height);
  out.pixel_pitch_s = g.pixel_pitch_s;
  out.pixel_pitch_t = g.pixel_pitch_t;
  out.encoding = wire_encoding(s.encoding);
  out.jpeg_quality = s.encoding == Encoding::kJpeg ? static_cast<std::uint8_t>(s.jpeg_quality) : 0;
  out.subsampling = s.subsampling == ChromaSubsampling::k444 ? proto::Subsampling::k444 : proto::Subsampling::k420;
  out.tile_size = static_cast<std::uint16_t>(s.tile_size);
  out.background = {s.background.r, s.background.g, s.background.b};
  std::uint64_t stored = 0;
  for (int c = 0; c < g.camera_count(); ++c) stored += d.image_stored_bytes(c);
  out.stored_bytes = stored;
  reply(id, out);
}

void Session::on_get_image(std::uint32_t id, const proto::GetImage& m) {
  const int index = find_dataset(id, m.dataset);
  if (index < 0) return;
  const Dataset& d = *shared_.catalog.at(index).dataset;
  const SlabGeometry& g = d.geometry();
  if (m.camera_j >= g.cameras_u || m.camera_k >= g.cameras_v) {
    reply_error(id, proto::ErrorCode::kUnknownCamera,
                "camera (" + std::to_string(m.camera_j) + "," + std::to_string(m.camera_k) + ") is outside the " +
                    std::to_string(g.cameras_u) + "x" + std::to_string(g.cameras_v) + " grid");
    return;
  }
  if (!m.rect.whole() && (m.rect.x + m.rect.width > g.image_width || m.rect.y + m.rect.height > g.image_height)) {
    reply_error(id, proto::ErrorCode::kOutOfRange,
                "rectangle " + std::to_string(m.rect.width) + "x" + std::to_string(m.rect.height) + " at (" +
                    std::to_string(m.rect.x) + "," + std::to_string(m.rect.y) + ") leaves the " + std::to_string(g.image_width) +
                    "x" + std::to_string(g.image_height) + " image");
    return;
  }
  const int camera = g.camera_index(m.camera_j, m.camera_k);
  const proto::ImageEncoding stored = wire_encoding(d.spec().encoding);
  const proto::ImageEncoding wanted = m.encoding == proto::WantedEncoding::kStored ? stored
                                      : m.encoding == proto::WantedEncoding::kRaw  ? proto::ImageEncoding::kRaw
                                                                                   : proto::ImageEncoding::kJpeg;
  const TileGrid& grid = d.tile_grid();
  // Served as stored, straight from the mapping: a whole image (every stored tile of it, one
  // IMAGE each), or exactly one stored tile.
  const auto send_stored = [&](int tile) {
    proto::ImageData image{m.camera_j, m.camera_k, wire_rect(grid.rect(tile)), stored, d.tile_crc(camera, tile),
                           d.tile_bytes(camera, tile)};
    enqueue({proto::encode_prefix(id, image), {}, image.data});
    loop_.stats().add(loop_.stats().image_parts);
  };
  if (wanted == stored) {
    if (m.rect.whole()) {
      for (int t = 0; t < grid.count(); ++t) send_stored(t);
      log_access("image {} ({},{})", m.dataset, m.camera_j, m.camera_k);
      return;
    }
    const int tile = grid.tile_at(m.rect.x, m.rect.y);
    if (wire_rect(grid.rect(tile)) == m.rect) {
      send_stored(tile);
      log_access("tile {} ({},{}) #{}", m.dataset, m.camera_j, m.camera_k, tile);
      return;
    }
  }
  // Anything else is cut or transcoded: CPU work, queued behind the loop's other work.
  proto::PixelRect rect = m.rect;
  if (rect.whole()) {
    rect = {0, 0, static_cast<std::uint16_t>(g.image_width), static_cast<std::uint16_t>(g.image_height)};
  }
  ++in_flight_;
  loop_.post_work([self = shared_from_this(), id, index, camera, rect, wanted] {
    self->cut_image(id, index, camera, rect, wanted);
  });
}

void Session::cut_image(std::uint32_t id, int dataset, int camera, proto::PixelRect rect, proto::ImageEncoding encoding) {
  if (closed_) return;
  try {
    const Dataset& d = *shared_.catalog.at(dataset).dataset;
    const SlabGeometry& g = d.geometry();
    const TileGrid& grid = d.tile_grid();
    std::vector<int> tiles;
    for (int t = 0; t < grid.count(); ++t) {
      const TileRect r = grid.rect(t);
      if (r.x < rect.x + rect.width && rect.x < r.x + r.width && r.y < rect.y + rect.height && rect.y < r.y + r.height) {
        tiles.push_back(t);
      }
    }
    const std::uint64_t hits = loop_.cache().hits(), misses = loop_.cache().misses();
    const std::uint8_t* raster = loop_.cache().raster(dataset, d, camera, tiles, loop_.codec());
    loop_.stats().add(loop_.stats().cache_hits, loop_.cache().hits() - hits);
    loop_.stats().add(loop_.stats().cache_misses, loop_.cache().misses() - misses);
    Image cut(rect.width, rect.height);
    const std::size_t pitch = static_cast<std::size_t>(g.image_width) * 3;
    for (int y = 0; y < rect.height; ++y) {
      const std::uint8_t* from = raster + (rect.y + y) * pitch + static_cast<std::size_t>(rect.x) * 3;
      std::copy(from, from + cut.row_bytes(), cut.row(y));
    }
    std::vector<std::uint8_t> body = loop_.take_buffer();
    if (encoding == proto::ImageEncoding::kRaw) {
      body.assign(cut.pixels.begin(), cut.pixels.end());
    } else {
      const int quality = d.spec().encoding == Encoding::kJpeg ? d.spec().jpeg_quality : 90;
      loop_.codec().encode_into(cut.pixels.data(), cut.width, cut.height, quality, d.spec().subsampling, body);
    }
    const SlabGeometry& geometry = g;
    proto::ImageData image{static_cast<std::uint16_t>(camera % geometry.cameras_u),
                           static_cast<std::uint16_t>(camera / geometry.cameras_u), rect, encoding, crc32(body), body};
    std::vector<std::uint8_t> head = proto::encode_prefix(id, image);
    enqueue({std::move(head), std::move(body), {}});
    loop_.stats().add(loop_.stats().image_parts);
  } catch (const std::exception& e) {
    spdlog::error("{}: cutting an image failed: {}", peer_, e.what());
    reply_error(id, proto::ErrorCode::kInternal, e.what());
  }
  finish_request();
}

void Session::on_get_dataset(std::uint32_t id, const proto::GetDataset& m) {
  const int index = find_dataset(id, m.dataset);
  if (index < 0) return;
  if (stream_) {
    reply_error(id, proto::ErrorCode::kBusy, "a dataset stream is already running on this connection");
    return;
  }
  const Dataset& d = *shared_.catalog.at(index).dataset;
  Stream s;
  s.request_id = id;
  s.dataset = index;
  s.transcode = m.encoding == proto::WantedEncoding::kRaw && d.spec().encoding == Encoding::kJpeg;
  stream_ = s;
  ++in_flight_;
  log_access("dataset {}", m.dataset);
  pump_stream();
}

void Session::pump_stream() {
  // Tops the reply queue up to half its limit, so a stream never holds more than that in
  // memory (stored tiles are only referenced) and other replies interleave with it.
  while (stream_ && !stream_->job_pending && queued_bytes_ < shared_.config.max_queued_bytes / 2 && !closed_) {
    Stream& s = *stream_;
    const Dataset& d = *shared_.catalog.at(s.dataset).dataset;
    const SlabGeometry& g = d.geometry();
    if (s.camera == g.camera_count()) {
      reply(s.request_id, proto::DatasetEnd{static_cast<std::uint32_t>(g.camera_count()), s.parts, s.bytes});
      stream_.reset();
      finish_request();
      return;
    }
    const auto j = static_cast<std::uint16_t>(s.camera % g.cameras_u), k = static_cast<std::uint16_t>(s.camera / g.cameras_u);
    if (!s.transcode) {
      proto::ImageData image{j, k, wire_rect(d.tile_grid().rect(s.tile)), wire_encoding(d.spec().encoding),
                             d.tile_crc(s.camera, s.tile), d.tile_bytes(s.camera, s.tile)};
      enqueue({proto::encode_prefix(s.request_id, image), {}, image.data});
      ++s.parts;
      s.bytes += image.data.size();
      loop_.stats().add(loop_.stats().image_parts);
      if (++s.tile == d.tile_grid().count()) {
        s.tile = 0;
        ++s.camera;
      }
      continue;
    }
    // JPEG sent as raw: decoding is CPU work, queued like any other.
    s.job_pending = true;
    loop_.post_work([self = shared_from_this()] {
      if (self->closed_ || !self->stream_) return;
      Stream& st = *self->stream_;
      const Dataset& ds = *self->shared_.catalog.at(st.dataset).dataset;
      const SlabGeometry& geo = ds.geometry();
      try {
        Image decoded;
        decoded.pixels = self->loop_.take_buffer();
        ds.decode_image(st.camera, decoded, self->loop_.codec());
        const auto jj = static_cast<std::uint16_t>(st.camera % geo.cameras_u);
        const auto kk = static_cast<std::uint16_t>(st.camera / geo.cameras_u);
        proto::ImageData image{jj, kk, {0, 0, static_cast<std::uint16_t>(geo.image_width), static_cast<std::uint16_t>(geo.image_height)},
                               proto::ImageEncoding::kRaw, crc32(decoded.pixels), decoded.pixels};
        std::vector<std::uint8_t> head = proto::encode_prefix(st.request_id, image);
        ++st.parts;
        st.bytes += decoded.pixels.size();
        self->enqueue({std::move(head), std::move(decoded.pixels), {}});
        self->loop_.stats().add(self->loop_.stats().image_parts);
        ++st.camera;
        st.job_pending = false;
      } catch (const std::exception& e) {
        spdlog::error("{}: dataset stream failed: {}", self->peer_, e.what());
        self->reply_error(st.request_id, proto::ErrorCode::kInternal, e.what());
        self->stream_.reset();
        self->finish_request();
      }
      self->writer_wake_.cancel();
    });
  }
}

void Session::on_render(std::uint32_t id, const proto::Render& m, bool checksum, Clock::time_point arrival) {
  const int index = find_dataset(id, m.dataset);
  if (index < 0) return;
  const Dataset& d = *shared_.catalog.at(index).dataset;
  Viewer viewer;
  viewer.eye = m.eye;
  viewer.look_at = m.look_at;
  viewer.up = m.up;
  viewer.fov_y_degrees = m.fov_y_degrees;
  viewer.width = m.width;
  viewer.height = m.height;
  try {
    validate(d.geometry(), viewer);
  } catch (const Error& e) {
    reply_error(id, proto::ErrorCode::kInvalidViewpoint, e.what());
    return;
  }
  ++in_flight_;
  loop_.post_work([self = shared_from_this(), id, index, viewer, m, checksum, arrival] {
    if (self->closed_) return;
    Loop& loop = self->loop_;
    const Dataset& ds = *self->shared_.catalog.at(index).dataset;
    try {
      const auto start = Clock::now();
      const auto scheme = static_cast<Scheme>(m.scheme);
      // A light field the cache holds whole and complete needs no footprint: the frame may read
      // any image. Until it is complete, frames take their footprints and the rest is decoded
      // between requests.
      ImageCache& cache = loop.cache();
      const bool holds_whole = cache.holds_whole(ds);
      const bool whole = holds_whole && cache.complete(index, ds);
      const Footprint footprint =
          whole ? Footprint() : compute_footprint(ds.geometry(), viewer, scheme, ds.tile_grid().tile_size());
      const auto footprint_done = Clock::now();
      const std::uint64_t hits = cache.hits(), misses = cache.misses();
      const LightFieldView view = whole ? cache.whole(index, ds) : cache.view(index, ds, footprint, loop.codec());
      if (holds_whole && !whole) loop.complete_in_background(index, ds);
      loop.stats().add(loop.stats().cache_hits, cache.hits() - hits);
      loop.stats().add(loop.stats().cache_misses, cache.misses() - misses);
      const auto cache_done = Clock::now();
      Image frame;
      frame.width = viewer.width;
      frame.height = viewer.height;
      frame.pixels = loop.take_buffer();
      frame.pixels.resize(static_cast<std::size_t>(viewer.width) * viewer.height * 3);
      render(view, viewer, {scheme, ds.spec().background, 1}, frame);
      const auto render_done = Clock::now();
      std::vector<std::uint8_t> body;
      if (m.encoding == proto::ImageEncoding::kJpeg) {
        body = loop.take_buffer();
        loop.codec().encode_into(frame.pixels.data(), frame.width, frame.height, m.jpeg_quality,
                                 m.subsampling == proto::Subsampling::k444 ? ChromaSubsampling::k444 : ChromaSubsampling::k420,
                                 body);
        loop.give_buffer(std::move(frame.pixels));
      } else {
        body = std::move(frame.pixels);
      }
      const auto encode_done = Clock::now();
      proto::Frame reply{m.width, m.height, m.encoding,
                         static_cast<std::uint32_t>(micros_between(arrival, start)),
                         static_cast<std::uint32_t>(micros_between(footprint_done, cache_done)),
                         static_cast<std::uint32_t>(micros_between(start, footprint_done) + micros_between(cache_done, render_done)),
                         static_cast<std::uint32_t>(micros_between(render_done, encode_done)),
                         checksum ? crc32(body) : 0u, body};
      std::vector<std::uint8_t> head = proto::encode_prefix(id, reply);
      loop.stats().add(loop.stats().renders);
      loop.stats().queue_us.record(reply.queued_us);
      loop.stats().render_us.record(micros_between(start, encode_done));
      if (self->shared_.access_log) {  // its arguments alone would cost allocations
        self->log_access("render {} eye ({:.6g},{:.6g},{:.6g}) {}x{} {} queued {} us served {} us {} bytes", ds.name(), m.eye.x,
                         m.eye.y, m.eye.z, m.width, m.height, to_string(scheme), reply.queued_us,
                         micros_between(start, encode_done), body.size());
      }
      self->enqueue({std::move(head), std::move(body), {}});
    } catch (const std::exception& e) {
      spdlog::error("{}: render failed: {}", self->peer_, e.what());
      self->reply_error(id, proto::ErrorCode::kInternal, e.what());
    }
    self->finish_request();
  });
}

// ---- Replies -------------------------------------------------------------------------------------

void Session::reply(std::uint32_t id, const proto::Message& message) {
  Outgoing out;
  proto::append_frame(out.head, id, message);
  enqueue(std::move(out));
}

void Session::reply_error(std::uint32_t id, proto::ErrorCode code, const std::string& what, bool fatal) {
  loop_.stats().add(loop_.stats().errors);
  spdlog::debug("{}: request {}: {}: {}{}", peer_, id, proto::to_string(code), what, fatal ? " (closing)" : "");
  log_access("error {}: {}", proto::to_string(code), what);
  reply(id, proto::ErrorReply{code, what});
  if (fatal) {
    abort_ = true;
    begin_shutdown();
  }
}

void Session::enqueue(Outgoing out) {
  if (closed_) {
    if (out.body.capacity() > 0) loop_.give_buffer(std::move(out.body));
    return;
  }
  queued_bytes_ += out.size();
  queue_.push_back(std::move(out));
  writer_wake_.cancel();
}

void Session::finish_request() {
  --in_flight_;
  if (may_read()) reader_wake_.cancel();
  writer_wake_.cancel();
}

}  // namespace lf::server
