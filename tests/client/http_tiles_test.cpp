// HttpTileSource against a real lfserver's HTTP listener on loopback, and through a real nginx
// cache running configs/nginx-tile-cache.conf.
#include "client/http_tiles.h"

#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <deque>
#include <functional>
#include <thread>

#include "common/crc32.h"
#include "convert/convert.h"
#include "dataset/dataset.h"
#include "testing/front_harness.h"
#include "testing/run_client.h"
#include "testing/server_harness.h"

namespace lf::client {
namespace {

namespace asio = boost::asio;
namespace fs = std::filesystem;
namespace proto = protocol;
using std::chrono::milliseconds;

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
    testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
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
    testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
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
    testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
      co_await open_http(io, options(f.server->http_port(), "nope"), l);
    });
  });
  CHECK(unknown.first == where + " serves no dataset named nope (it serves tiled, raw)");
  CHECK(unknown.second == ClientError::Kind::kConnect);
  // A version given that the server does not have: lfserver's 404 with its reason.
  const auto stale = client_error([&] {
    testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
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
    testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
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
    testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
      HttpTileOptions o = options(f.server->http_port(), "tiled");
      o.token = "open-sesame";
      co_await open_http(io, o, l);
    });
  });
  CHECK(at_open.first == "GET /datasets/ from " + where + ": HTTP 401: wrong access token");
  CHECK(at_open.second == ClientError::Kind::kConnect);
  const auto missing = client_error([&] {
    testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
      HttpTileOptions o = options(f.server->http_port(), "tiled");
      o.version = d.version();
      auto http = co_await open_http(io, o, l);
      co_await http->receive(http->request({0, 2}), milliseconds(5000));
    });
  });
  CHECK(missing.first ==
        "tile (camera 0, tile 2): HTTP 401: an access token is required (Authorization: Bearer)");
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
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
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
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
    testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
      auto http = co_await open_http(io, options(f.server->http_port(), "tiled"), l);
      check_part(co_await http->receive(http->request({1, 1}), milliseconds(5000)), d, l, {1, 1});
      f.server->stop(9);
      co_await http->receive(http->request({1, 2}), milliseconds(5000));
    });
  });
  CHECK(lost.second == ClientError::Kind::kClosed);
  CHECK(lost.first.find("lost") != std::string::npos);
}

// ---- Against a scripted HTTP server --------------------------------------------------------

// An HTTP server on a loopback port that does what a test says: it accepts connections one after
// another and hands each to `serve` (with its index), on a thread of its own.
class ScriptedServer {
 public:
  using Serve = std::function<void(int fd, int connection)>;
  explicit ScriptedServer(Serve serve) : serve_(std::move(serve)) {
    listener_ = ::socket(AF_INET, SOCK_STREAM, 0);
    REQUIRE(listener_ >= 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    REQUIRE(::bind(listener_, reinterpret_cast<sockaddr*>(&address), sizeof address) == 0);
    REQUIRE(::listen(listener_, 8) == 0);
    socklen_t size = sizeof address;
    REQUIRE(::getsockname(listener_, reinterpret_cast<sockaddr*>(&address), &size) == 0);
    port_ = ntohs(address.sin_port);
    thread_ = std::thread([this] {
      for (int connection = 0; !stop_; ++connection) {
        pollfd p{listener_, POLLIN, 0};
        if (::poll(&p, 1, 50) <= 0) {
          --connection;
          continue;
        }
        const int fd = ::accept(listener_, nullptr, nullptr);
        if (fd < 0) continue;
        serve_(fd, connection);
        ::close(fd);
      }
    });
  }
  ~ScriptedServer() {
    stop_ = true;
    thread_.join();
    ::close(listener_);
  }
  std::uint16_t port() const { return port_; }
  bool stopping() const { return stop_; }

 private:
  Serve serve_;
  int listener_ = -1;
  std::uint16_t port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// The targets of the next `count` requests on `fd` (fewer if it closes or 5 s pass), all read
// before returning.
std::vector<std::string> read_requests(int fd, std::size_t count) {
  std::string data;
  std::vector<std::string> targets;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (targets.size() < count && std::chrono::steady_clock::now() < deadline) {
    for (std::size_t end; targets.size() < count && (end = data.find("\r\n\r\n")) != data.npos;) {
      const std::size_t space = data.find(' ');
      targets.push_back(data.substr(space + 1, data.find(' ', space + 1) - space - 1));
      data.erase(0, end + 4);
    }
    if (targets.size() == count) break;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    char buffer[4096];
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n <= 0) break;
    data.append(buffer, static_cast<std::size_t>(n));
  }
  return targets;
}

void write_all(int fd, const std::string& text) {
  for (std::size_t at = 0; at < text.size();) {
    const ssize_t n = ::write(fd, text.data() + at, text.size() - at);
    if (n <= 0) return;
    at += static_cast<std::size_t>(n);
  }
}

// A 200 answer with `body` and the ETag of its CRC-32 and version "v1", plus `extra` fields.
std::string tile_answer(const std::string& body, const std::string& extra = "") {
  char etag[32];
  std::snprintf(etag, sizeof etag, "\"%08x-v1\"",
                crc32({reinterpret_cast<const std::uint8_t*>(body.data()), body.size()}));
  return "HTTP/1.1 200 OK\r\nETag: " + std::string(etag) +
         "\r\nContent-Length: " + std::to_string(body.size()) + "\r\n" + extra + "\r\n" + body;
}

// A 5x4-camera, 64x48 px layout in 16 px tiles (12 per image), like the tiled test dataset.
Layout scripted_layout(proto::ImageEncoding encoding) {
  SlabGeometry g;
  g.cameras_u = 5;
  g.cameras_v = 4;
  g.image_width = 64;
  g.image_height = 48;
  Layout l{g, TileGrid(64, 48, 16), encoding, {}};
  for (int camera = 0; camera < g.camera_count(); ++camera) {
    for (int tile = 0; tile < l.grid.count(); ++tile) l.tiles.push_back({camera, tile});
  }
  return l;
}

HttpTileOptions scripted_options(std::uint16_t port) {
  HttpTileOptions o = options(port, "d");
  o.version = "v1";
  return o;
}

TEST_CASE("pipelining: the server has all 16 requests before it answers any, matched in order") {
  std::size_t seen = 0;
  ScriptedServer server([&](int fd, int) {
    const std::vector<std::string> targets = read_requests(fd, 16);
    seen = targets.size();
    // Each answer's body is its request's target, all in one write.
    std::string answers;
    for (const std::string& t : targets) answers += tile_answer(t);
    write_all(fd, answers);
    read_requests(fd, 1);  // until the client goes
  });
  const Layout l = scripted_layout(proto::ImageEncoding::kJpeg);
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    HttpTileOptions o = scripted_options(server.port());
    o.pipeline = 16;
    auto http = co_await open_http(io, o, l);
    std::vector<TileSource::Ticket> tickets;
    for (int i = 0; i < 16; ++i) tickets.push_back(http->request(l.tiles[i * 7]));
    for (int i = 0; i < 16; ++i) {
      const StoredPart part = co_await http->receive(tickets[i], milliseconds(5000));
      const std::string body(part.bytes.begin(), part.bytes.end());
      CHECK(body == convert::tile_url_path("d", l.geometry, l.grid, l.tiles[i * 7]) + "?v=v1");
      CHECK(part.image.crc32 == crc32(part.image.data));
    }
    http->close();
  });
  CHECK(seen == 16);
}

TEST_CASE("answers without a usable ETag, or raw tiles of the wrong size, are protocol errors") {
  ScriptedServer server([&](int fd, int) {
    const std::size_t n = read_requests(fd, 4).size();
    std::string answers = "HTTP/1.1 200 OK\r\nContent-Length: 2\r\n\r\nab";
    answers += "HTTP/1.1 200 OK\r\nETag: W/\"1234\"\r\nContent-Length: 2\r\n\r\nab";
    answers += "HTTP/1.1 200 OK\r\nETag: \"0badc0de-v2\"\r\nContent-Length: 2\r\n\r\nab";
    answers += tile_answer(std::string(16 * 16 * 3 - 1, 'x'));
    if (n == 4) write_all(fd, answers);
    read_requests(fd, 1);
  });
  const Layout l = scripted_layout(proto::ImageEncoding::kRaw);
  std::vector<std::string> errors;
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    auto http = co_await open_http(io, scripted_options(server.port()), l);
    std::vector<TileSource::Ticket> tickets;
    for (int i = 0; i < 4; ++i) tickets.push_back(http->request({i, 5}));
    for (const auto t : tickets) {
      try {
        co_await http->receive(t, milliseconds(5000));
        errors.push_back("no error");
      } catch (const ClientError& e) {
        errors.push_back(e.what());
        CHECK(e.kind() == ClientError::Kind::kProtocol);
      }
    }
    http->close();
  });
  REQUIRE(errors.size() == 4);
  CHECK(errors[0] == "tile (camera 0, tile 5): the answer has no ETag");
  CHECK(errors[1] ==
        "tile (camera 1, tile 5): unparseable ETag W/\"1234\" (not \"CCCCCCCC-VERSION\")");
  CHECK(errors[2] == "tile (camera 2, tile 5): the ETag \"0badc0de-v2\" is not of version v1");
  CHECK(errors[3] == "tile (camera 3, tile 5): a raw tile of 16x16 pixels has 768 bytes, not 767");
}

TEST_CASE("Connection: close part-way through a pipeline: the rest go again on a new connection") {
  std::vector<std::size_t> requests_seen;
  ScriptedServer server([&](int fd, int connection) {
    const std::vector<std::string> targets = read_requests(fd, connection == 0 ? 5 : 3);
    requests_seen.push_back(targets.size());
    if (connection == 0 && targets.size() == 5) {
      // Two answered, the second ending the connection; three left unanswered.
      write_all(fd, tile_answer(targets[0]) + tile_answer(targets[1], "Connection: close\r\n"));
      return;
    }
    std::string answers;
    for (const std::string& t : targets) answers += tile_answer(t);
    write_all(fd, answers);
    read_requests(fd, 1);
  });
  const Layout l = scripted_layout(proto::ImageEncoding::kJpeg);
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    HttpTileOptions o = scripted_options(server.port());
    o.reconnect.max_attempts = 0;  // the server's orderly close is not a loss
    auto http = co_await open_http(io, o, l);
    std::vector<TileSource::Ticket> tickets;
    for (int i = 0; i < 5; ++i) tickets.push_back(http->request(l.tiles[i]));
    for (int i = 0; i < 5; ++i) {
      const StoredPart part = co_await http->receive(tickets[i], milliseconds(5000));
      CHECK(std::string(part.bytes.begin(), part.bytes.end()) ==
            convert::tile_url_path("d", l.geometry, l.grid, l.tiles[i]) + "?v=v1");
    }
    CHECK(http->reconnects() == 1);
    CHECK(http->retried_requests() == 3);
    http->close();
  });
  CHECK(requests_seen == std::vector<std::size_t>{5, 3});
}

TEST_CASE("no answer within the timeout is kTimeout, naming the tile") {
  ScriptedServer server([&](int fd, int) {
    read_requests(fd, 1);
    while (!server.stopping() && !read_requests(fd, 1).empty()) {
    }
  });
  const Layout l = scripted_layout(proto::ImageEncoding::kJpeg);
  const auto late = client_error([&] {
    testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
      auto http = co_await open_http(io, scripted_options(server.port()), l);
      co_await http->receive(http->request({6, 2}), milliseconds(300));
    });
  });
  CHECK(late.first == "tile (camera 6, tile 2): no answer within 300 ms");
  CHECK(late.second == ClientError::Kind::kTimeout);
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
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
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
