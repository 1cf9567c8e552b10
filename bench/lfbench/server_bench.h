// Internal to lfbench server: the settings of a run, the servers it starts (lfserver, and nginx
// as the baseline), the loads it drives against them and the window every figure is counted in.
#pragma once

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <atomic>
#include <boost/asio/awaitable.hpp>
#include <boost/asio/io_context.hpp>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "common/histogram.h"
#include "common/process.h"
#include "dataset/dataset.h"
#include "lfbench/web_baseline.h"
#include "protocol/messages.h"

namespace lf::bench {

struct ServerBenchSettings {
  std::filesystem::path out_dir;
  std::filesystem::path dataset;   // the dataset served (tiled JPEG for the fetch tables)
  std::filesystem::path lfserver;  // programs; nginx or wrk empty: the baseline is skipped
  std::filesystem::path nginx, wrk;
  std::filesystem::path haproxy;           // for the fronts table; empty: its HAProxy rows skipped
  std::vector<int> threads;                // lfserver event loops = nginx worker processes
  std::vector<int> connections;            // of the fetch loads
  std::vector<int> windows;                // requests in flight per connection, fetch loads
  std::vector<int> render_connections;     // of the render loads
  std::vector<int> sizes;                  // square frame sizes of the render loads
  std::vector<int> cache_mib;              // --cache-bytes of the cache sweep, in MiB
  std::filesystem::path compare_lfserver;  // another build measured beside it (empty: none)
  std::filesystem::path strace;  // --syscalls: the tracer of the syscall table (empty: none)
  int client_threads = 1;        // threads of each load generator (ours and wrk's -t)
  int duration_s = 4;            // per measurement
  int repeats = 3;               // measurements of each case, ours and nginx's alternating
  double warmup_s = 0.5;         // before each of our measurements; wrk gets a run of its own
  bool nginx_sendfile = false;
  bool quick = false;
  std::string command;
};

// ---- Servers
// -------------------------------------------------------------------------------------

// A server process on a loopback port: its CPU time (with its workers') is what a measurement
// charges to it.
class ServerUnderTest {
 public:
  virtual ~ServerUnderTest() = default;
  virtual std::uint16_t port() const = 0;
  virtual std::uint16_t http_port() const { return 0; }  // lfserver's HTTP listener, if on
  virtual CpuTime cpu() const = 0;
  // The processes that serve (nginx's workers, not its master), for a tracer; none: not traced.
  virtual std::vector<pid_t> serving_processes() const { return {}; }
  // Its main process's resident set now and at its peak, in bytes (/proc's VmRSS and VmHWM).
  virtual std::uint64_t resident_bytes() const = 0;
  virtual std::uint64_t peak_resident_bytes() const = 0;
};

// lfserver (settings.lfserver) serving one dataset with `threads` event loops, started on a free
// port, with `extra_args` after the bench's own; with "--http-port" among them, its HTTP listener
// on another free port (ServerUnderTest::http_port()).
std::unique_ptr<ServerUnderTest> start_lfserver(const ServerBenchSettings& settings,
                                                const std::filesystem::path& dir, int threads,
                                                const std::vector<std::string>& extra_args = {});
// lfserver's STATS (GET_STATS), on a connection of its own.
protocol::Stats lfserver_stats(std::uint16_t port);
// A proxy in front of lfserver: clients connect to it; a measurement charges both processes' CPU.
// HAProxy in TCP mode with one backend (configs/haproxy.cfg's settings, without health checks),
// or nginx with a proxy cache in front of lfserver's HTTP listener
// (configs/nginx-tile-cache.conf's).
std::unique_ptr<ServerUnderTest> start_haproxy(const ServerBenchSettings& settings,
                                               const std::filesystem::path& dir,
                                               const ServerUnderTest& lfserver);
std::unique_ptr<ServerUnderTest> start_nginx_cache(const ServerBenchSettings& settings,
                                                   const std::filesystem::path& dir,
                                                   const ServerUnderTest& lfserver);
// nginx serving `root` with `workers` worker processes; its configuration, logs and pid file in
// `dir`. Throws lf::Error with nginx's log if it does not come up.
std::unique_ptr<ServerUnderTest> start_nginx(const ServerBenchSettings& settings,
                                             const std::filesystem::path& dir,
                                             const std::filesystem::path& root, int workers);

// `lfbench floor-server --io IO` (floor_server.cpp): the least server the fetch load can run
// against, answering every request with `reply_bytes` of image data; started from this program.
std::unique_ptr<ServerUnderTest> start_floor_server(const std::filesystem::path& dir,
                                                    const std::string& io, std::size_t reply_bytes);

// Every stored tile of a dataset, in camera then tile order: its GET_IMAGE request and its bytes.
struct StoredTile {
  int camera = 0, tile = 0;
  protocol::GetImage request;
  std::span<const std::uint8_t> bytes;  // in the dataset's mapping
  std::string file;                     // its path under the web root, "/ccc/tt.jpg"
  std::string url;                      // its path on lfserver's HTTP listener
};
std::vector<StoredTile> stored_tiles(const Dataset& dataset, const std::string& served_name);
double mean_tile_bytes(const std::vector<StoredTile>& tiles);
// Writes every tile as a file under `root` (replacing what is there).
void write_tile_files(const std::vector<StoredTile>& tiles, const std::filesystem::path& root);
// Fetches every tile once from lfserver and a sample of them from nginx and compares the bytes
// with the dataset's; throws lf::Error naming the first difference. Also warms both up.
void verify_lfserver_tiles(std::uint16_t port, const std::vector<StoredTile>& tiles);
void verify_nginx_files(std::uint16_t port, const std::vector<StoredTile>& tiles);

// ---- Measuring
// -----------------------------------------------------------------------------------

// What one connection of a load has done so far: written by its thread, read by the one that
// measures (single writer, so no read-modify-write is needed).
struct LoadCounters {
  std::atomic<std::uint64_t> requests{0};
  std::atomic<std::uint64_t> payload_bytes{0};  // image or frame data
  std::atomic<std::uint64_t> wire_bytes{0};     // everything received
  void add(std::uint64_t payload, std::uint64_t wire) {
    requests.store(requests.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    payload_bytes.store(payload_bytes.load(std::memory_order_relaxed) + payload,
                        std::memory_order_relaxed);
    wire_bytes.store(wire_bytes.load(std::memory_order_relaxed) + wire, std::memory_order_relaxed);
  }
};

// One measurement: what was done between its start and end, and the CPU time each side spent.
struct Measurement {
  std::uint64_t requests = 0, payload_bytes = 0, wire_bytes = 0;
  double seconds = 0;
  CpuTime server_cpu, client_cpu;
  LogHistogram latency_us;  // per request (per batch for wrk with pipelining)
  double latency_mean_us = 0, latency_p50_us = 0, latency_p99_us = 0;
  std::uint64_t errors = 0;
  std::string first_error;
  double requests_per_s() const { return static_cast<double>(requests) / seconds; }
};

// The state a load shares with the thread that measures it.
struct LoadControl {
  std::atomic<int> connected{0};
  std::atomic<int> finished{0};
  std::atomic<bool> measuring{false};  // record latencies now
  std::atomic<bool> stop{false};       // send nothing more; finish what is in flight
  std::atomic<std::uint64_t> errors{0};
  std::mutex error_mutex;
  std::string first_error;
  void fail(const std::string& what);
};

// Runs `connections` coroutines made by `make` on `threads` io_context threads; once all are
// connected, waits `warmup_s`, then counts for `duration_s` what their counters add up to and the
// CPU time of the server (`server_cpu`) and of this process in that window; then stops them.
struct LoadRun {
  int connections = 1;
  int threads = 1;
  double warmup_s = 1;
  double duration_s = 5;
};
Measurement measure_load(const LoadRun& run, std::vector<LoadCounters>& counters,
                         LoadControl& control,
                         const std::function<void(boost::asio::io_context&, int connection)>& start,
                         const std::function<CpuTime()>& server_cpu);

// Starts one connection of a load on `io`: its failure fails the load, its end is counted.
void spawn_connection(boost::asio::io_context& io, LoadControl& control,
                      boost::asio::awaitable<void> connection);
// The connections' latencies merged into the measurement, with its mean and percentiles.
void add_latencies(Measurement& m, const std::vector<LogHistogram>& latencies);

// lfserver: `connections` connections each keeping `window` GET_IMAGE requests for stored tiles in
// flight (a new one sent as each reply arrives), every connection cycling through all tiles from
// its own place in the list.
Measurement fetch_from_lfserver(const ServerBenchSettings& settings, const ServerUnderTest& server,
                                const std::vector<StoredTile>& tiles, int connections, int window);
// An HTTP server through wrk, with the same connections and threads, over the same tiles: nginx's
// files (StoredTile::file), or lfserver's URLs (StoredTile::url: lfserver's HTTP listener, or a
// cache in front of it); `pipeline` requests per write (wrk waits for all of them before writing
// again).
enum class TilePaths { kFiles, kUrls };
Measurement fetch_over_http(const ServerBenchSettings& settings, const ServerUnderTest& server,
                            const std::vector<StoredTile>& tiles, TilePaths paths,
                            const std::filesystem::path& dir, int connections, int pipeline);

// The client library's TileSources, `sources` of them (one connection each) keeping `window`
// requests in flight, every source cycling through all tiles from its own place in the list:
// ConnectionTileSource over a client::Connection to `server`'s protocol port, or HttpTileSource to
// its HTTP listener (kHttpDirect: lfserver's http_port()) or to a cache in front (kHttpCache: the
// cache's port()).
enum class Transport { kProtocol, kHttpDirect, kHttpCache };
std::string to_string(Transport transport);
Measurement fetch_with_tile_sources(const ServerBenchSettings& settings,
                                    const ServerUnderTest& server, Transport transport,
                                    const Dataset& dataset, const std::string& served_name,
                                    const std::vector<StoredTile>& tiles, int sources, int window);

// Every tile fetched once through `cache` (HttpTileSource, 16 in flight), so that it holds them
// all.
void warm_tile_cache(const ServerUnderTest& cache, const Dataset& dataset,
                     const std::string& served_name, const std::vector<StoredTile>& tiles);

// Remote renders: `connections` connections in closed loop, each sending the next viewpoint of
// the thesis's path as soon as the last frame has arrived.
struct RenderMeasurement {
  Measurement load;
  double queued_us_p50 = 0, cache_us_p50 = 0, render_us_p50 = 0,
         encode_us_p50 = 0;  // FRAME's times
};
RenderMeasurement render_on_lfserver(const ServerBenchSettings& settings,
                                     const ServerUnderTest& server, const Dataset& dataset,
                                     const std::string& served_name, int size,
                                     protocol::ImageEncoding encoding, int connections);
// The JPEG q90 (4:2:0) frames' error against the raw frames of the same viewpoints, every
// `stride`-th of the thesis's path, both fetched from the server on one connection: the mean over
// those frames of each one's PSNR.
double jpeg_frame_psnr_db(const ServerUnderTest& server, const Dataset& dataset,
                          const std::string& served_name, int size, int stride);

}  // namespace lf::bench
