// Running N simulated clients of one transmission model against a server: each replays a
// navigation path from its own start offset, closed loop (the next frame when the last is
// shown) or open loop (frames due at Poisson arrival times), and every frame is recorded.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "client/models.h"
#include "client/path.h"
#include "protocol/messages.h"
#include "render/focus.h"

namespace lf::loadgen {

enum class Loop { kClosed, kOpen };

struct RunConfig {
  // The servers, in order: a client connects to the first that answers and, when its connection
  // is lost, reconnects by `reconnect`, each attempt with the next.
  std::vector<client::Endpoint> servers{{"127.0.0.1", 7420}};
  client::ReconnectPolicy reconnect{.max_attempts = 8};
  std::string token;
  // TLS for every connection (--tls-ca and the rest); null: plain TCP.
  std::shared_ptr<boost::asio::ssl::context> tls;
  // On-demand and local: fetch stored tiles over HTTP from these (lfserver's HTTP listener, or a
  // cache in front of it), failing over in order; empty: over the protocol connection.
  std::vector<client::Endpoint> http_tiles;
  int http_pipeline = 16;  // HTTP requests in flight per client
  int clients = 4;
  int threads = 0;            // 0: one per core
  int width = 0, height = 0;  // 0: the dataset's image size
  FocusSpec focus;            // every frame's focal plane (not auto: that needs the images)
  client::ModelOptions model;
  int cache_images = 0;  // on-demand cache in whole images' worth; 0: model.cache_bytes
  client::Path path;
  int frames = 0;         // per client; 0: one pass over the path
  double duration_s = 0;  // 0: no limit
  Loop loop = Loop::kClosed;
  double rate = 10;  // open loop: frames per second per client (Poisson)
  std::uint64_t seed = 1;
  int save_frames = 0;  // frames of client 0 to save as PNG
  std::filesystem::path frames_dir;
  bool progress = true;
  std::chrono::milliseconds connect_timeout{10000};
};

// One frame of one client (frame -1 is the local model's download).
struct FrameRecord {
  int client = 0;
  int frame = 0;
  client::Mode mode = client::Mode::kRemote;
  Vec3 view;               // thesis-style viewpoint
  double start_ms = 0;     // from the run's start; open loop: the intended start
  client::FrameCost cost;  // total_ms counts from start_ms
  int reconnects = 0;      // of the client's connection while this frame was under way
  bool ok = true;
  bool spoiled = false;  // a room's view this member never got (a newer one replaced it)
  std::string error;     // when !ok
};

// The part of a run in which a client rendered frames, for its frame rate: closed loop, from
// its first frame's start to its last frame's end; open loop, from the run's start (frames are
// due from then) to the later of its last frame's end and the end of the --duration window.
struct ClientSpan {
  int client = 0;
  double begin_ms = 0, end_ms = 0;  // from the run's start
  int frames = 0;                   // successful frames
};

struct RunResult {
  client::Mode mode = client::Mode::kRemote;
  bool rooms = false;  // a room run (room_run.h): its rows are views shown to room members
  int room_size = 0;
  int clients_requested = 0;
  Scheme scheme = Scheme::kUVBilinear;
  std::vector<FrameRecord> records;
  double wall_s = 0;
  int clients_connected = 0;
  int connect_failures = 0;
  int frame_errors = 0;
  int timeouts = 0;
  int clients_failed = 0;             // clients that stopped early on an error (failed for good)
  int reconnects = 0;                 // lost connections re-established, over all clients
  std::uint64_t checksum_errors = 0;  // received parts that failed their CRC-32
  std::vector<ClientSpan> spans;      // clients that reached their frames
  client::CacheCounters cache;        // summed over clients (on-demand)
  bool have_server_stats = false;
  protocol::Stats server_before, server_after;
  std::string dataset;
  int width = 0, height = 0;
};

// Milliseconds from `start` to `t`, as the run's rows count them.
inline double ms_since(std::chrono::steady_clock::time_point start,
                       std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(t - start).count();
}

// The server's dataset list and totals, over a short-lived connection of its own; throws
// lf::Error when it cannot be reached.
struct Probe {
  std::vector<protocol::DatasetSummary> datasets;
  protocol::Stats stats;
};
Probe probe(const RunConfig& config);

// Runs `loops` until their work is done, one thread each (the caller's runs the first), with a
// progress line on stderr from `progress_line` when `progress` (every 250 ms on a terminal,
// every 5 s otherwise).
void run_loops(std::vector<std::unique_ptr<boost::asio::io_context>>& loops, bool progress,
               const std::function<std::string()>& progress_line);

// Runs one mode; throws lf::Error if the server cannot be reached at all.
RunResult run_mode(const RunConfig& config, client::Mode mode);
// The result of a mode that could not run at all: one failed row per client saying why.
RunResult failed_mode(const RunConfig& config, client::Mode mode, const std::string& why,
                      double elapsed_ms);

}  // namespace lf::loadgen
