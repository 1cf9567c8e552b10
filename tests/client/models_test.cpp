// The three transmission models against a real lfserver on loopback.
#include "client/models.h"

#include <algorithm>

#include <boost/asio/co_spawn.hpp>
#include <boost/asio/io_context.hpp>

#include "client/path.h"
#include "common/file_io.h"
#include "dataset/dataset.h"
#include "dataset/decoded.h"
#include "render/footprint.h"
#include "render/render.h"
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

// Runs a client coroutine to completion on its own io_context, rethrowing its failure. Its
// connections' coroutines stop with the context.
template <class Body>
void run_client(Body&& body) {
  asio::io_context io;
  std::exception_ptr failure;
  asio::co_spawn(io, body(io), [&](std::exception_ptr e) {
    failure = e;
    io.stop();
  });
  io.run();
  if (failure) std::rethrow_exception(failure);
}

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
        run_client([&](asio::io_context& io) -> asio::awaitable<void> {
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

TEST_CASE("the local model contacts the server only for the download") {
  Fixture f;
  run_client([&](asio::io_context& io) -> asio::awaitable<void> {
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
  run_client([&](asio::io_context& io) -> asio::awaitable<void> {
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
    run_client([&](asio::io_context& io) -> asio::awaitable<void> {
      auto c = co_await connect(io, f.server->port());
      ModelOptions options;
      options.dataset = "tiled";
      options.prefetch = prefetch;
      auto model = co_await make_model(Mode::kOnDemand, *c, options);
      // Steps big enough that each frame needs tiles the last did not.
      const Path path = generate_path({PathKind::kPan, 20, 1.0 / 30, 1.2, 1.5});
      Image frame;
      for (const PathPoint& p : path.points)
        co_await model->render_frame(viewer_at(model->dataset().geometry, p, 48, 48), frame);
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
  run_client([&](asio::io_context& io) -> asio::awaitable<void> {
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
  run_client([&](asio::io_context& io) -> asio::awaitable<void> {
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
    run_client([&](asio::io_context& io) -> asio::awaitable<void> { co_await connect(io, port); });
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
  run_client([&](asio::io_context& io) -> asio::awaitable<void> {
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
