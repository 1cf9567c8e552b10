#include "run.h"

#include <unistd.h>

#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/redirect_error.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <random>
#include <thread>

#include "client/http_tiles.h"
#include "codec/image_file.h"
#include "common/error.h"
#include "common/parallel.h"

namespace lf::loadgen {

namespace asio = boost::asio;
namespace proto = protocol;
using client::ClientError;
using client::Connection;
using Clock = std::chrono::steady_clock;

Probe probe(const RunConfig& cfg) {
  asio::io_context io;
  Probe out;
  std::exception_ptr failure;
  asio::co_spawn(
      io,
      [&]() -> asio::awaitable<void> {
        auto c = std::make_shared<Connection>(io);
        c->use_tls(cfg.tls);
        co_await c->open(cfg.servers, "lfloadgen-probe", cfg.token, cfg.connect_timeout,
                         client::ReconnectPolicy{});
        std::uint32_t id = c->send(proto::ListDatasets{});
        client::Reply r = co_await c->receive(id, cfg.model.timeout);
        if (const auto* list = std::get_if<proto::DatasetList>(&r.message))
          out.datasets = list->datasets;
        c->forget(id);
        id = c->send(proto::GetStats{});
        r = co_await c->receive(id, cfg.model.timeout);
        if (const auto* s = std::get_if<proto::Stats>(&r.message)) out.stats = *s;
        c->close();
      },
      [&](std::exception_ptr e) { failure = e; });
  io.run();
  if (failure) {
    try {
      std::rethrow_exception(failure);
    } catch (const std::exception& e) {
      throw Error(std::string("cannot reach the server: ") + e.what());
    }
  }
  return out;
}

namespace {

// A client's tile source over HTTP (RunConfig::http_tiles).
asio::awaitable<std::unique_ptr<client::TileSource>> open_http_tiles(
    const RunConfig& cfg, std::string dataset, client::Connection& connection,
    const client::RemoteDataset& remote) {
  client::HttpTileOptions o;
  o.servers = cfg.http_tiles;
  o.dataset = std::move(dataset);
  o.token = cfg.token;
  o.pipeline = cfg.http_pipeline;
  o.reconnect = cfg.reconnect;
  o.timeout = cfg.connect_timeout;
  co_return co_await client::HttpTileSource::open(connection.io(), std::move(o), remote.geometry,
                                                  remote.grid, remote.metadata.encoding);
}

struct Shared {
  Shared(const RunConfig& c, client::Mode m, client::ModelOptions o)
      : config(c), mode(m), options(std::move(o)) {}

  const RunConfig& config;
  client::Mode mode;
  client::ModelOptions options;
  Clock::time_point start = Clock::now();
  Clock::time_point stop_starting =
      Clock::time_point::max();  // no frame starts after this (duration bound)
  std::atomic<int> frames_done{0};
  std::atomic<int> frame_errors{0};
  std::atomic<int> timeouts{0};
  std::atomic<int> connected{0};
  std::atomic<int> connect_failures{0};
  std::atomic<int> clients_running{0};
  std::atomic<int> clients_failed{0};
  std::atomic<int> reconnects{0};
  std::atomic<std::uint64_t> checksum_errors{0};
  std::mutex cache_mutex;
  client::CacheCounters cache;
  int frames_per_client = 0;
};

void add(client::CacheCounters& into, const client::CacheCounters& c) {
  into.hits += c.hits;
  into.misses += c.misses;
  into.prefetched += c.prefetched;
  into.prefetch_used += c.prefetch_used;
  into.prefetch_wasted += c.prefetch_wasted;
}

class SimulatedClient : public std::enable_shared_from_this<SimulatedClient> {
 public:
  SimulatedClient(asio::io_context& io, Shared& shared, int index,
                  std::vector<FrameRecord>& records, std::vector<ClientSpan>& spans)
      : io_(io), shared_(shared), index_(index), records_(records), spans_(spans), wake_(io) {}

  asio::awaitable<void> run() {
    ++shared_.clients_running;
    started_ = Clock::now();
    try {
      co_await session();
    } catch (const std::exception& e) {
      // Anything unexpected ends this client only, and is reported.
      record_error(-2, {}, started_, e.what());
      ++shared_.frame_errors;
      failed_ = true;
    }
    if (connection_) connection_->close();  // its coroutines end, and with them the loop's work
    if (model_) model_->close();
    if (model_) shared_.checksum_errors += model_->checksum_errors();
    if (model_)
      shared_.reconnects += model_->reconnects();
    else if (connection_)
      shared_.reconnects += connection_->reconnects();
    if (failed_) ++shared_.clients_failed;
    --shared_.clients_running;
  }

 private:
  asio::awaitable<void> session() {
    const RunConfig& cfg = shared_.config;
    connection_ = std::make_shared<Connection>(io_);
    connection_->use_tls(cfg.tls);
    try {
      co_await connection_->open(cfg.servers, "lfloadgen-" + std::to_string(index_), cfg.token,
                                 cfg.connect_timeout, cfg.reconnect);
    } catch (const ClientError& e) {
      ++shared_.connect_failures;
      record_error(-2, {}, started_, e.what());
      failed_ = true;
      co_return;
    }
    ++shared_.connected;
    model_ = co_await client::make_model(shared_.mode, *connection_, shared_.options);
    const SlabGeometry& g = model_->dataset().geometry;
    width_ = cfg.width > 0 ? cfg.width : g.image_width;
    height_ = cfg.height > 0 ? cfg.height : g.image_height;
    try {
      const double recommended = model_->dataset().metadata.recommended_focal_depth;
      focal_disparity_ = focal_disparity_of(
          cfg.focus, g, recommended != 0 ? std::optional(recommended) : std::nullopt);
    } catch (const Error& e) {
      record_error(-2, {}, started_, e.what());
      failed_ = true;
      co_return;
    }

    if (shared_.mode == client::Mode::kLocal) {
      const auto t0 = Clock::now();
      FrameRecord r = base(-1, {}, ms_since(shared_.start, t0));
      const int reconnects = model_->reconnects();
      try {
        r.cost = co_await model_->setup();
        r.reconnects = model_->reconnects() - reconnects;
      } catch (const ClientError& e) {
        r.ok = false;
        r.error = e.what();
        r.cost.total_ms = ms_since(t0, Clock::now());  // until the failure
        r.reconnects = model_->reconnects() - reconnects;
        ++shared_.frame_errors;
        if (e.kind() == ClientError::Kind::kTimeout) ++shared_.timeouts;
        records_.push_back(r);
        failed_ = true;
        co_return;
      }
      records_.push_back(r);
    }
    const int n = static_cast<int>(cfg.path.points.size());
    const int offset =
        static_cast<int>(static_cast<long long>(index_) * n / std::max(1, cfg.clients)) % n;
    ClientSpan span;
    span.client = index_;
    if (cfg.loop == Loop::kClosed) {
      span.begin_ms = ms_since(shared_.start, Clock::now());
      for (int k = 0; k < shared_.frames_per_client && Clock::now() < shared_.stop_starting; ++k) {
        if (!co_await frame(k, cfg.path.points[static_cast<std::size_t>((offset + k) % n)],
                            Clock::now())) {
          failed_ = true;
          break;
        }
      }
      span.end_ms = ms_since(shared_.start, Clock::now());
    } else {
      span.begin_ms = 0;  // frames are due from the run's start
      co_await open_loop(offset, n);
      auto end = Clock::now();
      if (!failed_ && shared_.stop_starting != Clock::time_point::max())
        end = std::max(end, shared_.stop_starting);  // in the run until its window closed
      span.end_ms = ms_since(shared_.start, end);
    }
    span.frames = frames_ok_;
    spans_.push_back(span);
    model_->finish();
    if (const client::CacheCounters* c = model_->cache_counters()) {
      std::lock_guard lock(shared_.cache_mutex);
      add(shared_.cache, *c);
    }
    connection_->close();
  }

  // Frames due at Poisson arrival times, independent of when earlier frames finish; latency
  // counts from the due time, so a slow client or server shows as latency instead of being
  // hidden by sending less (no coordinated omission). Remote frames overlap on the connection;
  // local and on-demand frames render one after another, as one viewer would.
  asio::awaitable<void> open_loop(int offset, int n) {
    const RunConfig& cfg = shared_.config;
    std::mt19937_64 rng(cfg.seed * 1000003 + static_cast<std::uint64_t>(index_));
    std::exponential_distribution<double> gap(cfg.rate);
    auto due = shared_.start;
    boost::system::error_code ec;
    for (int k = 0; k < shared_.frames_per_client; ++k) {
      due += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(gap(rng)));
      if (due >= shared_.stop_starting) break;
      asio::steady_timer timer(io_);
      timer.expires_at(due);
      co_await timer.async_wait(asio::redirect_error(asio::use_awaitable, ec));
      const client::PathPoint& point = cfg.path.points[static_cast<std::size_t>((offset + k) % n)];
      if (shared_.mode == client::Mode::kRemote) {
        ++outstanding_;
        asio::co_spawn(
            io_,
            [self = shared_from_this(), k, point, due]() -> asio::awaitable<void> {
              if (!co_await self->frame(k, point, due)) self->failed_ = true;
              if (--self->outstanding_ == 0) self->wake_.cancel();
            },
            asio::detached);
      } else if (!co_await frame(k, point, due)) {
        failed_ = true;
        break;
      }
    }
    while (outstanding_ > 0) {
      wake_.expires_at(Clock::time_point::max());
      co_await wake_.async_wait(asio::redirect_error(asio::use_awaitable, ec));
    }
  }

  // One frame; false if the connection is gone.
  asio::awaitable<bool> frame(int k, const client::PathPoint& point, Clock::time_point due) {
    const SlabGeometry& g = model_->dataset().geometry;
    Viewer viewer = client::viewer_at(g, point, width_, height_);
    viewer.focal_disparity = focal_disparity_;
    FrameRecord r = base(k, point.view, ms_since(shared_.start, due));
    Image image;
    const int reconnects = model_->reconnects();
    try {
      r.cost = co_await model_->render_frame(viewer, image);
      r.cost.total_ms = ms_since(due, Clock::now());  // from the due time
      r.reconnects = model_->reconnects() - reconnects;
    } catch (const ClientError& e) {
      r.ok = false;
      r.error = e.what();
      r.cost.total_ms = ms_since(due, Clock::now());  // until the failure
      r.reconnects = model_->reconnects() - reconnects;
      ++shared_.frame_errors;
      if (e.kind() == ClientError::Kind::kTimeout) ++shared_.timeouts;
      records_.push_back(r);
      co_return e.kind() != ClientError::Kind::kClosed && connection_->is_open();
    }
    records_.push_back(r);
    ++shared_.frames_done;
    ++frames_ok_;
    const RunConfig& cfg = shared_.config;
    if (index_ == 0 && k < cfg.save_frames && !cfg.frames_dir.empty()) {
      write_image_file(cfg.frames_dir / (client::to_string(shared_.mode) + "_client0_frame" +
                                         std::to_string(k) + ".png"),
                       image);
    }
    co_return true;
  }

  FrameRecord base(int k, Vec3 view, double start_ms) const {
    FrameRecord r;
    r.client = index_;
    r.frame = k;
    r.mode = shared_.mode;
    r.view = view;
    r.start_ms = start_ms;
    return r;
  }

  // A failed row: started at `t`, failed now.
  void record_error(int k, Vec3 view, Clock::time_point t, const std::string& what) {
    FrameRecord r = base(k, view, ms_since(shared_.start, t));
    r.ok = false;
    r.error = what;
    r.cost.total_ms = ms_since(t, Clock::now());
    records_.push_back(r);
  }

  asio::io_context& io_;
  Shared& shared_;
  int index_;
  std::vector<FrameRecord>& records_;
  std::vector<ClientSpan>& spans_;
  asio::steady_timer wake_;
  Clock::time_point started_;
  bool failed_ = false;  // stopped early on an error
  int frames_ok_ = 0;
  int outstanding_ = 0;
  std::shared_ptr<Connection> connection_;
  std::unique_ptr<client::Model> model_;
  int width_ = 0, height_ = 0;
  double focal_disparity_ = 0;
};

}  // namespace

void run_loops(std::vector<std::unique_ptr<asio::io_context>>& loops, bool progress,
               const std::function<std::string()>& progress_line) {
  std::atomic<bool> running{true};
  std::jthread reporter;
  if (progress) {
    reporter = std::jthread([&] {
      const bool tty = ::isatty(STDERR_FILENO) != 0;
      auto next = Clock::now();
      while (running) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        if (Clock::now() < next) continue;
        next = Clock::now() + (tty ? std::chrono::milliseconds(250) : std::chrono::seconds(5));
        std::fprintf(stderr, "%s%s%s", tty ? "\r" : "", progress_line().c_str(),
                     tty ? "\033[K" : "\n");
        std::fflush(stderr);
      }
      if (tty) std::fprintf(stderr, "\r\033[K");
    });
  }
  {
    std::vector<std::jthread> workers;
    for (std::size_t t = 1; t < loops.size(); ++t)
      workers.emplace_back([&loops, t] { loops[t]->run(); });
    loops[0]->run();
  }
  running = false;
}

RunResult run_mode(const RunConfig& cfg, client::Mode mode) {
  if (cfg.path.points.empty()) throw Error("the navigation path is empty");
  const Probe before = probe(cfg);
  RunResult result;
  result.mode = mode;
  result.clients_requested = cfg.clients;
  result.scheme = cfg.model.scheme;
  client::ModelOptions options = cfg.model;
  if (options.dataset.empty()) {
    if (before.datasets.empty()) throw Error("the server serves no dataset");
    options.dataset = before.datasets.front().name;
  }
  result.dataset = options.dataset;
  if (!cfg.http_tiles.empty()) {
    options.tiles = [&cfg, dataset = options.dataset](client::Connection& c,
                                                      const client::RemoteDataset& remote) {
      return open_http_tiles(cfg, dataset, c, remote);
    };
  }
  for (const proto::DatasetSummary& d : before.datasets) {
    if (d.name != options.dataset) continue;
    result.width = cfg.width > 0 ? cfg.width : d.image_width;
    result.height = cfg.height > 0 ? cfg.height : d.image_height;
    if (cfg.cache_images > 0)
      options.cache_bytes =
          static_cast<std::size_t>(cfg.cache_images) * d.image_width * d.image_height * 3;
  }
  result.have_server_stats = true;
  result.server_before = before.stats;

  const int threads = cfg.threads > 0 ? cfg.threads : hardware_threads();
  Shared shared(cfg, mode, options);
  shared.frames_per_client = cfg.frames > 0 ? cfg.frames : static_cast<int>(cfg.path.points.size());
  std::vector<std::unique_ptr<asio::io_context>> loops;
  std::vector<std::vector<FrameRecord>> records(static_cast<std::size_t>(threads));
  std::vector<std::vector<ClientSpan>> spans(static_cast<std::size_t>(threads));
  for (int t = 0; t < threads; ++t) loops.push_back(std::make_unique<asio::io_context>(1));

  shared.start = Clock::now();
  if (cfg.duration_s > 0) {
    shared.stop_starting = shared.start + std::chrono::duration_cast<Clock::duration>(
                                              std::chrono::duration<double>(cfg.duration_s));
    shared.options.deadline = shared.stop_starting;
  }
  for (int c = 0; c < cfg.clients; ++c) {
    const auto t = static_cast<std::size_t>(c % threads);
    auto client = std::make_shared<SimulatedClient>(*loops[t], shared, c, records[t], spans[t]);
    asio::co_spawn(
        *loops[t], [client]() { return client->run(); }, asio::detached);
  }

  const int total = cfg.clients * shared.frames_per_client;
  run_loops(loops, cfg.progress, [&] {
    const double s = std::chrono::duration<double>(Clock::now() - shared.start).count();
    char line[256];
    std::snprintf(line, sizeof line,
                  "[%s] %d/%d frames, %.1f frames/s, %d clients running, %d errors",
                  client::to_string(mode).c_str(), shared.frames_done.load(), total,
                  shared.frames_done.load() / std::max(s, 1e-9), shared.clients_running.load(),
                  shared.frame_errors.load());
    return std::string(line);
  });
  result.wall_s = std::chrono::duration<double>(Clock::now() - shared.start).count();

  for (auto& r : records) result.records.insert(result.records.end(), r.begin(), r.end());
  std::sort(result.records.begin(), result.records.end(),
            [](const FrameRecord& a, const FrameRecord& b) {
              return a.client != b.client ? a.client < b.client : a.frame < b.frame;
            });
  result.clients_connected = shared.connected;
  result.connect_failures = shared.connect_failures;
  result.frame_errors = shared.frame_errors;
  result.timeouts = shared.timeouts;
  result.clients_failed = shared.clients_failed;
  result.reconnects = shared.reconnects;
  result.checksum_errors = shared.checksum_errors;
  for (auto& s : spans) result.spans.insert(result.spans.end(), s.begin(), s.end());
  std::sort(result.spans.begin(), result.spans.end(),
            [](const ClientSpan& a, const ClientSpan& b) { return a.client < b.client; });
  result.cache = shared.cache;
  try {
    result.server_after = probe(cfg).stats;
  } catch (const Error&) {
    result.have_server_stats = false;
  }
  return result;
}

RunResult failed_mode(const RunConfig& cfg, client::Mode mode, const std::string& why,
                      double elapsed_ms) {
  RunResult result;
  result.mode = mode;
  result.clients_requested = cfg.clients;
  result.scheme = cfg.model.scheme;
  result.dataset = cfg.model.dataset;
  result.width = cfg.width;
  result.height = cfg.height;
  result.wall_s = elapsed_ms / 1000;
  result.connect_failures = cfg.clients;
  result.clients_failed = cfg.clients;
  for (int c = 0; c < cfg.clients; ++c) {
    FrameRecord r;
    r.client = c;
    r.frame = -2;
    r.mode = mode;
    r.ok = false;
    r.error = why;
    r.cost.total_ms = elapsed_ms;
    result.records.push_back(r);
  }
  return result;
}

}  // namespace lf::loadgen
