#include "room_run.h"

#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/redirect_error.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <cstdio>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <thread>

#include "client/room.h"
#include "common/error.h"
#include "common/parallel.h"
#include "convert/convert.h"

namespace lf::loadgen {

namespace asio = boost::asio;
namespace proto = protocol;
using client::ClientError;
using client::Connection;
using Clock = std::chrono::steady_clock;

namespace {

// One room: its name once its creator has it, the moves its controllers made (sequence number
// and when each was sent), and whether they are done.
struct RoomState {
  std::mutex mutex;
  std::string name;
  std::atomic<bool> open{false};    // name set: members may join
  std::atomic<bool> failed{false};  // the creator could not create it
  std::atomic<int> joined{0};
  std::atomic<int> controllers_done{0};
  std::atomic<std::uint64_t> last_move{0};  // the newest accepted move's sequence number
  std::map<std::uint64_t, Clock::time_point> moves;
};

// A view as one member was shown it.
struct Shown {
  int client = 0;
  std::uint64_t sequence = 0;
  Vec3 eye;
  Clock::time_point received;
  double queue_ms = 0, server_ms = 0;
  std::uint64_t bytes = 0;
};

struct Run {
  Run(const RunConfig& c, const RoomConfig& r) : config(c), rooms(r) {}
  const RunConfig& config;
  const RoomConfig& rooms;
  std::string dataset;
  int room_size = 0;
  std::vector<std::unique_ptr<RoomState>> states;
  // The members of room `r` (the last one may be smaller), and its controllers.
  int members_of(int r) const { return std::min(room_size, config.clients - r * room_size); }
  int controllers_of(int r) const { return std::min(rooms.controllers, members_of(r)); }
  Clock::time_point start = Clock::now();
  std::atomic<int> moves_done{0}, views_shown{0}, errors{0}, connected{0}, connect_failures{0},
      clients_failed{0}, clients_running{0};
  std::atomic<std::uint64_t> spoiled_by_server{0};  // ROOM_LEFT's counts, summed
  std::mutex mutex;                                 // guards what follows
  std::vector<Shown> shown;
  std::vector<FrameRecord> failures;
  std::vector<ClientSpan> spans;
};

class RoomClient : public std::enable_shared_from_this<RoomClient> {
 public:
  RoomClient(asio::io_context& io, Run& run, int index)
      : io_(io), run_(run), index_(index), shown_wake_(io) {}

  asio::awaitable<void> run() {
    ++run_.clients_running;
    started_ = Clock::now();
    try {
      co_await session();
    } catch (const std::exception& e) {
      fail(e.what());
    }
    if (connection_) connection_->close();
    --run_.clients_running;
  }

 private:
  int room() const { return index_ / run_.room_size; }
  int rank() const { return index_ % run_.room_size; }  // 0 creates the room
  bool controller() const { return rank() < run_.rooms.controllers; }
  RoomState& state() { return *run_.states[static_cast<std::size_t>(room())]; }
  std::chrono::milliseconds timeout() const { return run_.config.model.timeout; }

  void fail(const std::string& why) {
    FrameRecord r;
    r.client = index_;
    r.frame = -2;
    r.ok = false;
    r.error = why;
    r.start_ms = ms_since(run_.start, started_);
    r.cost.total_ms = ms_since(started_, Clock::now());
    const std::lock_guard lock(run_.mutex);
    run_.failures.push_back(r);
    ++run_.errors;
    ++run_.clients_failed;
  }

  asio::awaitable<void> session() {
    const RunConfig& cfg = run_.config;
    connection_ = std::make_shared<Connection>(io_);
    connection_->use_tls(cfg.tls);
    try {
      co_await connection_->open(cfg.servers, "lfloadgen-room-" + std::to_string(index_), cfg.token,
                                 cfg.connect_timeout, cfg.reconnect);
    } catch (const ClientError& e) {
      ++run_.connect_failures;
      if (rank() == 0) state().failed = true;
      fail(e.what());
      co_return;
    }
    ++run_.connected;
    const std::uint32_t id = connection_->send(proto::GetMetadata{run_.dataset});
    const client::Reply reply = co_await connection_->receive(id, timeout());
    connection_->forget(id);
    const auto* metadata = std::get_if<proto::Metadata>(&reply.message);
    if (metadata == nullptr) throw Error("no metadata for dataset " + run_.dataset);
    const client::RemoteDataset dataset = client::describe(*metadata);
    geometry_ = dataset.geometry;
    const int width = cfg.width > 0 ? cfg.width : geometry_.image_width;
    const int height = cfg.height > 0 ? cfg.height : geometry_.image_height;
    const double recommended = metadata->recommended_focal_depth;
    focal_disparity_ = focal_disparity_of(
        cfg.focus, geometry_, recommended != 0 ? std::optional(recommended) : std::nullopt);
    const proto::WantedFrame wanted =
        run_.rooms.views_only
            ? proto::WantedFrame{}
            : proto::WantedFrame{
                  .width = static_cast<std::uint16_t>(width),
                  .height = static_cast<std::uint16_t>(height),
                  .scheme = static_cast<std::uint8_t>(cfg.model.scheme),
                  .encoding = cfg.model.frame.encoding,
                  .jpeg_quality = static_cast<std::uint8_t>(cfg.model.frame.jpeg_quality),
                  .subsampling = cfg.model.frame.subsampling};
    width_ = width;
    height_ = height;

    member_ = std::make_unique<client::RoomMember>(*connection_);
    const proto::RoomRole role =
        controller() ? proto::RoomRole::kController : proto::RoomRole::kViewer;
    if (rank() == 0) {
      try {
        // Named, not a temporary in the co_await: GCC 12 destroys such temporaries twice.
        const proto::CreateRoom create{.dataset = run_.dataset,
                                       .policy = run_.rooms.controllers > 1
                                                     ? proto::RoomPolicy::kMultipleControllers
                                                     : proto::RoomPolicy::kSingleController,
                                       .role = role,
                                       .wanted = wanted,
                                       .view = view_of(0)};
        const proto::RoomJoined joined = co_await member_->create(create, timeout());
        const std::lock_guard lock(state().mutex);
        state().name = joined.room;
      } catch (...) {
        state().failed = true;
        throw;
      }
      state().open = true;
    } else {
      asio::steady_timer pause(io_);
      while (!state().open) {
        if (state().failed) throw Error("the room's creator could not create it");
        pause.expires_after(std::chrono::milliseconds(5));
        co_await pause.async_wait(asio::use_awaitable);
      }
      std::string name;
      {
        const std::lock_guard lock(state().mutex);
        name = state().name;
      }
      const proto::JoinRoom join{.room = name, .role = role, .wanted = wanted};
      co_await member_->join(join, timeout());
    }
    ++state().joined;

    // Every member shows the room's views; controllers also move it, once all have joined.
    asio::co_spawn(
        io_, [self = shared_from_this()] { return self->show_views(); }, asio::detached);
    ++showing_;
    if (controller()) {
      co_await replay();
      ++state().controllers_done;
    }
    asio::steady_timer pause(io_);
    boost::system::error_code ec;
    while (showing_ > 0) {
      pause.expires_after(std::chrono::milliseconds(5));
      co_await pause.async_wait(asio::redirect_error(asio::use_awaitable, ec));
    }
    const proto::RoomLeft left = co_await member_->leave(timeout());
    run_.spoiled_by_server += left.spoiled;
    connection_->close();
  }

  proto::RoomView view_of(int k) const {
    const client::Path& path = run_.config.path;
    const int n = static_cast<int>(path.points.size());
    const int offset = room() * n / std::max(1, static_cast<int>(run_.states.size())) +
                       rank() * n / std::max(1, run_.controllers_of(room()));
    Viewer viewer = client::viewer_at(
        geometry_, path.points[static_cast<std::size_t>((offset + k) % n)], width_, height_);
    viewer.focal_disparity = focal_disparity_;
    return convert::room_view_of(viewer);
  }

  // The controller's part: the path's views, each sent when its last was shown (closed loop) or
  // at Poisson arrival times (open loop), once every member of the room has joined.
  asio::awaitable<void> replay() {
    const RunConfig& cfg = run_.config;
    asio::steady_timer pause(io_);
    boost::system::error_code ec;
    while (state().joined < run_.members_of(room()) && Clock::now() - started_ < timeout()) {
      pause.expires_after(std::chrono::milliseconds(5));
      co_await pause.async_wait(asio::redirect_error(asio::use_awaitable, ec));
    }
    const int frames = cfg.frames > 0 ? cfg.frames : static_cast<int>(cfg.path.points.size());
    std::mt19937_64 rng(cfg.seed * 1000003 + static_cast<std::uint64_t>(index_));
    std::exponential_distribution<double> gap(cfg.rate);
    const auto begin = Clock::now();
    auto due = begin;
    for (int k = 0; k < frames; ++k) {
      if (cfg.loop == Loop::kOpen) {
        due += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(gap(rng)));
        pause.expires_at(due);
        co_await pause.async_wait(asio::redirect_error(asio::use_awaitable, ec));
      }
      const auto sent = Clock::now();
      const proto::RoomViewUpdate accepted = co_await member_->move(view_of(k + 1), timeout());
      {
        const std::lock_guard lock(state().mutex);
        state().moves[accepted.sequence] = sent;
      }
      std::uint64_t last = state().last_move.load();
      while (last < accepted.sequence &&
             !state().last_move.compare_exchange_weak(last, accepted.sequence)) {
      }
      ++run_.moves_done;
      if (cfg.loop == Loop::kClosed) {
        // The next move when this one is shown here (or a newer one: another controller's).
        while (shown_sequence_ < accepted.sequence && showing_ > 0) {
          shown_wake_.expires_at(Clock::time_point::max());
          co_await shown_wake_.async_wait(asio::redirect_error(asio::use_awaitable, ec));
        }
      }
    }
    const std::lock_guard lock(run_.mutex);
    run_.spans.push_back(
        {index_, ms_since(run_.start, begin), ms_since(run_.start, Clock::now()), frames});
  }

  // Every member: takes the room's views until the controllers are done and the last move has
  // been shown (or nothing comes for the timeout).
  asio::awaitable<void> show_views() {
    std::vector<Shown> shown;
    try {
      while (true) {
        RoomState& s = state();
        if (s.controllers_done == run_.controllers_of(room()) && shown_sequence_ >= s.last_move) {
          break;
        }
        client::RoomUpdate u;
        try {
          u = co_await member_->next(std::chrono::milliseconds(200));
        } catch (const ClientError& e) {
          if (e.kind() != ClientError::Kind::kTimeout) throw;
          if (Clock::now() - last_shown_ > timeout()) throw;
          continue;
        }
        last_shown_ = u.received;
        shown_sequence_ = u.view.sequence;
        shown_wake_.cancel();
        Shown v{index_, u.view.sequence, u.view.view.eye, u.received, 0, 0, u.wire_bytes};
        if (u.frame) {
          const auto& f = std::get<proto::Frame>(u.frame->message);
          v.queue_ms = f.queued_us / 1000.0;
          v.server_ms = (f.cache_us + f.render_us + f.encode_us) / 1000.0;
        }
        shown.push_back(v);
        ++run_.views_shown;
      }
    } catch (const std::exception& e) {
      fail(e.what());
    }
    {
      const std::lock_guard lock(run_.mutex);
      run_.shown.insert(run_.shown.end(), shown.begin(), shown.end());
    }
    --showing_;
    shown_wake_.cancel();
  }

  asio::io_context& io_;
  Run& run_;
  int index_;
  Clock::time_point started_, last_shown_ = Clock::now();
  std::shared_ptr<Connection> connection_;
  std::unique_ptr<client::RoomMember> member_;
  SlabGeometry geometry_;
  int width_ = 0, height_ = 0;
  double focal_disparity_ = 0;
  std::uint64_t shown_sequence_ = 0;
  int showing_ = 0;
  asio::steady_timer shown_wake_;
};

// The rows of a room run: every view shown, with its latency from the move it shows; and for
// each member, the moves it never saw (spoiled).
std::vector<FrameRecord> records_of(Run& run) {
  std::vector<FrameRecord> records = run.failures;
  std::map<int, std::set<std::uint64_t>> seen;
  for (const Shown& v : run.shown) {
    RoomState& room = *run.states[static_cast<std::size_t>(v.client / run.room_size)];
    const auto sent = room.moves.find(v.sequence);
    if (sent == room.moves.end()) continue;  // the room's first view, or a change of control
    seen[v.client].insert(v.sequence);
    FrameRecord r;
    r.client = v.client;
    r.frame = static_cast<int>(v.sequence);
    r.mode = run.rooms.views_only ? client::Mode::kOnDemand : client::Mode::kRemote;
    r.view = v.eye;
    r.start_ms = ms_since(run.start, sent->second);
    r.cost.total_ms = ms_since(sent->second, v.received);
    r.cost.queue_ms = v.queue_ms;
    r.cost.server_ms = v.server_ms;
    r.cost.transfer_ms = std::max(0.0, r.cost.total_ms - v.queue_ms - v.server_ms);
    r.cost.bytes = v.bytes;
    records.push_back(r);
  }
  const int clients = run.config.clients;
  for (int c = 0; c < clients; ++c) {
    RoomState& room = *run.states[static_cast<std::size_t>(c / run.room_size)];
    for (const auto& [sequence, sent] : room.moves) {
      if (seen[c].count(sequence) != 0) continue;
      FrameRecord r;
      r.client = c;
      r.frame = static_cast<int>(sequence);
      r.start_ms = ms_since(run.start, sent);
      r.ok = false;
      r.spoiled = true;
      r.error = "spoiled: a newer view replaced it before it was sent";
      records.push_back(r);
    }
  }
  return records;
}

}  // namespace

RunResult run_rooms(const RunConfig& cfg, const RoomConfig& rooms) {
  if (cfg.path.points.empty()) throw Error("the navigation path is empty");
  if (rooms.controllers < 1) throw Error("a room needs at least one controller (--controllers)");
  Run run(cfg, rooms);
  run.room_size = rooms.room_size > 0 ? std::min(rooms.room_size, cfg.clients) : cfg.clients;
  if (rooms.controllers > run.room_size) {
    throw Error(std::to_string(rooms.controllers) + " controllers do not fit rooms of " +
                std::to_string(run.room_size) + " members");
  }
  const Probe before = probe(cfg);
  run.dataset = cfg.model.dataset;
  if (run.dataset.empty()) {
    if (before.datasets.empty()) throw Error("the server serves no dataset");
    run.dataset = before.datasets.front().name;
  }
  RunResult result;
  result.rooms = true;
  result.room_size = run.room_size;
  result.mode = rooms.views_only ? client::Mode::kOnDemand : client::Mode::kRemote;
  result.clients_requested = cfg.clients;
  result.scheme = cfg.model.scheme;
  result.dataset = run.dataset;
  for (const proto::DatasetSummary& d : before.datasets) {
    if (d.name != run.dataset) continue;
    result.width = cfg.width > 0 ? cfg.width : d.image_width;
    result.height = cfg.height > 0 ? cfg.height : d.image_height;
  }
  result.have_server_stats = true;
  result.server_before = before.stats;
  const int room_count = (cfg.clients + run.room_size - 1) / run.room_size;
  for (int r = 0; r < room_count; ++r) run.states.push_back(std::make_unique<RoomState>());

  const int threads = cfg.threads > 0 ? cfg.threads : hardware_threads();
  std::vector<std::unique_ptr<asio::io_context>> loops;
  for (int t = 0; t < threads; ++t) loops.push_back(std::make_unique<asio::io_context>(1));
  run.start = Clock::now();
  for (int c = 0; c < cfg.clients; ++c) {
    auto client =
        std::make_shared<RoomClient>(*loops[static_cast<std::size_t>(c % threads)], run, c);
    asio::co_spawn(
        *loops[static_cast<std::size_t>(c % threads)], [client] { return client->run(); },
        asio::detached);
  }
  run_loops(loops, cfg.progress, [&] {
    return "[room] " + std::to_string(run.moves_done.load()) + " moves, " +
           std::to_string(run.views_shown.load()) + " views shown, " +
           std::to_string(run.clients_running.load()) + " members running, " +
           std::to_string(run.errors.load()) + " errors";
  });
  result.wall_s = std::chrono::duration<double>(Clock::now() - run.start).count();

  result.records = records_of(run);
  std::sort(result.records.begin(), result.records.end(),
            [](const FrameRecord& a, const FrameRecord& b) {
              return a.client != b.client ? a.client < b.client : a.frame < b.frame;
            });
  result.spans = run.spans;
  result.clients_connected = run.connected;
  result.connect_failures = run.connect_failures;
  result.clients_failed = run.clients_failed;
  result.frame_errors = run.errors;
  try {
    result.server_after = probe(cfg).stats;
  } catch (const Error&) {
    result.have_server_stats = false;
  }
  return result;
}

}  // namespace lf::loadgen
