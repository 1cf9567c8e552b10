// The three transmission models against a real lfserver on loopback.
#include "client/models.h"

#include <algorithm>

#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/use_awaitable.hpp>

#include "client/path.h"
#include "common/file_io.h"
#include "common/process.h"
#include "dataset/dataset.h"
#include "dataset/decoded.h"
#include "render/footprint.h"
#include "render/render.h"
#include "testing/run_client.h"
#include "testing/server_harness.h"

namespace lf::client {
namespace {

namespace asio = boost::asio;
namespace proto = protocol;

struct Fixture {
  testing::TempDir dir;
  std::unique_ptr<testing::ServerProcess> server;
  Fixture() {
    testing::write_test_datasets(dir.path());
    server = std::make_unique<testing::ServerProcess>(
        dir.path(), std::vector<std::string>{"--dataset", (dir / "tiled").string(), "--dataset",
                                             (dir / "raw").string()});
  }
};

asio::awaitable<std::shared_ptr<Connection>> connect(asio::io_context& io, std::uint16_t port) {
  auto c = std::make_shared<Connection>(io);
  co_await c->open("127.0.0.1", port, "test", "", std::chrono::milliseconds(5000));
  co_return c;
}

Image local_reference(const std::filesystem::path& dataset, const Viewer& viewer, Scheme scheme) {
  const Dataset d = Dataset::open(dataset);
  const DecodedLightField lf = decode_all(d, 1);
  Image out;
  render(lf.view(), viewer, {scheme, d.spec().background, 1}, out);
  return out;
}

TEST_CASE("local, remote and on-demand give identical pixels") {
  Fixture f;
  for (const char* name : {"tiled", "raw"}) {
    for (const Scheme scheme : {Scheme::kUVBilinear, Scheme::kQuadrilinear}) {
      CAPTURE(name);
      CAPTURE(to_string(scheme));
      const Dataset d = Dataset::open(f.dir / name);
      const Viewer viewer = viewer_at(d.geometry(), {0, {0.3, -0.2, 3}, std::nullopt}, 50, 40);
      const Image expected = local_reference(f.dir / name, viewer, scheme);
      for (const Mode mode : {Mode::kLocal, Mode::kRemote, Mode::kOnDemand}) {
        CAPTURE(to_string(mode));
        testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
          auto c = co_await connect(io, f.server->port());
          ModelOptions options;
          options.dataset = name;
          options.scheme = scheme;
          auto model = co_await make_model(mode, *c, options);
          co_await model->setup();
          Image frame;
          co_await model->render_frame(viewer, frame);
          CHECK(frame.pixels == expected.pixels);
        });
      }
    }
  }
}

TEST_CASE("depth-corrected on demand: the maps' tiles fetched with the images, the same pixels") {
  testing::TempDir dir;
  testing::write_depth_dataset(dir / "depth");
  testing::write_test_datasets(dir.path());
  testing::ServerProcess server(
      dir.path(), {"--dataset", (dir / "depth").string(), "--dataset", (dir / "tiled").string()});
  const Dataset d = Dataset::open(dir / "depth");
  const SlabGeometry& g = d.geometry();
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    auto c = co_await connect(io, server.port());
    ModelOptions options;
    options.dataset = "depth";
    options.scheme = Scheme::kDepthCorrected;
    auto model = co_await make_model(Mode::kOnDemand, *c, options);
    CHECK(depth_range(model->dataset()) == d.depth_disparity_range());
    Image frame;
    for (const Vec3 eye : {Vec3{0.3, -0.2, 3}, Vec3{-0.4, 0.35, 5}, Vec3{0.05, 0.1, 2}}) {
      CAPTURE(eye.x);
      Viewer viewer = viewer_at(g, {0, eye, std::nullopt}, 44, 36);
      Footprint footprint;
      compute_depth_footprint(g, viewer, d.depth_disparity_range(), 16, footprint);
      REQUIRE(footprint.tile_count() > 0);
      FrameCost cost = co_await model->render_frame(viewer, frame);
      // Each footprint tile twice (image and disparity map), from the cache or fetched.
      CHECK(cost.fetched + cost.cache_hits == 2 * footprint.tile_count());
      CHECK(frame.pixels == local_reference(dir / "depth", viewer, Scheme::kDepthCorrected).pixels);
      cost = co_await model->render_frame(viewer, frame);
      CHECK(cost.fetched == 0);
      CHECK(cost.bytes == 0);
    }
  });
  // A dataset without depth maps: refused when the model is made, saying so.
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    auto c = co_await connect(io, server.port());
    ModelOptions options;
    options.dataset = "tiled";
    options.scheme = Scheme::kDepthCorrected;
    std::string what;
    try {
      co_await make_model(Mode::kOnDemand, *c, options);
    } catch (const std::exception& e) {
      what = e.what();
    }
    CHECK(what.find("dataset tiled has no depth maps") != std::string::npos);
  });
}

TEST_CASE("the local model contacts the server only for the download") {
  Fixture f;
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    auto probe = co_await connect(io, f.server->port());
    auto c = co_await connect(io, f.server->port());
    ModelOptions options;
    options.dataset = "tiled";
    auto model = co_await make_model(Mode::kLocal, *c, options);
    const FrameCost download = co_await model->setup();
    CHECK(download.fetched == 20 * 12);  // every stored tile
    const Dataset stored = Dataset::open(f.dir / "tiled");
    std::uint64_t stored_bytes = 0;
    for (int camera = 0; camera < 20; ++camera) stored_bytes += stored.image_stored_bytes(camera);
    CHECK(download.bytes > stored_bytes);  // every stored byte, and the frames' headers
    const auto requests = [&]() -> asio::awaitable<std::uint64_t> {
      const std::uint32_t id = probe->send(proto::GetStats{});
      Reply r = co_await probe->receive(id, std::chrono::milliseconds(5000));
      probe->forget(id);
      co_return std::get<proto::Stats>(r.message).requests;
    };
    const std::uint64_t before = co_await requests();
    const std::uint64_t received = c->bytes_received(), sent = c->bytes_sent();
    const Path path = generate_path({PathKind::kOrbit, 10});
    Image frame;
    for (const PathPoint& p : path.points) {
      const FrameCost cost =
          co_await model->render_frame(viewer_at(model->dataset().geometry, p, 32, 32), frame);
      CHECK(cost.bytes == 0);
      CHECK(cost.transfer_ms == 0);
    }
    CHECK(c->bytes_received() == received);
    CHECK(c->bytes_sent() == sent);
    const std::uint64_t after = co_await requests();
    CHECK(after == before + 1);  // just the second GET_STATS
  });
}

TEST_CASE("on-demand fetches exactly the footprint, then reuses its cache") {
  Fixture f;
  const Dataset d = Dataset::open(f.dir / "tiled");
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    auto c = co_await connect(io, f.server->port());
    ModelOptions options;
    options.dataset = "tiled";
    auto model = co_await make_model(Mode::kOnDemand, *c, options);
    const Viewer viewer = viewer_at(d.geometry(), {0, {0.1, 0.2, 3}, std::nullopt}, 48, 48);
    const Footprint footprint = compute_footprint(d.geometry(), viewer, Scheme::kUVBilinear, 16);
    REQUIRE(footprint.tile_count() > 0);
    CHECK(footprint.tile_count() < 20 * 12);
    Image frame;
    FrameCost cost = co_await model->render_frame(viewer, frame);
    CHECK(cost.fetched == footprint.tile_count());
    CHECK(cost.cache_hits == 0);
    cost = co_await model->render_frame(viewer, frame);
    CHECK(cost.fetched == 0);
    CHECK(cost.cache_hits == footprint.tile_count());
    CHECK(cost.bytes == 0);
    // Along a coherent path most of each frame's tiles are already there.
    const Path path = generate_path({PathKind::kPan, 20});
    int hits = 0, fetched = 0;
    for (std::size_t i = 0; i < path.points.size(); ++i) {
      cost = co_await model->render_frame(viewer_at(d.geometry(), path.points[i], 48, 48), frame);
      if (i > 0) {
        hits += cost.cache_hits;
        fetched += cost.fetched;
      }
    }
    CHECK(hits > 3 * fetched);
  });
}

TEST_CASE("prefetch raises the hit rate on a coherent path") {
  Fixture f;
  const auto hit_rate = [&](PrefetchMode prefetch, CacheCounters& counters) {
    double rate = 0;
    testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
      auto c = co_await connect(io, f.server->port());
      ModelOptions options;
      options.dataset = "tiled";
      options.prefetch = prefetch;
      auto model = co_await make_model(Mode::kOnDemand, *c, options);
      // Steps big enough that each frame needs tiles the last did not.
      const Path path = generate_path({PathKind::kPan, 20, 1.0 / 30, 1.2, 1.5});
      Image frame;
      for (const PathPoint& p : path.points) {
        co_await model->render_frame(viewer_at(model->dataset().geometry, p, 48, 48), frame);
        // A frame interval, as a viewer's: prefetched tiles arrive within it however loaded the
        // machine (without it, on a busy machine they may still be on their way when the next
        // frame demands them, which counts as used but not as a hit).
        asio::steady_timer pause(co_await asio::this_coro::executor, std::chrono::milliseconds(20));
        co_await pause.async_wait(asio::use_awaitable);
      }
      model->finish();
      counters = *model->cache_counters();
      rate =
          static_cast<double>(counters.hits) / static_cast<double>(counters.hits + counters.misses);
    });
    return rate;
  };
  CacheCounters none_counters, kalman_counters, velocity_counters;
  const double none = hit_rate(PrefetchMode::kNone, none_counters);
  const double kalman = hit_rate(PrefetchMode::kKalman, kalman_counters);
  const double velocity = hit_rate(PrefetchMode::kVelocity, velocity_counters);
  MESSAGE("without prefetch: hits " << none_counters.hits << " misses " << none_counters.misses);
  MESSAGE("hit rate without prefetch " << none << ", constant velocity " << velocity << ", Kalman "
                                       << kalman << " (prefetched " << kalman_counters.prefetched
                                       << ", used " << kalman_counters.prefetch_used << ", wasted "
                                       << kalman_counters.prefetch_wasted << ")");
  CHECK(none_counters.prefetched == 0);
  CHECK(kalman_counters.prefetch_used > 0);
  CHECK(kalman > none);
  CHECK(velocity > none);
}

TEST_CASE("a server error for a frame is reported, the connection carries on") {
  Fixture f;
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    auto c = co_await connect(io, f.server->port());
    ModelOptions options;
    options.dataset = "raw";
    auto model = co_await make_model(Mode::kRemote, *c, options);
    Viewer bad = viewer_at(model->dataset().geometry, {0, {0, 0, 4}, std::nullopt}, 16, 16);
    bad.eye.z = -100;  // behind the focal plane
    Image frame;
    bool failed = false;
    try {
      co_await model->render_frame(bad, frame);
    } catch (const ClientError& e) {
      failed = true;
      CHECK(std::string(e.what()).find("not in front of the focal plane") != std::string::npos);
    }
    CHECK(failed);
    // The next frame on the same connection is served, and right.
    const Viewer good = viewer_at(model->dataset().geometry, {0, {0, 0, 4}, std::nullopt}, 16, 16);
    co_await model->render_frame(good, frame);
    CHECK(frame.pixels == local_reference(f.dir / "raw", good, options.scheme).pixels);
  });
  // Unknown datasets and unreachable servers.
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    auto c = co_await connect(io, f.server->port());
    ModelOptions options;
    options.dataset = "nope";
    bool failed = false;
    try {
      co_await make_model(Mode::kRemote, *c, options);
    } catch (const ClientError& e) {
      failed = true;
      CHECK(std::string(e.what()).find("no dataset named") != std::string::npos);
    }
    CHECK(failed);
  });
  const std::uint16_t port = f.server->port();
  f.server->stop();
  bool refused = false;
  try {
    testing::run_client(
        [&](asio::io_context& io) -> asio::awaitable<void> { co_await connect(io, port); });
  } catch (const ClientError& e) {
    refused = e.kind() == ClientError::Kind::kConnect;
  }
  CHECK(refused);
}

}  // namespace
}  // namespace lf::client

namespace lf::client {
namespace {

// Flips one byte of every stored image of `dataset` (raw, untiled): a server that does not
// verify what it maps (--verify structure) then sends parts whose CRC-32 does not match them.
void corrupt_every_image(const std::filesystem::path& dataset) {
  std::vector<std::uint8_t> pack = read_file(dataset / kPackFile);
  std::vector<std::size_t> offsets;
  {
    const Dataset d = Dataset::open(dataset);
    for (int camera = 0; camera < d.geometry().camera_count(); ++camera) {
      const auto bytes = d.tile_bytes(camera, 0);
      const auto at = std::search(pack.begin(), pack.end(), bytes.begin(), bytes.end());
      REQUIRE(at != pack.end());
      offsets.push_back(static_cast<std::size_t>(at - pack.begin()) + bytes.size() / 2);
    }
  }
  for (const std::size_t o : offsets) pack[o] ^= 0x5A;
  write_file_atomic(dataset / kPackFile, pack);
}

TEST_CASE("on-demand checks each part's CRC-32: a corrupt one fails its fetch, counted") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  corrupt_every_image(dir / "raw");
  testing::ServerProcess server(dir.path(),
                                {"--dataset", (dir / "raw").string(), "--verify", "structure"});
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    auto c = co_await connect(io, server.port());
    ModelOptions options;
    options.dataset = "raw";
    auto model = co_await make_model(Mode::kOnDemand, *c, options);
    const Viewer viewer =
        viewer_at(model->dataset().geometry, {0, {0.1, 0.2, 3}, std::nullopt}, 32, 32);
    Image frame;
    std::string error;
    ClientError::Kind kind = ClientError::Kind::kConnect;
    try {
      co_await model->render_frame(viewer, frame);
    } catch (const ClientError& e) {
      error = e.what();
      kind = e.kind();
    }
    CHECK(error.find("CRC-32") != std::string::npos);
    CHECK(kind == ClientError::Kind::kChecksum);
    CHECK(model->checksum_errors() > 0);
    CHECK(c->is_open());  // the fetch failed, not the connection
  });
}

}  // namespace
}  // namespace lf::client

namespace lf::client {
namespace {

using std::chrono::milliseconds;

// A connection to `ports` in order that reconnects quickly and often.
asio::awaitable<std::shared_ptr<Connection>> connect_resilient(asio::io_context& io,
                                                               std::vector<std::uint16_t> ports) {
  std::vector<Endpoint> servers;
  for (const std::uint16_t p : ports) servers.push_back({"127.0.0.1", p});
  ReconnectPolicy policy;
  policy.max_attempts = 100;
  policy.initial_delay = milliseconds(10);
  policy.max_delay = milliseconds(100);
  auto c = std::make_shared<Connection>(io);
  co_await c->open(std::move(servers), "test", "", milliseconds(5000), policy);
  co_return c;
}

// SIGKILLs the server and starts another on the same port.
void restart(std::unique_ptr<testing::ServerProcess>& server, const std::filesystem::path& dir,
             std::vector<std::string> args) {
  const std::uint16_t port = server->port();
  server->stop(9);
  args.insert(args.end(), {"--port", std::to_string(port)});
  server = std::make_unique<testing::ServerProcess>(dir, args);
  REQUIRE(server->port() == port);
}

TEST_CASE("reconnect delays double from the initial one up to the maximum") {
  ReconnectPolicy p;
  p.initial_delay = milliseconds(100);
  p.max_delay = milliseconds(1000);
  CHECK(p.delay(1) == milliseconds(100));
  CHECK(p.delay(2) == milliseconds(200));
  CHECK(p.delay(4) == milliseconds(800));
  CHECK(p.delay(5) == milliseconds(1000));
  CHECK(p.delay(60) == milliseconds(1000));
}

TEST_CASE("server lists: host:port entries separated by commas") {
  const auto list = parse_endpoints("127.0.0.1:7420,replica.example:7421");
  REQUIRE(list.size() == 2);
  CHECK(list[0].host == "127.0.0.1");
  CHECK(list[0].port == 7420);
  CHECK(list[1].to_string() == "replica.example:7421");
  CHECK_THROWS_WITH_AS(parse_endpoints("localhost"), "a server must be host:port, not 'localhost'",
                       Error);
  CHECK_THROWS_AS(parse_endpoints("a:1,b:99999"), Error);
}

TEST_CASE("on-demand carries on through a server restart, its cache kept") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  const std::vector<std::string> args = {"--dataset", (dir / "tiled").string()};
  auto server = std::make_unique<testing::ServerProcess>(dir.path(), args);
  const SlabGeometry g = Dataset::open(dir / "tiled").geometry();
  const Viewer viewer = viewer_at(g, {0, {0.1, 0.2, 3}, std::nullopt}, 40, 40);
  const Viewer moved = viewer_at(g, {0, {-0.8, -0.6, 2}, std::nullopt}, 40, 40);
  const std::vector<std::uint16_t> ports(1, server->port());
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    auto c = co_await connect_resilient(io, ports);
    ModelOptions options;
    options.dataset = "tiled";
    auto model = co_await make_model(Mode::kOnDemand, *c, options);
    Image frame;
    const FrameCost first = co_await model->render_frame(viewer, frame);
    REQUIRE(first.fetched > 0);
    restart(server, dir.path(), args);
    // The same view again: all from the cache kept across the loss.
    const FrameCost again = co_await model->render_frame(viewer, frame);
    CHECK(again.fetched == 0);
    CHECK(again.cache_hits == first.fetched);
    // Elsewhere: fetched from the restarted server over the re-established connection.
    const FrameCost there = co_await model->render_frame(moved, frame);
    CHECK(there.fetched > 0);
    CHECK(c->reconnects() == 1);
    CHECK(frame.pixels == local_reference(dir / "tiled", moved, Scheme::kUVBilinear).pixels);
  });
}

TEST_CASE("a local download cut by a server restart resumes from the parts it has") {
  testing::TempDir dir;
  {
    // Raw and large (28 MiB), so the stream is still under way when the server dies: more
    // than the socket buffers hold.
    DatasetSpec spec;
    SlabGeometry& g = spec.geometry;
    g.cameras_u = g.cameras_v = 8;
    g.camera_spacing_u = g.camera_spacing_v = 0.5;
    g.focal_distance = 4;
    g.image_width = g.image_height = 384;
    g.pixel_pitch_s = g.pixel_pitch_t = 2.0 / 384;
    spec.encoding = Encoding::kRaw;
    spec.tile_size = 0;
    DatasetWriter writer(dir / "big", spec, false);
    for (int c = 0; c < g.camera_count(); ++c)
      writer.add_image(c, testing::noise_image(384, 384, static_cast<std::uint64_t>(c)));
    writer.commit();
  }
  const std::vector<std::string> args = {"--dataset", (dir / "big").string()};
  auto server = std::make_unique<testing::ServerProcess>(dir.path(), args);
  const Dataset d = Dataset::open(dir / "big");
  std::uint64_t stored = 0;
  for (int camera = 0; camera < 64; ++camera) stored += d.image_stored_bytes(camera);
  const Viewer viewer = viewer_at(d.geometry(), {0, {0.3, -0.2, 3}, std::nullopt}, 48, 48);
  const std::vector<std::uint16_t> ports(1, server->port());
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    auto c = co_await connect_resilient(io, ports);
    ModelOptions options;
    options.dataset = "big";
    auto model = co_await make_model(Mode::kLocal, *c, options);
    // Once the first parts are in, the server dies and another takes its port.
    bool restarted = false;
    asio::co_spawn(
        io,
        [&]() -> asio::awaitable<void> {
          asio::steady_timer tick(io);
          while (c->bytes_received() < 1 << 20) {
            tick.expires_after(milliseconds(1));
            co_await tick.async_wait(asio::use_awaitable);
          }
          restart(server, dir.path(), args);
          restarted = true;
        },
        asio::detached);
    const FrameCost download = co_await model->setup();
    REQUIRE(restarted);
    CHECK(c->reconnects() == 1);
    CHECK(download.fetched == 64);                 // each part once: nothing downloaded twice
    CHECK(download.bytes < stored + stored / 50);  // not started over
    // The rest came from the new server part by part.
    const std::uint32_t id = c->send(proto::GetStats{});
    Reply r = co_await c->receive(id, milliseconds(5000));
    CHECK(std::get<proto::Stats>(r.message).requests > 1);
    Image frame;
    co_await model->render_frame(viewer, frame);
    CHECK(frame.pixels == local_reference(dir / "big", viewer, Scheme::kUVBilinear).pixels);
  });
}

TEST_CASE("a lost connection fails over to the next server of the list") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  const std::vector<std::string> args = {"--dataset", (dir / "tiled").string()};
  testing::ServerProcess a(dir.path(), args), b(dir.path(), args);
  std::vector<std::uint16_t> ports;
  ports.push_back(a.port());
  ports.push_back(b.port());
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    auto c = co_await connect_resilient(io, ports);
    CHECK(c->server().port == a.port());
    std::uint32_t id = c->send(proto::GetStats{});
    co_await c->receive(id, milliseconds(5000));
    c->forget(id);
    a.stop(9);
    id = c->send(proto::GetStats{});  // sent to a, or queued while reconnecting: answered by b
    Reply r = co_await c->receive(id, milliseconds(5000));
    CHECK(std::holds_alternative<proto::Stats>(r.message));
    CHECK(c->server().port == b.port());
    CHECK(c->reconnects() == 1);
  });
}

TEST_CASE("without a reconnect policy, or when its attempts run out, a lost connection fails") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  auto server = std::make_unique<testing::ServerProcess>(
      dir.path(), std::vector<std::string>{"--dataset", (dir / "tiled").string()});
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    auto plain = co_await connect(io, server->port());
    std::vector<Endpoint> servers(1);
    servers[0].host = "127.0.0.1";
    servers[0].port = server->port();
    ReconnectPolicy policy;
    policy.max_attempts = 3;
    policy.initial_delay = milliseconds(5);
    policy.max_delay = milliseconds(10);
    auto bounded = std::make_shared<Connection>(io);
    co_await bounded->open(std::move(servers), "test", "", milliseconds(2000), policy);
    server->stop(9);
    std::vector<Connection*> both;
    both.push_back(plain.get());
    both.push_back(bounded.get());
    for (Connection* c : both) {
      const std::uint32_t id = c->send(proto::GetStats{});
      std::string error;
      try {
        co_await c->receive(id, milliseconds(5000));
      } catch (const ClientError& e) {
        CHECK(e.kind() == ClientError::Kind::kClosed);
        error = e.what();
      }
      CHECK(!error.empty());
      if (c == bounded.get()) CHECK(error.find("3 reconnect attempts failed") != std::string::npos);
    }
    CHECK(bounded->reconnects() == 0);
  });
}

}  // namespace
}  // namespace lf::client

namespace lf::client {
namespace {

// The "tiled" test dataset split in two parts (cameras [0, 10) and [10, 20)), each on its own
// lfserver with one partition map; part 2's holders list a server that is not running first.
struct PartitionedFixture {
  testing::TempDir dir;
  std::unique_ptr<testing::ServerProcess> a, b;
  PartitionedFixture() {
    testing::write_test_datasets(dir.path());
    const Dataset whole = Dataset::open(dir / "tiled");
    const std::uint16_t port_a = free_loopback_port(), port_b = free_loopback_port();
    const std::string map =
        R"({"datasets": {"tiled": [{"cameras": [0, 10], "servers": ["127.0.0.1:)" +
        std::to_string(port_a) +
        R"("]}, {"cameras": [10, 20], "servers": ["127.0.0.1:1", "127.0.0.1:)" +
        std::to_string(port_b) + R"("]}]}})";
    write_file_atomic(dir / "map.json", map);
    std::unique_ptr<testing::ServerProcess>* servers[] = {&a, &b};
    const std::uint16_t ports[] = {port_a, port_b};
    for (int i = 0; i < 2; ++i) {
      const auto part = dir / ("part" + std::to_string(i + 1)) / "tiled";
      std::filesystem::create_directories(part.parent_path());
      write_dataset_part(whole, split_range(whole.geometry(), 2, i + 1), part, false);
      *servers[i] = std::make_unique<testing::ServerProcess>(
          dir.path(), std::vector<std::string>{"--dataset", part.string(), "--partition-map",
                                               (dir / "map.json").string(), "--port",
                                               std::to_string(ports[i])});
    }
  }
};

// Image parts a server has sent, from its STATS.
asio::awaitable<std::uint64_t> parts_sent(asio::io_context& io, std::uint16_t port) {
  auto c = co_await connect(io, port);
  const std::uint32_t id = c->send(proto::GetStats{});
  Reply r = co_await c->receive(id, std::chrono::milliseconds(5000));
  c->close();
  co_return std::get<proto::Stats>(r.message).image_parts;
}

TEST_CASE("a partitioned dataset: on-demand and local clients fetch each tile from its holder") {
  PartitionedFixture f;
  const Dataset whole = Dataset::open(f.dir / "tiled");
  // A view whose footprint spans both parts' cameras.
  const Viewer viewer = viewer_at(whole.geometry(), {0, {0.1, 0.05, 6}, std::nullopt}, 48, 40);
  const Footprint footprint = compute_footprint(whole.geometry(), viewer, Scheme::kUVBilinear, 16);
  int in_a = 0, in_b = 0;
  for (const TileId t : footprint.tiles()) ++(t.camera < 10 ? in_a : in_b);
  REQUIRE(in_a > 0);
  REQUIRE(in_b > 0);
  const Image expected = local_reference(f.dir / "tiled", viewer, Scheme::kUVBilinear);
  std::uint64_t sent_a = 0, sent_b = 0;
  for (const Mode mode : {Mode::kOnDemand, Mode::kLocal}) {
    CAPTURE(to_string(mode));
    // Through either server: each serves the part it holds and names the other's holders.
    for (const testing::ServerProcess* server : {f.a.get(), f.b.get()}) {
      testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
        auto c = co_await connect(io, server->port());
        ModelOptions options;
        options.dataset = "tiled";
        auto model = co_await make_model(mode, *c, options);
        const FrameCost setup = co_await model->setup();
        if (mode == Mode::kLocal) CHECK(setup.fetched == 20 * 12);  // every tile, from both
        Image frame;
        const FrameCost cost = co_await model->render_frame(viewer, frame);
        CHECK(frame.pixels == expected.pixels);
        if (mode == Mode::kOnDemand) CHECK(cost.fetched == in_a + in_b);
        CHECK(model->checksum_errors() == 0);
        model->close();
        const std::uint64_t a = co_await parts_sent(io, f.a->port());
        const std::uint64_t b = co_await parts_sent(io, f.b->port());
        // Each server sent exactly the tiles of its own cameras.
        const int from_a = mode == Mode::kLocal ? 10 * 12 : in_a;
        const int from_b = mode == Mode::kLocal ? 10 * 12 : in_b;
        CHECK(a - sent_a == static_cast<std::uint64_t>(from_a));
        CHECK(b - sent_b == static_cast<std::uint64_t>(from_b));
        sent_a = a;
        sent_b = b;
      });
    }
  }
  // A remote frame needs a server that holds the whole dataset: the refusal says so.
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    auto c = co_await connect(io, f.a->port());
    ModelOptions options;
    options.dataset = "tiled";
    auto model = co_await make_model(Mode::kRemote, *c, options);
    Image frame;
    try {
      co_await model->render_frame(viewer, frame);
      FAIL("a part's server rendered a frame");
    } catch (const ClientError& e) {
      CHECK(std::string(e.what()).find("not held") != std::string::npos);
    }
  });
}

}  // namespace
}  // namespace lf::client
