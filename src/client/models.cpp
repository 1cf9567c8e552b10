#include "client/models.h"

#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <deque>
#include <mutex>
#include <optional>
#include <unordered_map>

#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/this_coro.hpp>
#include <boost/asio/use_awaitable.hpp>

#include "client/partitioned_tiles.h"
#include "codec/depth_tile.h"
#include "codec/jpeg.h"
#include "common/crc32.h"
#include "common/error.h"
#include "render/depth_map.h"
#include "render/footprint.h"
#include "render/light_field.h"
#include "render/render.h"

namespace lf::client {

namespace asio = boost::asio;
namespace proto = protocol;
using Clock = std::chrono::steady_clock;

namespace {

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

template <class T>
const T& expect(const Reply& r, const char* what) {
  if (const auto* e = std::get_if<proto::ErrorReply>(&r.message)) {
    throw ClientError(
        ClientError::Kind::kProtocol,
        std::string(what) + ": server error: " + proto::to_string(e->code) + ": " + e->message);
  }
  const T* m = std::get_if<T>(&r.message);
  if (m == nullptr) {
    throw ClientError(ClientError::Kind::kProtocol, std::string(what) + ": unexpected " +
                                                        proto::name_of(proto::type_of(r.message)));
  }
  return *m;
}

// Decodes one received image part into `out` (its rect's width x height x 3).
void decode_part(const proto::ImageData& part, JpegCodec& codec, std::vector<std::uint8_t>& out) {
  const std::size_t size = static_cast<std::size_t>(part.rect.width) * part.rect.height * 3;
  if (part.encoding == proto::ImageEncoding::kRaw) {
    if (part.data.size() != size)
      throw ClientError(ClientError::Kind::kProtocol, "raw image part has the wrong size");
    out.assign(part.data.begin(), part.data.end());
    return;
  }
  out.resize(size);
  try {
    codec.decode_into(part.data, out.data(), part.rect.width, part.rect.height,
                      static_cast<std::size_t>(part.rect.width) * 3);
  } catch (const Error& e) {
    throw ClientError(ClientError::Kind::kProtocol, std::string("corrupt image part: ") + e.what());
  }
}

// ---- Local
// ---------------------------------------------------------------------------------------

// A part's data against the CRC-32 sent with it; a mismatch is a kChecksum error naming the part.
void check_crc(const proto::ImageData& part) {
  const std::uint32_t computed = crc32(part.data);
  if (computed == part.crc32) return;
  char text[160];
  std::snprintf(text, sizeof text,
                "camera (%d, %d) part at (%d, %d): the data fails its CRC-32 (sent %08x, "
                "computed %08x)",
                part.camera_j, part.camera_k, part.rect.x, part.rect.y, part.crc32, computed);
  throw ClientError(ClientError::Kind::kChecksum, text);
}

// Local clients of one process that downloaded the same dataset (the same parts, by checksum)
// render from one decoded copy: every client still receives and decodes every byte (that cost
// is measured), but a thousand clients do not hold a thousand copies.
class SharedLightFields {
 public:
  static SharedLightFields& instance() {
    static SharedLightFields shared;
    return shared;
  }
  std::shared_ptr<const DecodedLightField> find(std::uint64_t key) {
    std::lock_guard lock(mutex_);
    const auto it = fields_.find(key);
    return it == fields_.end() ? nullptr : it->second;
  }
  std::shared_ptr<const DecodedLightField> offer(std::uint64_t key,
                                                 std::shared_ptr<DecodedLightField> field) {
    std::lock_guard lock(mutex_);
    return fields_.try_emplace(key, std::move(field)).first->second;
  }

 private:
  std::mutex mutex_;
  std::unordered_map<std::uint64_t, std::shared_ptr<const DecodedLightField>> fields_;
};

// The stored (compressed) bytes of the parts that local clients are downloading, held once
// however many clients download them: a part is shared when its CRC-32, size and bytes all
// match. A part lives as long as a client holds it (until its download ends).
class SharedParts {
 public:
  using Bytes = std::shared_ptr<const std::vector<std::uint8_t>>;
  static SharedParts& instance() {
    static SharedParts shared;
    return shared;
  }
  Bytes intern(std::uint32_t crc, std::span<const std::uint8_t> data) {
    const std::uint64_t key = (std::uint64_t{crc} << 32) ^ data.size();
    std::lock_guard lock(mutex_);
    std::weak_ptr<const std::vector<std::uint8_t>>& slot = parts_[key];
    if (Bytes held = slot.lock()) {
      if (std::equal(held->begin(), held->end(), data.begin(), data.end())) return held;
      return std::make_shared<const std::vector<std::uint8_t>>(data.begin(), data.end());
    }
    Bytes fresh = std::make_shared<const std::vector<std::uint8_t>>(data.begin(), data.end());
    slot = fresh;
    if (++since_purge_ > 4096) purge();
    return fresh;
  }

 private:
  void purge() {
    since_purge_ = 0;
    std::erase_if(parts_, [](const auto& entry) { return entry.second.expired(); });
  }
  std::mutex mutex_;
  std::unordered_map<std::uint64_t, std::weak_ptr<const std::vector<std::uint8_t>>> parts_;
  std::size_t since_purge_ = 0;
};

class LocalModel final : public Model {
 public:
  // `stream`: the connection's server holds every part, so the dataset comes as one stream.
  LocalModel(Connection& c, ModelOptions o, RemoteDataset d, std::unique_ptr<TileSource> tiles,
             bool stream)
      : Model(c, std::move(o), std::move(d), std::move(tiles)), stream_(stream) {}

  asio::awaitable<FrameCost> setup() override {
    FrameCost cost;
    const auto start = Clock::now();
    decode_ms_ = 0;
    const SlabGeometry& g = dataset_.geometry;
    parts_.assign(static_cast<std::size_t>(g.camera_count()) * dataset_.grid.count(), Part{});
    received_ = 0;
    if (!stream_) {
      co_await fetch_missing(cost);
      co_return finish_download(cost, start);
    }
    const std::uint32_t id =
        connection_.send(proto::GetDataset{options_.dataset, proto::WantedEncoding::kStored});
    bool interrupted = false;
    while (true) {
      check_deadline();
      std::optional<Reply> r;
      try {
        r = co_await connection_.receive(id, options_.timeout);
      } catch (const ClientError& e) {
        if (e.kind() != ClientError::Kind::kInterrupted) {
          connection_.forget(id);
          throw;
        }
        interrupted = true;  // reconnected mid-stream: the rest part by part, below
      }
      if (interrupted) break;
      cost.bytes += r->wire_bytes();
      if (std::holds_alternative<proto::DatasetEnd>(r->message)) break;
      accept(expect<proto::ImageData>(*r, "dataset stream"));
      ++cost.fetched;
    }
    connection_.forget(id);
    if (interrupted) co_await fetch_missing(cost);
    co_return finish_download(cost, start);
  }

  FrameCost finish_download(FrameCost cost, Clock::time_point start) {
    if (received_ != parts_.size()) {
      throw ClientError(ClientError::Kind::kProtocol,
                        "the dataset stream ended with " +
                            std::to_string(parts_.size() - received_) + " of its " +
                            std::to_string(parts_.size()) + " parts missing");
    }
    // From here on the client never contacts the server.
    publish();
    cost.total_ms = ms_between(start, Clock::now());
    cost.render_ms = decode_ms_;
    cost.transfer_ms = cost.total_ms - decode_ms_;
    return cost;
  }

  asio::awaitable<FrameCost> render_frame(const Viewer& viewer, Image& frame) override {
    FrameCost cost;
    const auto start = Clock::now();
    // Yield the thread first: a render needs nothing from the network, so without this a client
    // that has its light field would render frame after frame and starve the other clients of
    // its thread. The wait for the thread counts in total_ms, as a viewer would see it.
    co_await asio::post(co_await asio::this_coro::executor, asio::use_awaitable);
    const double cpu = thread_cpu_ms();
    render(view_, viewer, {options_.scheme, background(), 1}, frame);
    cost.render_ms = thread_cpu_ms() - cpu;
    cost.total_ms = ms_between(start, Clock::now());
    co_return cost;
  }

 private:
  struct Part {
    proto::ImageData image;    // data points into bytes
    SharedParts::Bytes bytes;  // null until received
  };

  void check_deadline() const {
    if (Clock::now() > options_.deadline) {
      throw ClientError(ClientError::Kind::kTimeout,
                        "the dataset download did not finish before the run's end");
    }
  }

  // The parts not yet received, one request each (a stored tile or image, the same bytes as the
  // stream's), pipelined: the download from a source that does not stream, and the rest of a
  // stream that a reconnect cut, instead of the whole download again.
  asio::awaitable<void> fetch_missing(FrameCost& cost) {
    const int per_image = dataset_.grid.count();
    constexpr std::size_t kInFlight = 32;
    std::deque<TileSource::Ticket> in_flight;
    std::size_t next = 0;
    while (true) {
      for (; next < parts_.size() && in_flight.size() < kInFlight; ++next) {
        if (parts_[next].bytes != nullptr) continue;
        const TileId tile{static_cast<int>(next / static_cast<std::size_t>(per_image)),
                          static_cast<int>(next % static_cast<std::size_t>(per_image))};
        in_flight.push_back(tiles_->request(tile));
      }
      if (in_flight.empty()) break;
      check_deadline();
      const TileSource::Ticket ticket = in_flight.front();
      in_flight.pop_front();
      StoredPart part;
      try {
        part = co_await tiles_->receive(ticket, options_.timeout);
      } catch (...) {
        for (const TileSource::Ticket t : in_flight) tiles_->forget(t);
        throw;
      }
      cost.bytes += part.wire_bytes;
      accept(part.image);
      ++cost.fetched;
    }
  }

  // Checks one received part, decodes it (its cost is this client's, though the pixels are
  // dropped: the light field is decoded once per process, see publish) and keeps its stored
  // bytes, shared with the other clients that receive the same.
  void accept(const proto::ImageData& part) {
    const SlabGeometry& g = dataset_.geometry;
    const TileGrid& grid = dataset_.grid;
    if (part.camera_j >= g.cameras_u || part.camera_k >= g.cameras_v ||
        part.rect.x + part.rect.width > g.image_width ||
        part.rect.y + part.rect.height > g.image_height) {
      throw ClientError(ClientError::Kind::kProtocol, "dataset stream part outside the dataset");
    }
    const int tile = grid.tile_at(part.rect.x, part.rect.y);
    const TileRect expected = grid.rect(tile);
    if (part.rect.x != expected.x || part.rect.y != expected.y ||
        part.rect.width != expected.width || part.rect.height != expected.height) {
      throw ClientError(ClientError::Kind::kProtocol, "dataset stream part is not a stored tile");
    }
    try {
      check_crc(part);
    } catch (const ClientError&) {
      ++checksum_errors_;
      throw;
    }
    const double d0 = thread_cpu_ms();
    thread_local std::vector<std::uint8_t> scratch;  // no suspension while it is in use
    decode_part(part, codec_, scratch);
    decode_ms_ += thread_cpu_ms() - d0;
    Part& slot = parts_[static_cast<std::size_t>(convert::camera_of(g, part)) * grid.count() +
                        static_cast<std::size_t>(tile)];
    if (slot.bytes == nullptr) ++received_;
    slot.bytes = SharedParts::instance().intern(part.crc32, part.data);
    slot.image = part;
    slot.image.data = *slot.bytes;
  }

  // Takes the process's decoded copy of this light field, decoding it from the stored parts if
  // no client has yet; then lets the stored parts go.
  void publish() {
    const SlabGeometry& g = dataset_.geometry;
    std::uint64_t key = 0x9E3779B97F4A7C15ull;
    for (const Part& p : parts_) key = (key ^ p.image.crc32) * 0x100000001B3ull;
    light_field_ = SharedLightFields::instance().find(key);
    if (light_field_ == nullptr) {
      auto decoded = std::make_shared<DecodedLightField>();
      decoded->geometry = g;
      decoded->images.assign(static_cast<std::size_t>(g.camera_count()),
                             Image(g.image_width, g.image_height));
      std::vector<std::uint8_t> pixels;
      for (const Part& p : parts_) {
        decode_part(p.image, codec_, pixels);
        Image& image = decoded->images[static_cast<std::size_t>(convert::camera_of(g, p.image))];
        const std::size_t row = static_cast<std::size_t>(p.image.rect.width) * 3;
        for (int y = 0; y < p.image.rect.height; ++y) {
          std::memcpy(image.row(p.image.rect.y + y) + 3 * p.image.rect.x, pixels.data() + y * row,
                      row);
        }
      }
      light_field_ = SharedLightFields::instance().offer(key, std::move(decoded));
    }
    parts_.clear();
    parts_.shrink_to_fit();
    view_ = light_field_->view();
  }

  Rgb8 background() const {
    const auto& b = dataset_.metadata.background;
    return {b[0], b[1], b[2]};
  }
  bool stream_;
  JpegCodec codec_;
  std::vector<Part> parts_;  // by camera, then tile: the download so far
  std::size_t received_ = 0;
  double decode_ms_ = 0;  // thread CPU time, counted per part (other clients run in between)
  std::shared_ptr<const DecodedLightField> light_field_;
  LightFieldView view_;
};

// ---- Remote
// --------------------------------------------------------------------------------------

class RemoteModel final : public Model {
 public:
  RemoteModel(Connection& c, ModelOptions o, RemoteDataset d)
      : Model(c, std::move(o), std::move(d), nullptr) {}

  asio::awaitable<FrameCost> setup() override { co_return FrameCost{}; }

  asio::awaitable<FrameCost> render_frame(const Viewer& viewer, Image& frame) override {
    FrameCost cost;
    const auto start = Clock::now();
    const proto::Render request =
        convert::render_request(options_.dataset, viewer, options_.scheme, options_.frame);
    Reply r = co_await render_once(request);
    // A non-fatal BUSY that says when to retry (the server decoding what the frame needs, e.g.
    // the depth maps) is retried then, within the frame's timeout; its wait is the frame's.
    while (const proto::ErrorReply* busy = retryable_busy(r)) {
      const auto retry_at =
          Clock::now() + std::chrono::duration_cast<Clock::duration>(
                             std::chrono::duration<double>(std::min(busy->retry_after_s, 5.0)));
      if (retry_at > start + options_.timeout) break;
      asio::steady_timer timer(co_await asio::this_coro::executor, retry_at);
      co_await timer.async_wait(asio::use_awaitable);
      r = co_await render_once(request);
    }
    const auto arrived = Clock::now();
    const auto& f = expect<proto::Frame>(r, "render");
    if (f.width != viewer.width || f.height != viewer.height) {
      throw ClientError(ClientError::Kind::kProtocol, "frame has the wrong size");
    }
    cost.bytes = r.wire_bytes();
    cost.queue_ms = f.queued_us / 1000.0;
    cost.server_ms = (f.cache_us + f.render_us + f.encode_us) / 1000.0;
    cost.transfer_ms = std::max(0.0, ms_between(start, arrived) - cost.queue_ms - cost.server_ms);
    const double cpu = thread_cpu_ms();
    if (f.encoding == proto::ImageEncoding::kJpeg) {
      try {
        codec_.decode(f.data, frame);
      } catch (const Error& e) {
        throw ClientError(ClientError::Kind::kProtocol, std::string("corrupt frame: ") + e.what());
      }
    } else {
      if (frame.width != f.width || frame.height != f.height) frame = Image(f.width, f.height);
      if (f.data.size() != frame.pixels.size())
        throw ClientError(ClientError::Kind::kProtocol, "raw frame has the wrong size");
      std::memcpy(frame.pixels.data(), f.data.data(), f.data.size());
    }
    cost.render_ms = thread_cpu_ms() - cpu;
    cost.total_ms = ms_between(start, Clock::now());
    co_return cost;
  }

 private:
  asio::awaitable<Reply> render_once(const proto::Render& request) {
    const std::uint32_t id = connection_.send(request);
    Reply r = co_await connection_.receive(id, options_.timeout);
    connection_.forget(id);
    co_return r;
  }
  static const proto::ErrorReply* retryable_busy(const Reply& r) {
    const auto* e = std::get_if<proto::ErrorReply>(&r.message);
    return e != nullptr && e->code == proto::ErrorCode::kBusy && e->retry_after_s > 0 ? e : nullptr;
  }

  JpegCodec codec_;
};

// ---- On demand
// -----------------------------------------------------------------------------------

class OnDemandModel final : public Model {
 public:
  OnDemandModel(Connection& connection, ModelOptions options, RemoteDataset dataset,
                std::unique_ptr<TileSource> tiles)
      : Model(connection, std::move(options), std::move(dataset), std::move(tiles)),
        cache_(dataset_.geometry, dataset_.grid,
               options_.cache_bytes > 0 ? options_.cache_bytes
                                        : default_cache_bytes(dataset_, options_.scheme),
               needs_depth(options_.scheme)),
        predictor_(make_predictor(options_.prefetch)) {}

  asio::awaitable<FrameCost> setup() override { co_return FrameCost{}; }

  asio::awaitable<FrameCost> render_frame(const Viewer& viewer, Image& frame) override {
    FrameCost cost;
    const auto start = Clock::now();

    // Let the connection read what arrived while the last frame was rendered (prefetched
    // tiles), then take it into the cache. CPU time is counted only between suspensions: other
    // clients on this thread run while this one waits.
    co_await asio::post(co_await asio::this_coro::executor, asio::use_awaitable);
    double cpu_mark = thread_cpu_ms();
    cost.bytes += take_arrived_prefetches();
    cache_.begin_frame();

    // The footprint's parts, split into what the cache has, what prefetch is already bringing,
    // and what must be fetched now.
    std::vector<std::pair<Part, TileSource::Ticket>> fetches;
    for (const Part part : parts_of(footprint_of(viewer))) {
      bool prefetched = false;
      if (cache_.demand(part.tile.camera, part.tile.tile, prefetched, part.layer)) {
        ++cost.cache_hits;
        cost.prefetch_hits += prefetched ? 1 : 0;
        continue;
      }
      const auto in_flight = prefetching_.find(key(part));
      if (in_flight != prefetching_.end()) {
        // Prefetched but still on its way: used, though not a cache hit.
        fetches.emplace_back(part, in_flight->second.ticket);
        prefetching_.erase(in_flight);
        cache_.count_late_prefetch();
      } else {
        fetches.emplace_back(part, request(part));
      }
    }
    cost.fetched = static_cast<int>(fetches.size());

    // Wait for all of them (pipelined on the connection).
    cost.render_ms += thread_cpu_ms() - cpu_mark;
    const auto wait_start = Clock::now();
    std::vector<StoredPart> parts;
    parts.reserve(fetches.size());
    try {
      for (const auto& [tile, ticket] : fetches) {
        parts.push_back(co_await tiles_->receive(ticket, options_.timeout));
        cost.bytes += parts.back().wire_bytes;
      }
    } catch (...) {
      for (std::size_t i = parts.size(); i < fetches.size(); ++i) tiles_->forget(fetches[i].second);
      throw;
    }
    cost.transfer_ms = ms_between(wait_start, Clock::now());
    cpu_mark = thread_cpu_ms();

    // The network is idle now: ask for what the next frames will need, then decode and render
    // while it arrives.
    prefetch(viewer);
    // Every fetched part against its CRC-32: a mismatch fails the frame (each one counted).
    std::string corrupt;
    for (const StoredPart& part : parts) {
      try {
        check_crc(part.image);
      } catch (const ClientError& e) {
        ++checksum_errors_;
        if (corrupt.empty()) corrupt = e.what();
      }
    }
    if (!corrupt.empty())
      throw ClientError(ClientError::Kind::kChecksum, "image fetch: " + corrupt);
    for (std::size_t i = 0; i < parts.size(); ++i) insert(fetches[i].first, parts[i].image, false);
    render(cache_.view(), viewer, {options_.scheme, background(), 1}, frame);
    cost.render_ms += thread_cpu_ms() - cpu_mark;
    cost.total_ms = ms_between(start, Clock::now());
    co_return cost;
  }

  void finish() override {
    take_arrived_prefetches();
    for (const auto& [k, prefetch] : prefetching_) tiles_->forget(prefetch.ticket);
    prefetching_.clear();
    cache_.finish();
  }

  const CacheCounters* cache_counters() const override { return &cache_.counters(); }

 private:
  // A part the model fetches: a tile of a camera's image, or of its disparity map.
  struct Part {
    TileId tile;
    TileLayer layer = TileLayer::kImage;
  };

  std::size_t key(Part p) const { return cache_.key(p.tile.camera, p.tile.tile, p.layer); }
  // A prefetch request in flight.
  struct Prefetch {
    Part part;
    TileSource::Ticket ticket;
  };

  // The tiles a view reads. Throws lf::Error for a viewer the renderer refuses.
  Footprint footprint_of(const Viewer& viewer) const {
    const SlabGeometry& g = dataset_.geometry;
    const int tile_size = dataset_.grid.tile_size();
    if (!needs_depth(options_.scheme))
      return compute_footprint(g, viewer, options_.scheme, tile_size);
    Footprint footprint;
    compute_depth_footprint(g, viewer, depth_range(dataset_), tile_size, footprint);
    return footprint;
  }
  // A footprint's parts: each tile's image, and for the depth-corrected scheme its disparity map.
  std::vector<Part> parts_of(const Footprint& footprint) const {
    std::vector<Part> parts;
    for (const TileId tile : footprint.tiles()) {
      parts.push_back({tile, TileLayer::kImage});
      if (needs_depth(options_.scheme)) parts.push_back({tile, TileLayer::kDisparity});
    }
    return parts;
  }

  TileSource::Ticket request(Part part) {
    return part.layer == TileLayer::kImage ? tiles_->request(part.tile)
                                           : tiles_->request_depth(part.tile);
  }

  // Decodes a received part (its CRC-32 checked) into the cache.
  void insert(Part part, const proto::ImageData& image, bool prefetched) {
    if (part.layer == TileLayer::kImage) {
      std::vector<std::uint8_t> pixels;
      decode_part(image, codec_, pixels);
      cache_.insert(part.tile.camera, part.tile.tile, std::move(pixels), prefetched);
      return;
    }
    std::vector<float> values(static_cast<std::size_t>(image.rect.width) * image.rect.height);
    try {
      if (image.encoding != proto::ImageEncoding::kDepthDeflate)
        throw Error("it is not in the depth encoding");
      decode_depth_tile(image.data, image.rect.width, image.rect.height, values.data(),
                        image.rect.width);
      disparities_from_depths(dataset_.geometry, values);
    } catch (const Error& e) {
      throw ClientError(ClientError::Kind::kProtocol,
                        std::string("corrupt depth part: ") + e.what());
    }
    cache_.insert_disparities(part.tile.camera, part.tile.tile, std::move(values), prefetched);
  }

  // Requests the footprints of the predicted next viewpoints, up to the in-flight limit.
  void prefetch(const Viewer& viewer) {
    if (!predictor_) return;
    predictor_->observe(viewer.eye);
    const SlabGeometry& g = dataset_.geometry;
    const double fov_ratio = viewer.fov_y_degrees / fitting_fov_degrees(g, viewer.eye);
    for (const Vec3 eye : predictor_->predict(options_.prefetch_horizon)) {
      Viewer next = viewer;
      next.eye = eye;
      if (!is_finite(eye) || eye.z <= -g.focal_distance) continue;
      next.fov_y_degrees = std::clamp(fitting_fov_degrees(g, eye) * fov_ratio, 1e-3, 179.0);
      Footprint footprint;
      try {
        footprint = footprint_of(next);
      } catch (const Error&) {
        continue;  // an extrapolation the renderer cannot use
      }
      for (const Part part : parts_of(footprint)) {
        if (static_cast<int>(prefetching_.size()) >= options_.prefetch_limit) return;
        if (cache_.contains(part.tile.camera, part.tile.tile, part.layer) ||
            prefetching_.count(key(part)) != 0) {
          continue;
        }
        prefetching_.emplace(key(part), Prefetch{part, request(part)});
      }
    }
  }

  // Takes the prefetch replies that have arrived into the cache; returns their bytes.
  std::uint64_t take_arrived_prefetches() {
    std::uint64_t bytes = 0;
    for (auto it = prefetching_.begin(); it != prefetching_.end();) {
      if (!tiles_->arrived(it->second.ticket)) {
        ++it;
        continue;
      }
      const Prefetch prefetch = it->second;
      it = prefetching_.erase(it);
      StoredPart stored;
      try {
        stored = tiles_->take(prefetch.ticket);
      } catch (const ClientError&) {
        continue;  // an error for a speculative request is not the frame's problem
      }
      bytes += stored.wire_bytes;
      if (crc32(stored.image.data) != stored.image.crc32) {
        ++checksum_errors_;  // dropped: demanded later, it is fetched again
        continue;
      }
      insert(prefetch.part, stored.image, true);
    }
    return bytes;
  }

  Rgb8 background() const {
    const auto& b = dataset_.metadata.background;
    return {b[0], b[1], b[2]};
  }

  TileCache cache_;
  std::unique_ptr<Predictor> predictor_;
  std::unordered_map<std::size_t, Prefetch> prefetching_;  // by part key
  JpegCodec codec_;
};

}  // namespace

Mode parse_mode(const std::string& text) {
  if (text == "local") return Mode::kLocal;
  if (text == "remote") return Mode::kRemote;
  if (text == "ondemand" || text == "on-demand") return Mode::kOnDemand;
  throw Error("unknown mode '" + text + "' (local, remote, ondemand)");
}

std::string to_string(Mode mode) {
  switch (mode) {
    case Mode::kLocal:
      return "local";
    case Mode::kRemote:
      return "remote";
    case Mode::kOnDemand:
      return "ondemand";
  }
  return "?";
}

RemoteDataset describe(const proto::Metadata& m) {
  RemoteDataset d;
  d.metadata = m;
  d.geometry = convert::geometry_of(m);
  try {
    validate(d.geometry);
  } catch (const Error& e) {
    throw ClientError(ClientError::Kind::kProtocol,
                      std::string("server sent an unusable geometry: ") + e.what());
  }
  d.grid = convert::tile_grid_of(m);
  return d;
}

double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

DisparityRange depth_range(const RemoteDataset& dataset) {
  const proto::Metadata& m = dataset.metadata;
  if (m.depth_maps == 0) {
    throw Error("dataset " + m.dataset +
                " has no depth maps, which the depth-corrected scheme needs (lfgen depth "
                "DATASET estimates them from its images)");
  }
  return {m.depth_disparity_low, m.depth_disparity_high};
}

std::size_t default_cache_bytes(const RemoteDataset& dataset, Scheme scheme) {
  const SlabGeometry& g = dataset.geometry;
  const Viewer viewer =
      default_viewer(g, eye_from_thesis_viewpoint(g, 0, 0, 4), g.image_width, g.image_height);
  Footprint footprint;
  std::size_t bytes_per_pixel = 3;
  if (needs_depth(scheme)) {
    compute_depth_footprint(g, viewer, depth_range(dataset), dataset.grid.tile_size(), footprint);
    bytes_per_pixel += sizeof(float);
  } else {
    compute_footprint(g, viewer, scheme, dataset.grid.tile_size(), footprint);
  }
  std::size_t bytes = 0;
  for (const TileId t : footprint.tiles()) {
    const TileRect r = dataset.grid.rect(t.tile);
    bytes += static_cast<std::size_t>(r.width) * r.height * bytes_per_pixel;
  }
  return std::max<std::size_t>(3 * bytes, 4u << 20);
}

asio::awaitable<std::unique_ptr<Model>> make_model(Mode mode, Connection& connection,
                                                   ModelOptions options) {
  const std::uint32_t id = connection.send(proto::GetMetadata{options.dataset});
  Reply r = co_await connection.receive(id, options.timeout);
  connection.forget(id);
  RemoteDataset dataset = describe(expect<proto::Metadata>(r, "metadata"));
  if (mode == Mode::kRemote)
    co_return std::make_unique<RemoteModel>(connection, std::move(options), std::move(dataset));
  std::unique_ptr<TileSource> tiles;
  bool stream = false;
  if (options.tiles) {
    tiles = co_await options.tiles(connection, dataset);
  } else {
    tiles = co_await PartitionedTileSource::open(connection, options.dataset, dataset.geometry,
                                                 dataset.grid);
    if (tiles == nullptr) {  // the connection's server holds every camera
      tiles = std::make_unique<ConnectionTileSource>(connection, options.dataset, dataset.geometry,
                                                     dataset.grid);
      stream = true;
    }
  }
  switch (mode) {
    case Mode::kLocal:
      co_return std::make_unique<LocalModel>(connection, std::move(options), std::move(dataset),
                                             std::move(tiles), stream);
    case Mode::kOnDemand:
      co_return std::make_unique<OnDemandModel>(connection, std::move(options), std::move(dataset),
                                                std::move(tiles));
    case Mode::kRemote:
      break;
  }
  throw Error("unknown mode");
}

}  // namespace lf::client
