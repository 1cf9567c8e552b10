// Steady-state serving: what a request costs in allocations. The server runs in this process (one
// event loop, on a thread whose allocations are counted: allocation_counter.h) on loopback and is
// driven over real sockets by the blocking test client on the test's own thread, whose
// allocations are not counted. After a warm-up (first requests fill caches and reply pools),
// kMeasuredRequests more requests of each kind are counted.
//
// No request allocates anything in steady state: not pings, stored tiles and images, nor renders,
// which go through the loop's work queue. Not Boost 1.74 Asio either: the socket's read and
// write operations come from its per-thread cache of one spare block, which the post of the
// loop's turn (Loop::schedule) leaves to them by using the loop's own block (TurnAllocator in
// loop.cpp). A request that allocates anything (a reply head, a job's storage, a footprint, a
// view, a missed Asio cache) fails the test.
#include <cmath>
#include <numbers>
#include <thread>

#include "allocation_counter.h"
#include "convert/convert.h"
#include "dataset/dataset.h"
#include "server/server.h"
#include "testing/server_harness.h"

namespace lf {
namespace {

namespace fs = std::filesystem;
namespace proto = protocol;
using testing::as;

constexpr int kWarmUpRequests = 48;
constexpr int kMeasuredRequests = 64;

// A server in this process with a single event loop, run on a thread that counts its
// allocations: with one loop, all of the server's work happens on that thread.
class CountedServer {
 public:
  CountedServer(const fs::path& dir, std::size_t cache_bytes)
      : server_(config_of(dir, cache_bytes)), thread_([this] {
          testing::count_allocations_on_this_thread(true);
          server_.run(false);
        }) {}
  ~CountedServer() {
    server_.stop();
    thread_.join();
  }
  CountedServer(const CountedServer&) = delete;
  CountedServer& operator=(const CountedServer&) = delete;

  std::uint16_t port() const { return server_.port(); }

 private:
  static ServerConfig config_of(const fs::path& dir, std::size_t cache_bytes) {
    ServerConfig config;
    config.datasets = {dir / "tiled", dir / "raw"};
    config.port = 0;
    config.threads = 1;
    config.cache_bytes = cache_bytes;
    config.stats_interval_s = 0;  // the stats line formats text: not a request's cost
    config.shutdown_grace_s = 2;
    return config;
  }

  Server server_;
  std::thread thread_;
};

// One request and all of its reply, checked to be what the request asks for.
using Exchange = std::function<void(testing::Connection&, std::uint32_t id)>;

struct RequestKind {
  std::string name;
  Exchange exchange;
};

// A few viewpoints, cycled, so frames differ while the warm-up has seen every one of them.
Vec3 eye_of(std::uint32_t id) {
  const double angle = 2 * std::numbers::pi * (id % 8) / 8.0;
  return {0.3 * std::cos(angle), 0.2 * std::sin(angle), 9};
}

Exchange ping() {
  return [](testing::Connection& c, std::uint32_t id) {
    c.send(id, proto::Ping{id});
    const auto reply = c.receive();
    REQUIRE(reply);
    REQUIRE(as<proto::Pong>(*reply).payload == id);
  };
}

// A stored tile of camera (id mod cameras), as stored: one IMAGE straight from the mapping.
Exchange stored_tile(std::string dataset, const Dataset& d, proto::PixelRect rect) {
  const SlabGeometry g = d.geometry();
  return [dataset, g, rect](testing::Connection& c, std::uint32_t id) {
    const int camera = static_cast<int>(id % static_cast<std::uint32_t>(g.camera_count()));
    c.send(id, proto::GetImage{dataset, static_cast<std::uint16_t>(camera % g.cameras_u),
                               static_cast<std::uint16_t>(camera / g.cameras_u), rect,
                               proto::WantedEncoding::kStored});
    const auto reply = c.receive();
    REQUIRE(reply);
    REQUIRE(as<proto::ImageData>(*reply).rect == rect);
  };
}

Exchange remote_frame(std::string dataset, const Dataset& d, proto::ImageEncoding encoding) {
  const SlabGeometry g = d.geometry();
  return [dataset, g, encoding](testing::Connection& c, std::uint32_t id) {
    c.send(
        id,
        convert::render_request(
            dataset, default_viewer(g, eye_of(id), 40, 40), Scheme::kQuadrilinear,
            {.encoding = encoding, .jpeg_quality = 90, .subsampling = proto::Subsampling::k420}));
    const auto reply = c.receive();
    REQUIRE(reply);
    REQUIRE(as<proto::Frame>(*reply).encoding == encoding);
  };
}

std::vector<RequestKind> request_kinds(const fs::path& dir) {
  const Dataset tiled = Dataset::open(dir / "tiled");
  const Dataset raw = Dataset::open(dir / "raw");
  return {
      {"PING", ping()},
      {"GET_IMAGE stored tile, JPEG dataset", stored_tile("tiled", tiled, {16, 32, 16, 16})},
      {"GET_IMAGE stored image, raw dataset",
       stored_tile("raw", raw, convert::wire_rect({0, 0, 40, 30}))},
      {"RENDER raw frame, JPEG tiled dataset",
       remote_frame("tiled", tiled, proto::ImageEncoding::kRaw)},
      {"RENDER JPEG frame, JPEG tiled dataset",
       remote_frame("tiled", tiled, proto::ImageEncoding::kJpeg)},
      {"RENDER raw frame, raw dataset", remote_frame("raw", raw, proto::ImageEncoding::kRaw)},
      {"RENDER JPEG frame, raw dataset", remote_frame("raw", raw, proto::ImageEncoding::kJpeg)},
  };
}

// Warms every kind up, then counts the server's allocations over kMeasuredRequests of each;
// `warmed_up` is waited for after the warm-up (background work the warm-up started).
void check_steady_state(const fs::path& dir, std::size_t cache_bytes,
                        const std::function<bool(testing::Connection&)>& warmed_up) {
  const std::vector<RequestKind> kinds = request_kinds(dir);
  CountedServer server(dir, cache_bytes);
  testing::Connection c(server.port());
  c.hello();
  std::uint32_t id = 1;
  for (const RequestKind& kind : kinds) {
    for (int i = 0; i < kWarmUpRequests; ++i) kind.exchange(c, id++);
  }
  REQUIRE_MESSAGE(testing::wait_until([&] { return warmed_up(c); }, std::chrono::seconds(30)),
                  "the warm-up's background work did not finish");
  for (const RequestKind& kind : kinds) {
    // The rest of the previous request (its write's completion) is done once this one's reply
    // arrives: one more exchange before counting starts.
    kind.exchange(c, id++);
    const std::uint64_t before = testing::counted_allocations();
    for (int i = 0; i < kMeasuredRequests; ++i) kind.exchange(c, id++);
    const std::uint64_t made = testing::counted_allocations() - before;
    MESSAGE(kind.name << ": " << static_cast<double>(made) / kMeasuredRequests
                      << " allocations per request (" << made << " in " << kMeasuredRequests
                      << ")");
    // None, but for a few: the first and last requests' writes may complete on either side of
    // the count.
    CHECK_MESSAGE(made <= 4, kind.name << " allocates in the server's own code in steady state");
  }
  c.close();
}

TEST_CASE("steady-state requests allocate nothing, light field whole") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  const Dataset tiled = Dataset::open(dir / "tiled");
  const auto all_tiles = static_cast<std::uint64_t>(tiled.geometry().camera_count()) *
                         static_cast<std::uint64_t>(tiled.tile_grid().count());
  // The default cache holds the small light field whole: frames read it without a footprint
  // once the loop has built it between requests (every tile decoded once, into the shared
  // store, and copied into the whole).
  check_steady_state(dir.path(), ServerConfig{}.cache_bytes, [&](testing::Connection& c) {
    c.send(0, proto::GetStats{});
    const auto reply = c.receive();
    return reply && as<proto::Stats>(*reply).cache_misses == all_tiles;
  });
}

TEST_CASE("steady-state requests allocate nothing, frames by footprint") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  // 320 KiB: half of it is too little to hold the light field whole (184 KiB decoded), so each
  // frame computes its footprint; but all of its tiles fit, so nothing is evicted.
  check_steady_state(dir.path(), 320 * 1024, [](testing::Connection&) { return true; });
}

}  // namespace
}  // namespace lf
