// HttpTileSource against a real lfserver's HTTP listener on loopback, and through a real nginx
// cache running configs/nginx-tile-cache.conf.
#include "client/http_tiles.h"

#include <algorithm>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <deque>

#include "common/crc32.h"
#include "convert/convert.h"
#include "dataset/dataset.h"
#include "testing/front_harness.h"
#include "testing/server_harness.h"

namespace lf::client {
namespace {

namespace asio = boost::asio;
namespace fs = std::filesystem;
namespace proto = protocol;
using std::chrono::milliseconds;

// Runs a client coroutine to completion on its own io_context, rethrowing its failure.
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

struct Fixture {
  testing::TempDir dir;
  std::unique_ptr<testing::ServerProcess> server;
  explicit Fixture(std::vector<std::string> extra = {}) {
    testing::write_test_datasets(dir.path());
    server = std::make_unique<testing::ServerProcess>(dir.path(), args(extra));
  }
  std::vector<std::string> args(const std::vector<std::string>& extra) const {
    std::vector<std::string> a = {"--dataset",  (dir / "tiled").string(),
                                  "--dataset",  (dir / "raw").string(),
                                  "--threads",  "1",
                                  "--web-root", ""};
    a.insert(a.end(), extra.begin(), extra.end());
    if (std::find(a.begin(), a.end(), "--http-port") == a.end())
      a.insert(a.end(), {"--http-port", "0"});
    return a;
  }
};

// What a source needs to know of a dataset, from the dataset itself.
struct Layout {
  SlabGeometry geometry;
  TileGrid grid;
  proto::ImageEncoding encoding;
  std::vector<TileId> tiles;  // every stored tile, camera by camera
};
Layout layout_of(const Dataset& d) {
  Layout l{d.geometry(), d.tile_grid(), convert::wire_encoding(d.spec().encoding), {}};
  for (int camera = 0; camera < l.geometry.camera_count(); ++camera) {
    for (int tile = 0; tile < l.grid.count(); ++tile) l.tiles.push_back({camera, tile});
  }
  return l;
}

HttpTileOptions options(std::uint16_t port, const std::string& dataset) {
  HttpTileOptions o;
  o.servers = {{"127.0.0.1", port}};
  o.dataset = dataset;
  o.timeout = milliseconds(5000);
  return o;
}

asio::awaitable<std::unique_ptr<HttpTileSource>> open_http(asio::io_context& io, HttpTileOptions o,
                                                           const Layout& l) {
  co_return co_await HttpTileSource::open(io, std::move(o), l.geometry, l.grid, l.encoding);
}

// The part against the dataset's own bytes and CRC-32 of that tile.
void check_part(const StoredPart& part, const Dataset& d, const Layout& l, TileId tile) {
  CAPTURE(tile.camera);
  CAPTURE(tile.tile);
  CHECK(part.tile == tile);
  const auto bytes = d.tile_bytes(tile.camera, tile.tile);
  CHECK(std::equal(part.image.data.begin(), part.image.data.end(), bytes.begin(), bytes.end()));
  CHECK(part.image.data.data() == part.bytes.data());
  CHECK(part.image.crc32 == d.tile_crc(tile.camera, tile.tile));
  CHECK(part.image.crc32 == crc32(part.image.data));
  CHECK(l.geometry.camera_index(part.image.camera_j, part.image.camera_k) == tile.camera);
  CHECK(convert::tile_rect(part.image.rect) == l.grid.rect(tile.tile));
  CHECK(part.image.encoding == l.encoding);
  CHECK(part.wire_bytes > bytes.size() + 100);  // a status line and headers came too
}

// The message of the ClientError `body` throws, and its kind.
template <class Body>
std::pair<std::string, ClientError::Kind> client_error(Body&& body) {
  try {
    body();
  } catch (const ClientError& e) {
    return {e.what(), e.kind()};
  }
  FAIL("no ClientError");
  return {};
}

TEST_CASE("every stored tile over HTTP is the one GET_IMAGE sends over the protocol") {
  Fixture f;
  for (const char* name : {"tiled", "raw"}) {
    CAPTURE(name);
    const Dataset d = Dataset::open(f.dir / name);
    const Layout l = layout_of(d);
    run_client([&](asio::io_context& io) -> asio::awaitable<void> {
      auto connection = std::make_shared<Connection>(io);
      co_await connection->open("127.0.0.1", f.server->port(), "test", "", milliseconds(5000));
      ConnectionTileSource protocol_source(*connection, name, l.geometry, l.grid);
      auto http = co_await open_http(io, options(f.server->http_port(), name), l);
      CHECK(http->version() == d.version());  // asked from GET /datasets
      for (const TileId tile : l.tiles) {
        const auto a = protocol_source.request(tile);
        const auto b = http->request(tile);
        const StoredPart over_protocol = co_await protocol_source.receive(a, milliseconds(5000));
        const StoredPart over_http = co_await http->receive(b, milliseconds(5000));
        CHECK(over_http.image == over_protocol.image);  // fields, CRC-32 and bytes
        check_part(over_http, d, l, tile);
      }
      CHECK(http->reconnects() == 0);
      CHECK(http->retried_requests() == 0);
      connection->close();
    });
  }
}

TEST_CASE("pipelining: every tile asked for before any answer is read, over 1 and 3 connections") {
  Fixture f;
  const Dataset d = Dataset::open(f.dir / "tiled");
  const Layout l = layout_of(d);
  REQUIRE(l.tiles.size() == 240);
  for (const int connections : {1, 3}) {
    CAPTURE(connections);
    run_client([&](asio::io_context& io) -> asio::awaitable<void> {
      HttpTileOptions o = options(f.server->http_port(), "tiled");
      o.connections = connections;
      o.pipeline = 16;
      auto http = co_await open_http(io, o, l);
      std::vector<TileSource::Ticket> tickets;
      for (const TileId tile : l.tiles) tickets.push_back(http->request(tile));
      // Every fifth forgotten: the answers after it still match their requests.
      for (std::size_t i = 0; i < tickets.size(); i += 5) http->forget(tickets[i]);
      // Read backwards: the last answers wait while the first arrive.
      for (std::size_t i = tickets.size(); i-- > 0;) {
        if (i % 5 == 0) continue;
        check_part(co_await http->receive(tickets[i], milliseconds(10000)), d, l, l.tiles[i]);
      }
      CHECK(!http->arrived(tickets[0]));
      // After the answers are read: arrived() and take() without waiting.
      const auto t = http->request(l.tiles[17]);
      for (int k = 0; k < 100 && !http->arrived(t); ++k) {
        asio::steady_timer pause(io);
        pause.expires_after(milliseconds(20));
        co_await pause.async_wait(asio::use_awaitable);
      }
      REQUIRE(http->arrived(t));
      check_part(http->take(t), d, l, l.tiles[17]);
      CHECK(http->reconnects() == 0);
    });
  }
}

TEST_CASE("an unknown dataset or version is a clear error") {
  Fixture f;
  const Dataset d = Dataset::open(f.dir / "tiled");
  const Layout l = layout_of(d);
  const std::string where = "127.0.0.1:" + std::to_string(f.server->http_port());
  const auto unknown = client_error([&] {
    run_client([&](asio::io_context& io) -> asio::awaitable<void> {
      co_await open_http(io, options(f.server->http_port(), "nope"), l);
    });
  });
  CHECK(unknown.first == where + " serves no dataset named nope (it serves tiled, raw)");
  CHECK(unknown.second == ClientError::Kind::kConnect);
  // A version given that the server does not have: lfserver's 404 with its reason.
  const auto stale = client_error([&] {
    run_client([&](asio::io_context& io) -> asio::awaitable<void> {
      HttpTileOptions o = options(f.server->http_port(), "tiled");
      o.version = "0123abcd";
      auto http = co_await open_http(io, o, l);
      co_await http->receive(http->request({3, 7}), milliseconds(5000));
    });
  });
  CHECK(stale.first ==
        "tile (camera 3, tile 7): HTTP 404: dataset version 0123abcd is not served "
        "here (this one is " +
            d.version() + ")");
  CHECK(stale.second == ClientError::Kind::kProtocol);
  // A server that is not there.
  const std::uint16_t closed = free_loopback_port();
  const auto absent = client_error([&] {
    run_client([&](asio::io_context& io) -> asio::awaitable<void> {
      co_await open_http(io, options(closed, "tiled"), l);
    });
  });
  CHECK(absent.first.find("cannot connect to 127.0.0.1:" + std::to_string(closed)) == 0);
  CHECK(absent.second == ClientError::Kind::kConnect);
}

TEST_CASE("a wrong access token gets the 401's text, the right one gets the tiles") {
  Fixture f({"--access-token", "sesame"});
  const Dataset d = Dataset::open(f.dir / "tiled");
  const Layout l = layout_of(d);
  const std::string where = "127.0.0.1:" + std::to_string(f.server->http_port());
  const auto at_open = client_error([&] {
    run_client([&](asio::io_context& io) -> asio::awaitable<void> {
      HttpTileOptions o = options(f.server->http_port(), "tiled");
      o.token = "open-sesame";
      co_await open_http(io, o, l);
    });
  });
  CHECK(at_open.first == "GET /datasets/ from " + where + ": HTTP 401: wrong access token");
  CHECK(at_open.second == ClientError::Kind::kConnect);
  const auto missing = client_error([&] {
    run_client([&](asio::io_context& io) -> asio::awaitable<void> {
      HttpTileOptions o = options(f.server->http_port(), "tiled");
      o.version = d.version();
      auto http = co_await open_http(io, o, l);
      co_await http->receive(http->request({0, 2}), milliseconds(5000));
    });
  });
  CHECK(missing.first ==
        "tile (camera 0, tile 2): HTTP 401: an access token is required (Authorization: Bearer)");
  run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    HttpTileOptions o = options(f.server->http_port(), "tiled");
    o.token = "sesame";
    auto http = co_await open_http(io, o, l);
    check_part(co_await http->receive(http->request({4, 5}), milliseconds(5000)), d, l, {4, 5});
  });
}

TEST_CASE("the server killed and restarted on the same ports: every request is answered") {
  Fixture f;
  const Dataset d = Dataset::open(f.dir / "tiled");
  const Layout l = layout_of(d);
  const std::uint16_t port = f.server->port(), http_port = f.server->http_port();
  run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    HttpTileOptions o = options(http_port, "tiled");
    o.connections = 2;
    o.pipeline = 8;
    o.reconnect.max_attempts = 100;
    o.reconnect.initial_delay = milliseconds(10);
    o.reconnect.max_delay = milliseconds(100);
    auto http = co_await open_http(io, o, l);
    // Three passes over every tile, 32 in flight; the server dies after the first 100 answers.
    std::deque<std::pair<TileSource::Ticket, TileId>> in_flight;
    std::size_t next = 0, answered = 0;
    const std::size_t total = 3 * l.tiles.size();
    while (answered < total) {
      while (next < total && in_flight.size() < 32) {
        const TileId tile = l.tiles[next++ % l.tiles.size()];
        in_flight.emplace_back(http->request(tile), tile);
      }
      const auto [ticket, tile] = in_flight.front();
      in_flight.pop_front();
      check_part(co_await http->receive(ticket, milliseconds(10000)), d, l, tile);
      if (++answered == 100) {
        // Blocks this thread: the connections find the old server gone when it runs again.
        f.server->stop(9);
        f.server = std::make_unique<testing::ServerProcess>(
            f.dir.path(),
            f.args({"--port", std::to_string(port), "--http-port", std::to_string(http_port)}));
        REQUIRE(f.server->http_port() == http_port);
      }
    }
    CHECK(answered == total);
    CHECK(http->reconnects() >= 1);
    CHECK(http->retried_requests() >= 1);  // 32 were in flight when it died
  });
}

TEST_CASE("without reconnect attempts, a lost server fails the requests in flight (kClosed)") {
  Fixture f;
  const Dataset d = Dataset::open(f.dir / "tiled");
  const Layout l = layout_of(d);
  const auto lost = client_error([&] {
    run_client([&](asio::io_context& io) -> asio::awaitable<void> {
      auto http = co_await open_http(io, options(f.server->http_port(), "tiled"), l);
      check_part(co_await http->receive(http->request({1, 1}), milliseconds(5000)), d, l, {1, 1});
      f.server->stop(9);
      co_await http->receive(http->request({1, 2}), milliseconds(5000));
    });
  });
  CHECK(lost.second == ClientError::Kind::kClosed);
  CHECK(lost.first.find("lost") != std::string::npos);
}

// The count of HTTP requests an lfserver with one loop has answered, from its /metrics.
double http_requests(std::uint16_t port) {
  const std::string text = testing::http_get(port, "/metrics").body();
  const std::string key = "lfserver_http_requests_total{loop=\"0\"} ";
  const std::size_t at = text.find(key);
  REQUIRE(at != std::string::npos);
  return std::stod(text.substr(at + key.size()));
}

TEST_CASE("through a real nginx cache: the same bytes, and a second pass from the cache") {
  const fs::path nginx = testing::required_program("nginx");
  if (nginx.empty()) return;
  Fixture f;
  const Dataset d = Dataset::open(f.dir / "tiled");
  const Layout l = layout_of(d);
  testing::NginxCache cache(nginx, f.dir / "nginx", f.server->http_port());
  double before = 0;
  run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    HttpTileOptions o = options(cache.port(), "tiled");
    o.connections = 2;
    auto http = co_await open_http(io, o, l);
    CHECK(http->version() == d.version());  // GET /datasets through the cache
    for (int pass = 0; pass < 2; ++pass) {
      CAPTURE(pass);
      if (pass == 1) before = http_requests(f.server->http_port());
      std::vector<TileSource::Ticket> tickets;
      for (const TileId tile : l.tiles) tickets.push_back(http->request(tile));
      for (std::size_t i = 0; i < tickets.size(); ++i)
        check_part(co_await http->receive(tickets[i], milliseconds(10000)), d, l, l.tiles[i]);
    }
  });
  // The second pass never reached lfserver: only the metrics request that read `before` did.
  CHECK(http_requests(f.server->http_port()) == before + 1);
  const auto hit =
      testing::http_get(cache.port(), convert::tile_url_path("tiled", l.geometry, l.grid, {2, 3}) +
                                          "?v=" + d.version());
  CHECK(hit["X-Cache-Status"] == "HIT");
}

}  // namespace
}  // namespace lf::client
