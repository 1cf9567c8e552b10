#include "client/models.h"

#include <time.h>

#include <algorithm>
#include <cstring>
#include <mutex>
#include <unordered_map>

#include <boost/asio/post.hpp>
#include <boost/asio/this_coro.hpp>
#include <boost/asio/use_awaitable.hpp>

#include "codec/jpeg.h"
#include "common/crc32.h"
#include "common/error.h"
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

class LocalModel final : public Model {
 public:
  LocalModel(Connection& c, ModelOptions o, RemoteDataset d)
      : Model(c, std::move(o), std::move(d)) {}

  asio::awaitable<FrameCost> setup() override {
    FrameCost cost;
    const auto start = Clock::now();
    double decode_ms = 0;  // thread CPU time, counted per part (other clients run in between)
    const SlabGeometry& g = dataset_.geometry;
    const std::uint32_t id =
        connection_.send(proto::GetDataset{options_.dataset, proto::WantedEncoding::kStored});
    // Decode as parts arrive, into this client's own rasters until it knows whether another
    // client already holds the same light field.
    auto mine = std::make_shared<DecodedLightField>();
    mine->geometry = g;
    mine->images.assign(static_cast<std::size_t>(g.camera_count()),
                        Image(g.image_width, g.image_height));
    std::vector<std::uint8_t> part_pixels;
    std::uint64_t key = 0x9E3779B97F4A7C15ull;
    int parts = 0;
    while (true) {
      if (Clock::now() > options_.deadline) {
        connection_.forget(id);
        throw ClientError(ClientError::Kind::kTimeout,
                          "the dataset download did not finish before the run's end");
      }
      Reply r = co_await connection_.receive(id, options_.timeout);
      cost.bytes += r.wire_bytes();
      if (std::holds_alternative<proto::DatasetEnd>(r.message)) break;
      const auto& part = expect<proto::ImageData>(r, "dataset stream");
      if (part.camera_j >= g.cameras_u || part.camera_k >= g.cameras_v ||
          part.rect.x + part.rect.width > g.image_width ||
          part.rect.y + part.rect.height > g.image_height) {
        throw ClientError(ClientError::Kind::kProtocol, "dataset stream part outside the dataset");
      }
      if (crc32(part.data) != part.crc32)
        throw ClientError(ClientError::Kind::kProtocol, "dataset stream part fails its checksum");
      key = (key ^ part.crc32) * 0x100000001B3ull;
      const double d0 = thread_cpu_ms();
      decode_part(part, codec_, part_pixels);
      Image& image = mine->images[static_cast<std::size_t>(convert::camera_of(g, part))];
      const std::size_t row = static_cast<std::size_t>(part.rect.width) * 3;
      for (int y = 0; y < part.rect.height; ++y) {
        std::memcpy(image.row(part.rect.y + y) + 3 * part.rect.x, part_pixels.data() + y * row,
                    row);
      }
      decode_ms += thread_cpu_ms() - d0;
      ++parts;
    }
    connection_.forget(id);
    // From here on the client never contacts the server.
    light_field_ = SharedLightFields::instance().offer(key, std::move(mine));
    view_ = light_field_->view();
    cost.total_ms = ms_between(start, Clock::now());
    cost.render_ms = decode_ms;
    cost.transfer_ms = cost.total_ms - decode_ms;
    cost.fetched = parts;
    co_return cost;
  }

  asio::awaitable<FrameCost> render_frame(const Viewer& viewer, Image& frame) override {
    FrameCost cost;
    const auto start = Clock::now();
    const double cpu = thread_cpu_ms();
    render(view_, viewer, {options_.scheme, background(), 1}, frame);
    cost.render_ms = thread_cpu_ms() - cpu;
    cost.total_ms = ms_between(start, Clock::now());
    co_return cost;
  }

 private:
  Rgb8 background() const {
    const auto& b = dataset_.metadata.background;
    return {b[0], b[1], b[2]};
  }
  JpegCodec codec_;
  std::shared_ptr<const DecodedLightField> light_field_;
  LightFieldView view_;
};

// ---- Remote
// --------------------------------------------------------------------------------------

class RemoteModel final : public Model {
 public:
  RemoteModel(Connection& c, ModelOptions o, RemoteDataset d)
      : Model(c, std::move(o), std::move(d)) {}

  asio::awaitable<FrameCost> setup() override { co_return FrameCost{}; }

  asio::awaitable<FrameCost> render_frame(const Viewer& viewer, Image& frame) override {
    FrameCost cost;
    const auto start = Clock::now();
    const std::uint32_t id = connection_.send(
        convert::render_request(options_.dataset, viewer, options_.scheme, options_.frame));
    Reply r = co_await connection_.receive(id, options_.timeout);
    connection_.forget(id);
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
  JpegCodec codec_;
};

// ---- On demand
// -----------------------------------------------------------------------------------

class OnDemandModel final : public Model {
 public:
  OnDemandModel(Connection& connection, ModelOptions options, RemoteDataset dataset)
      : Model(connection, std::move(options), std::move(dataset)),
        cache_(dataset_.geometry, dataset_.grid,
               options_.cache_bytes > 0 ? options_.cache_bytes
                                        : default_cache_bytes(dataset_, options_.scheme)),
        predictor_(make_predictor(options_.prefetch)) {}

  asio::awaitable<FrameCost> setup() override { co_return FrameCost{}; }

  asio::awaitable<FrameCost> render_frame(const Viewer& viewer, Image& frame) override {
    FrameCost cost;
    const auto start = Clock::now();
    const SlabGeometry& g = dataset_.geometry;
    const TileGrid& grid = dataset_.grid;

    // Let the connection read what arrived while the last frame was rendered (prefetched
    // tiles), then take it into the cache. CPU time is counted only between suspensions: other
    // clients on this thread run while this one waits.
    co_await asio::post(co_await asio::this_coro::executor, asio::use_awaitable);
    double cpu_mark = thread_cpu_ms();
    cost.bytes += take_arrived_prefetches();
    cache_.begin_frame();

    // The footprint, split into what the cache has, what prefetch is already bringing, and
    // what must be fetched now.
    const Footprint footprint = compute_footprint(g, viewer, options_.scheme, grid.tile_size());
    std::vector<std::pair<TileId, std::uint32_t>> fetches;
    for (const TileId tile : footprint.tiles()) {
      bool prefetched = false;
      if (cache_.demand(tile.camera, tile.tile, prefetched)) {
        ++cost.cache_hits;
        cost.prefetch_hits += prefetched ? 1 : 0;
        continue;
      }
      const auto in_flight = prefetching_.find(key(tile));
      if (in_flight != prefetching_.end()) {
        // Prefetched but still on its way: used, though not a cache hit.
        fetches.emplace_back(tile, in_flight->second);
        prefetching_.erase(in_flight);
        cache_.count_late_prefetch();
      } else {
        fetches.emplace_back(tile, request(tile));
      }
    }
    cost.fetched = static_cast<int>(fetches.size());

    // Wait for all of them (pipelined on the connection).
    cost.render_ms += thread_cpu_ms() - cpu_mark;
    const auto wait_start = Clock::now();
    std::vector<Reply> replies;
    replies.reserve(fetches.size());
    for (const auto& [tile, id] : fetches) {
      replies.push_back(co_await connection_.receive(id, options_.timeout));
      connection_.forget(id);
      cost.bytes += replies.back().wire_bytes();
    }
    cost.transfer_ms = ms_between(wait_start, Clock::now());
    cpu_mark = thread_cpu_ms();

    // The network is idle now: ask for what the next frames will need, then decode and render
    // while it arrives.
    prefetch(viewer);
    for (std::size_t i = 0; i < replies.size(); ++i) {
      const auto& part = expect<proto::ImageData>(replies[i], "image fetch");
      std::vector<std::uint8_t> pixels;
      decode_part(part, codec_, pixels);
      cache_.insert(fetches[i].first.camera, fetches[i].first.tile, std::move(pixels), false);
    }
    render(cache_.view(), viewer, {options_.scheme, background(), 1}, frame);
    cost.render_ms += thread_cpu_ms() - cpu_mark;
    cost.total_ms = ms_between(start, Clock::now());
    co_return cost;
  }

  void finish() override {
    take_arrived_prefetches();
    for (const auto& [k, id] : prefetching_) connection_.forget(id);
    prefetching_.clear();
    cache_.finish();
  }

  const CacheCounters* cache_counters() const override { return &cache_.counters(); }

 private:
  std::size_t key(TileId t) const {
    return static_cast<std::size_t>(t.camera) * dataset_.grid.count() + t.tile;
  }

  std::uint32_t request(TileId tile) {
    return connection_.send(
        convert::tile_request(options_.dataset, dataset_.geometry, dataset_.grid, tile));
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
        footprint = compute_footprint(g, next, options_.scheme, dataset_.grid.tile_size());
      } catch (const Error&) {
        continue;  // an extrapolation the renderer cannot use
      }
      for (const TileId tile : footprint.tiles()) {
        if (static_cast<int>(prefetching_.size()) >= options_.prefetch_limit) return;
        if (cache_.contains(tile.camera, tile.tile) || prefetching_.count(key(tile)) != 0) continue;
        prefetching_.emplace(key(tile), request(tile));
      }
    }
  }

  // Takes the prefetch replies that have arrived into the cache; returns their bytes.
  std::uint64_t take_arrived_prefetches() {
    std::uint64_t bytes = 0;
    for (auto it = prefetching_.begin(); it != prefetching_.end();) {
      if (!connection_.has_reply(it->second)) {
        ++it;
        continue;
      }
      const std::size_t k = it->first;
      const std::uint32_t id = it->second;
      it = prefetching_.erase(it);
      // has_reply guarantees the reply is there: receive() returns it without waiting.
      Reply r = take_now(id);
      bytes += r.wire_bytes();
      const auto* part = std::get_if<proto::ImageData>(&r.message);
      if (part == nullptr)
        continue;  // an error for a speculative request is not the frame's problem
      std::vector<std::uint8_t> pixels;
      decode_part(*part, codec_, pixels);
      const int per_image = dataset_.grid.count();
      cache_.insert(static_cast<int>(k / static_cast<std::size_t>(per_image)),
                    static_cast<int>(k % static_cast<std::size_t>(per_image)), std::move(pixels),
                    true);
    }
    return bytes;
  }

  Reply take_now(std::uint32_t id);

  Rgb8 background() const {
    const auto& b = dataset_.metadata.background;
    return {b[0], b[1], b[2]};
  }

  TileCache cache_;
  std::unique_ptr<Predictor> predictor_;
  std::unordered_map<std::size_t, std::uint32_t> prefetching_;  // tile key -> request id
  JpegCodec codec_;
};

}  // namespace

Reply OnDemandModel::take_now(std::uint32_t id) {
  Reply r = connection_.take(id);
  connection_.forget(id);
  return r;
}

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

std::size_t default_cache_bytes(const RemoteDataset& dataset, Scheme scheme) {
  const SlabGeometry& g = dataset.geometry;
  const Viewer viewer =
      default_viewer(g, eye_from_thesis_viewpoint(g, 0, 0, 4), g.image_width, g.image_height);
  const Footprint footprint = compute_footprint(g, viewer, scheme, dataset.grid.tile_size());
  std::size_t bytes = 0;
  for (const TileId t : footprint.tiles()) {
    const TileRect r = dataset.grid.rect(t.tile);
    bytes += static_cast<std::size_t>(r.width) * r.height * 3;
  }
  return std::max<std::size_t>(3 * bytes, 4u << 20);
}

asio::awaitable<std::unique_ptr<Model>> make_model(Mode mode, Connection& connection,
                                                   ModelOptions options) {
  const std::uint32_t id = connection.send(proto::GetMetadata{options.dataset});
  Reply r = co_await connection.receive(id, options.timeout);
  connection.forget(id);
  RemoteDataset dataset = describe(expect<proto::Metadata>(r, "metadata"));
  switch (mode) {
    case Mode::kLocal:
      co_return std::make_unique<LocalModel>(connection, std::move(options), std::move(dataset));
    case Mode::kRemote:
      co_return std::make_unique<RemoteModel>(connection, std::move(options), std::move(dataset));
    case Mode::kOnDemand:
      co_return std::make_unique<OnDemandModel>(connection, std::move(options), std::move(dataset));
  }
  throw Error("unknown mode");
}

}  // namespace lf::client
