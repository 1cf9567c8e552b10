// The HTTP listener: its routes as pure functions, then a real lfserver answering plain HTTP
// clients (static files, error statuses, limits) and WebSocket clients (the protocol unchanged,
// the same answers as over TCP, and every refusal clear while others keep being served).
#include <sys/socket.h>
#include <sys/time.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <csignal>
#include <map>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "common/crc32.h"
#include "common/error.h"
#include "common/file_io.h"
#include "convert/convert.h"
#include "server/http_routes.h"
#include "server/static_files.h"
#include "testing/server_harness.h"

namespace lf {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace proto = protocol;
using server::HttpRequest;
using server::HttpResponse;
using testing::as;

// A web root with a page, a module, a nested data file and a file of no known type.
void write_web_root(const std::filesystem::path& root) {
  std::filesystem::create_directories(root / "paths");
  write_file_atomic(root / "index.html", std::string_view("<!doctype html><title>t</title>"));
  write_file_atomic(root / "app.js", std::string_view("export const x = 1;\n"));
  write_file_atomic(root / "paths" / "thesis.csv", std::string_view("0, 0, 0, 4\n"));
  write_file_atomic(root / "blob.bin", std::string_view("\x01\x02"));
}

HttpRequest request(http::verb verb, const std::string& target) {
  HttpRequest r(verb, target, 11);
  r.set(http::field::host, "127.0.0.1:8080");
  return r;
}

TEST_CASE("static files: types, tags, conditional and HEAD requests, and nothing else") {
  testing::TempDir dir;
  write_web_root(dir.path());
  const server::StaticFiles files = server::StaticFiles::load(dir.path());
  CHECK(files.count() == 4);
  REQUIRE(files.find("/paths/thesis.csv") != nullptr);
  CHECK(files.find("/paths/thesis.csv")->content_type == "text/csv; charset=utf-8");
  CHECK(files.find("/app.js")->content_type == "text/javascript; charset=utf-8");
  CHECK(files.find("/blob.bin")->content_type == "application/octet-stream");

  const HttpResponse page = server::answer(request(http::verb::get, "/"), files, "lfserver");
  CHECK(page.result() == http::status::ok);
  CHECK(page[http::field::content_type] == "text/html; charset=utf-8");
  CHECK(page.body() == "<!doctype html><title>t</title>");
  CHECK(page[http::field::cache_control] == "no-cache");
  const std::string etag(page[http::field::etag]);
  CHECK(etag.size() > 2);
  CHECK(etag.front() == '"');
  // The same file under its name and with a query; another file has another tag.
  CHECK(server::answer(request(http::verb::get, "/index.html?v=2"), files, "x").body() ==
        page.body());
  CHECK(server::answer(request(http::verb::get, "/app.js"), files, "x")[http::field::etag] != etag);

  HttpRequest again = request(http::verb::get, "/");
  again.set(http::field::if_none_match, etag);
  const HttpResponse unchanged = server::answer(again, files, "x");
  CHECK(unchanged.result() == http::status::not_modified);
  CHECK(unchanged.body().empty());

  const HttpResponse head = server::answer(request(http::verb::head, "/app.js"), files, "x");
  CHECK(head.result() == http::status::ok);
  CHECK(head.body().empty());
  CHECK(head[http::field::content_length] == "20");
}

TEST_CASE("static files: missing files, other methods, the WebSocket path and escapes") {
  testing::TempDir dir;
  write_web_root(dir.path());
  const server::StaticFiles files = server::StaticFiles::load(dir.path());
  const auto status = [&](http::verb verb, const std::string& target) {
    return server::answer(request(verb, target), files, "x").result();
  };
  CHECK(status(http::verb::get, "/nope.html") == http::status::not_found);
  CHECK(status(http::verb::get, "/../secret.txt") == http::status::not_found);
  CHECK(status(http::verb::get, "/paths/../index.html") == http::status::not_found);
  CHECK(status(http::verb::get, "/ws") == http::status::upgrade_required);
  const HttpResponse post = server::answer(request(http::verb::post, "/"), files, "x");
  CHECK(post.result() == http::status::method_not_allowed);
  CHECK(post[http::field::allow] == "GET, HEAD");
  CHECK(post.body() == "POST is not allowed here\n");
  CHECK_THROWS_WITH_AS(server::StaticFiles::load(dir / "missing"),
                       doctest::Contains("is not a directory"), Error);
}

TEST_CASE("WebSocket origins: the page's own, listed ones, any, and no browser at all") {
  HttpRequest r = request(http::verb::get, "/ws");
  CHECK(server::origin_refusal(r, {}).empty());  // no Origin: not a browser
  r.set(http::field::origin, "http://127.0.0.1:8080");
  CHECK(server::origin_refusal(r, {}).empty());
  r.set(http::field::origin, "http://evil.example");
  CHECK(server::origin_refusal(r, {}) ==
        "origin http://evil.example is not this server's (http://127.0.0.1:8080); list it in "
        "--allowed-origin");
  CHECK(server::origin_refusal(r, {"http://evil.example"}).empty());
  CHECK(server::origin_refusal(r, {"*"}).empty());
  CHECK(server::origin_refusal(r, {"http://good.example"}) ==
        "origin http://evil.example is not among the allowed origins");
  // Served over TLS, the page's own origin is https.
  r.set(http::field::origin, "https://127.0.0.1:8080");
  CHECK(server::origin_refusal(r, {}, true).empty());
  CHECK(!server::origin_refusal(r, {}).empty());
}

// ---- Against a real server -------------------------------------------------------------

struct Fixture {
  testing::TempDir dir;
  std::unique_ptr<testing::ServerProcess> server;
  explicit Fixture(std::vector<std::string> extra = {}) {
    testing::write_test_datasets(dir.path());
    write_web_root(dir / "web");
    std::vector<std::string> args = {"--dataset",           (dir / "tiled").string(),
                                     "--dataset",           (dir / "raw").string(),
                                     "--http-port",         "0",
                                     "--web-root",          (dir / "web").string(),
                                     "--max-request-bytes", "4096"};
    args.insert(args.end(), extra.begin(), extra.end());
    server = std::make_unique<testing::ServerProcess>(dir.path(), args);
  }
};

// Bounds every blocking read of a test's socket, so a server that never answers fails the test.
void bound_reads(asio::ip::tcp::socket& socket) {
  const timeval timeout{10, 0};
  ::setsockopt(socket.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
}

asio::ip::tcp::endpoint loopback(std::uint16_t port) {
  return {asio::ip::address_v4::loopback(), port};
}

// One HTTP exchange on a fresh connection.
http::response<http::string_body> fetch(std::uint16_t port, HttpRequest r) {
  asio::io_context io;
  asio::ip::tcp::socket socket(io);
  socket.connect(loopback(port));
  bound_reads(socket);
  r.prepare_payload();
  http::write(socket, r);
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  parser.skip(r.method() == http::verb::head);  // a HEAD's answer has a length but no body
  http::read(socket, buffer, parser);
  return parser.release();
}

// A WebSocket client speaking the protocol: one frame per binary message.
class WsClient {
 public:
  explicit WsClient(std::uint16_t port, const std::string& origin = "") : ws_(io_) {
    ws_.next_layer().connect(loopback(port));
    bound_reads(ws_.next_layer());
    ws_.set_option(websocket::stream_base::decorator([origin](websocket::request_type& r) {
      if (!origin.empty()) r.set(http::field::origin, origin);
    }));
    ws_.handshake(response_, "127.0.0.1:" + std::to_string(port), "/ws", error_);
    ws_.binary(true);
  }
  const beast::error_code& error() const { return error_; }

  void send_bytes(const std::vector<std::uint8_t>& bytes, bool binary = true) {
    ws_.binary(binary);
    ws_.write(asio::buffer(bytes));
    ws_.binary(true);
  }
  void send(std::uint32_t id, const proto::Message& m, std::uint16_t flags = 0) {
    send_bytes(proto::encode_frame(id, m, flags));
  }
  // The next message as a decoded frame; nothing once the server has closed.
  std::optional<testing::Reply> receive() {
    beast::flat_buffer buffer;
    beast::error_code ec;
    ws_.read(buffer, ec);
    if (ec) return std::nullopt;
    testing::Reply r;
    const auto* bytes = static_cast<const std::uint8_t*>(buffer.data().data());
    REQUIRE(proto::parse_header(std::span(bytes, buffer.size()), r.header) ==
            proto::HeaderStatus::kOk);
    REQUIRE(buffer.size() == proto::kHeaderBytes + r.header.payload_length);
    r.payload.assign(bytes + proto::kHeaderBytes, bytes + buffer.size());
    proto::Decoded d = proto::decode_payload(r.header, r.payload);
    r.ok = d.ok;
    r.message = std::move(d.message);
    return r;
  }
  proto::Welcome hello(const std::string& token = "") {
    send(1, proto::Hello{.client_name = "http_test", .access_token = token});
    const auto r = receive();
    REQUIRE(r);
    return as<proto::Welcome>(*r);
  }
  // True once the server has closed the WebSocket (after any messages still in flight).
  bool closed_by_server() {
    while (receive()) {
    }
    return true;
  }

 private:
  asio::io_context io_;
  websocket::stream<asio::ip::tcp::socket> ws_;
  websocket::response_type response_;
  beast::error_code error_;
};

TEST_CASE("a real server's HTTP listener: files, statuses and limits") {
  Fixture f;
  const std::uint16_t port = f.server->http_port();
  const auto page = fetch(port, request(http::verb::get, "/"));
  CHECK(page.result() == http::status::ok);
  CHECK(page.body() == "<!doctype html><title>t</title>");
  CHECK(page[http::field::server] == "lfserver");
  CHECK(fetch(port, request(http::verb::get, "/paths/thesis.csv")).body() == "0, 0, 0, 4\n");
  CHECK(fetch(port, request(http::verb::get, "/nope")).result() == http::status::not_found);
  CHECK(fetch(port, request(http::verb::delete_, "/")).result() ==
        http::status::method_not_allowed);

  // Bodies and heads beyond the limit (16 KiB by default) are refused without reading on.
  HttpRequest big = request(http::verb::post, "/");
  big.body() = std::string(20000, 'x');
  const auto too_big = fetch(port, big);
  CHECK(too_big.result() == http::status::payload_too_large);
  CHECK(too_big.body() == "requests are limited to 16384 bytes\n");
  HttpRequest long_head = request(http::verb::get, "/");
  long_head.set("X-Padding", std::string(20000, 'y'));
  CHECK(fetch(port, long_head).result() == http::status::request_header_fields_too_large);

  // Keep-alive: several requests on one connection.
  asio::io_context io;
  asio::ip::tcp::socket socket(io);
  socket.connect(loopback(port));
  bound_reads(socket);
  beast::flat_buffer buffer;
  for (int i = 0; i < 3; ++i) {
    http::write(socket, request(http::verb::get, "/app.js"));
    http::response<http::string_body> r;
    http::read(socket, buffer, r);
    CHECK(r.result() == http::status::ok);
    CHECK(r.body() == "export const x = 1;\n");
  }
}

// Requests as one string, written at once: the server has them all before it answers any.
std::string pipelined(const std::vector<HttpRequest>& requests) {
  std::string bytes;
  for (HttpRequest r : requests) {
    r.prepare_payload();
    std::ostringstream text;
    text << r;
    bytes += text.str();
  }
  return bytes;
}

TEST_CASE("pipelined HTTP requests are all answered, in order, up to a close or a bad request") {
  Fixture f;
  const std::uint16_t port = f.server->http_port();
  const auto connect = [&](asio::io_context& io) {
    asio::ip::tcp::socket socket(io);
    socket.connect(loopback(port));
    bound_reads(socket);
    return socket;
  };
  const std::vector<std::pair<std::string, std::string>> files{
      {"/app.js", "export const x = 1;\n"},
      {"/", "<!doctype html><title>t</title>"},
      {"/paths/thesis.csv", "0, 0, 0, 4\n"}};

  // Forty requests in one write, answered in the order asked, each with its own body.
  asio::io_context io;
  auto socket = connect(io);
  std::vector<HttpRequest> many;
  for (int i = 0; i < 40; ++i) many.push_back(request(http::verb::get, files[i % 3].first));
  many.push_back(request(http::verb::get, "/nope"));
  asio::write(socket, asio::buffer(pipelined(many)));
  beast::flat_buffer buffer;
  for (int i = 0; i < 40; ++i) {
    CAPTURE(i);
    http::response<http::string_body> r;
    http::read(socket, buffer, r);
    CHECK(r.result() == http::status::ok);
    CHECK(r.body() == files[i % 3].second);
  }
  http::response<http::string_body> missing;
  http::read(socket, buffer, missing);
  CHECK(missing.result() == http::status::not_found);
  // The connection is still open for more.
  http::write(socket, request(http::verb::get, "/app.js"));
  http::response<http::string_body> again;
  http::read(socket, buffer, again);
  CHECK(again.body() == files[0].second);

  // "Connection: close" part-way: the requests before it and it are answered, then the server
  // closes; what came after is not answered.
  auto closing = connect(io);
  HttpRequest last = request(http::verb::get, "/");
  last.keep_alive(false);
  asio::write(closing, asio::buffer(pipelined({request(http::verb::get, "/app.js"), last,
                                               request(http::verb::get, "/app.js")})));
  beast::flat_buffer closing_buffer;
  http::response<http::string_body> first, second, third;
  http::read(closing, closing_buffer, first);
  CHECK(first.body() == files[0].second);
  http::read(closing, closing_buffer, second);
  CHECK(second.body() == files[1].second);
  CHECK_FALSE(second.keep_alive());
  beast::error_code ec;
  http::read(closing, closing_buffer, third, ec);
  CHECK(ec == http::error::end_of_stream);

  // A malformed request after good ones: those are answered, then a 400 names the fault and the
  // server closes.
  auto bad = connect(io);
  asio::write(bad, asio::buffer(pipelined({request(http::verb::get, "/app.js")}) +
                                "GET / HTTP/1.1\r\nHost: x\r\nBad Header\r\n\r\n"));
  beast::flat_buffer bad_buffer;
  http::response<http::string_body> good, refused, after;
  http::read(bad, bad_buffer, good);
  CHECK(good.body() == files[0].second);
  http::read(bad, bad_buffer, refused);
  CHECK(refused.result() == http::status::bad_request);
  CHECK(refused.body().find("malformed request") != std::string::npos);
  http::read(bad, bad_buffer, after, ec);
  CHECK(ec == http::error::end_of_stream);
}

TEST_CASE("the protocol over the WebSocket answers as it does over TCP") {
  Fixture f;
  WsClient ws(f.server->http_port());
  REQUIRE_MESSAGE(!ws.error(), ws.error().message());
  testing::Connection tcp(f.server->port());
  CHECK(ws.hello() == tcp.hello());

  // Metadata, a stored tile, a cut image and a rendered frame: the same bytes both ways.
  const std::vector<proto::Message> requests = {
      proto::GetMetadata{"tiled"},
      proto::GetImage{"tiled", 1, 2, {16, 16, 16, 16}, proto::WantedEncoding::kStored},
      proto::GetImage{"raw", 2, 1, {3, 4, 10, 7}, proto::WantedEncoding::kRaw},
      proto::Render{.dataset = "raw",
                    .eye = {0.1, -0.05, 5},
                    .look_at = {0, 0, -3},
                    .fov_y_degrees = 20,
                    .width = 24,
                    .height = 16,
                    .scheme = 3},
  };
  std::uint32_t id = 10;
  for (const proto::Message& m : requests) {
    CAPTURE(proto::name_of(proto::type_of(m)));
    ws.send(id, m, proto::kFlagFrameChecksum);
    tcp.send(id, m, proto::kFlagFrameChecksum);
    const auto a = ws.receive();
    const auto b = tcp.receive();
    REQUIRE(a);
    REQUIRE(b);
    CHECK(a->header.request_id == id);
    CHECK(a->header.type == b->header.type);
    if (const auto* frame = std::get_if<proto::Frame>(&a->message)) {
      // Timings differ; the pixels may not.
      const auto& other = as<proto::Frame>(*b);
      CHECK(frame->crc32 == other.crc32);
      CHECK(
          std::equal(frame->data.begin(), frame->data.end(), other.data.begin(), other.data.end()));
    } else {
      CHECK(a->payload == b->payload);
    }
    ++id;
  }

  // BYE: its answer is the last message, then the server closes.
  ws.send(99, proto::Bye{});
  const auto bye = ws.receive();
  REQUIRE(bye);
  CHECK(bye->header.type == proto::Bye::kType);
  CHECK(ws.closed_by_server());
}

TEST_CASE("WebSocket refusals are clear and cost only the client that earned them") {
  Fixture f({"--access-token", "sesame"});
  const std::uint16_t port = f.server->http_port();

  SUBCASE("an origin that is not the page's") {
    WsClient c(port, "http://evil.example");
    CHECK(c.error() == websocket::error::upgrade_declined);
    // What the refusal says, seen as plain HTTP.
    HttpRequest upgrade = request(http::verb::get, "/ws");
    upgrade.set(http::field::connection, "Upgrade");
    upgrade.set(http::field::upgrade, "websocket");
    upgrade.set(http::field::sec_websocket_version, "13");
    upgrade.set(http::field::sec_websocket_key, "dGhlIHNhbXBsZSBub25jZQ==");
    upgrade.set(http::field::origin, "http://evil.example");
    const auto refused = fetch(port, upgrade);
    CHECK(refused.result() == http::status::forbidden);
    CHECK(refused.body() ==
          "origin http://evil.example is not this server's (http://127.0.0.1:8080); list it in "
          "--allowed-origin\n");
  }
  SUBCASE("the page's own origin is welcome") {
    WsClient c(port, "http://127.0.0.1:" + std::to_string(port));
    REQUIRE_FALSE(c.error());
    c.hello("sesame");
  }
  SUBCASE("a wrong token") {
    WsClient c(port);
    c.send(1, proto::Hello{.client_name = "http_test", .access_token = "open"});
    const auto r = c.receive();
    REQUIRE(r);
    CHECK(as<proto::ErrorReply>(*r).code == proto::ErrorCode::kUnauthorized);
    CHECK(c.closed_by_server());
  }
  SUBCASE("a frame over the request limit") {
    WsClient c(port);
    c.hello("sesame");
    std::vector<std::uint8_t> bytes;
    proto::append_header(bytes, proto::Render::kType, 5, 10000);  // the limit is 4096
    bytes.resize(bytes.size() + 10000, 0);
    c.send_bytes(bytes);
    const auto r = c.receive();
    REQUIRE(r);
    CHECK(r->header.request_id == 5);
    CHECK(as<proto::ErrorReply>(*r).code == proto::ErrorCode::kFrameTooLarge);
    CHECK(as<proto::ErrorReply>(*r).message == "payload of 10000 bytes exceeds the limit of 4096");
    CHECK(c.closed_by_server());
  }
  SUBCASE("a message that is not exactly one frame") {
    WsClient c(port);
    c.hello("sesame");
    std::vector<std::uint8_t> two = proto::encode_frame(6, proto::Ping{1});
    const std::vector<std::uint8_t> second = proto::encode_frame(7, proto::Ping{2});
    two.insert(two.end(), second.begin(), second.end());
    c.send_bytes(two);
    const auto r = c.receive();
    REQUIRE(r);
    CHECK(as<proto::ErrorReply>(*r).code == proto::ErrorCode::kMalformed);
    CHECK(as<proto::ErrorReply>(*r).message ==
          "a WebSocket message of 48 bytes is not exactly one protocol frame");
    CHECK(c.closed_by_server());
  }
  SUBCASE("a text message") {
    WsClient c(port);
    c.hello("sesame");
    c.send_bytes(proto::encode_frame(8, proto::Ping{3}), false);
    const auto r = c.receive();
    REQUIRE(r);
    CHECK(as<proto::ErrorReply>(*r).code == proto::ErrorCode::kMalformed);
    CHECK(c.closed_by_server());
  }
  // Whatever the last client did, the next one is served.
  WsClient next(port);
  REQUIRE_FALSE(next.error());
  next.hello("sesame");
  next.send(2, proto::Ping{77});
  const auto pong = next.receive();
  REQUIRE(pong);
  CHECK(as<proto::Pong>(*pong).payload == 77);
}

TEST_CASE("HTTP and protocol connections share the connection limit; the server stops cleanly") {
  Fixture f({"--max-connections", "1"});
  WsClient first(f.server->http_port());
  REQUIRE_FALSE(first.error());
  first.hello();
  const auto refused = fetch(f.server->http_port(), request(http::verb::get, "/"));
  CHECK(refused.result() == http::status::service_unavailable);
  CHECK(refused.body() == "too many connections (limit 1)\n");
  // SIGTERM with a WebSocket open: it is closed after its replies, and the server exits 0.
  CHECK(f.server->stop(SIGTERM) == 0);
  CHECK(first.closed_by_server());
}

// ---- Tiles over HTTP, and the metrics --------------------------------------------------

HttpRequest with_token(HttpRequest r, const std::string& token) {
  r.set(http::field::authorization, "Bearer " + token);
  return r;
}

TEST_CASE("tiles over HTTP: the stored bytes at stable URLs, cacheable, ranges, clear 404s") {
  Fixture f;
  const std::uint16_t port = f.server->http_port();
  testing::Connection tcp(f.server->port());
  tcp.hello();
  const std::string path = convert::tile_url_path("tiled", 1, 2, 1, 3);
  CHECK(path == "/datasets/tiled/cameras/1/2/tiles/1/3");
  CHECK(convert::tile_url_path("a b/\xc3\xa9~", 0, 1, 2, 3) ==
        "/datasets/a%20b%2F%C3%A9~/cameras/0/1/tiles/2/3");

  // The same bytes the protocol sends for that tile (row 1, column 3: pixels (48, 16)).
  tcp.send(5, proto::GetImage{"tiled", 1, 2, {48, 16, 16, 16}, proto::WantedEncoding::kStored});
  const auto image = tcp.receive();
  REQUIRE(image);
  const auto& stored = as<proto::ImageData>(*image);
  const auto tile = fetch(port, request(http::verb::get, path));
  REQUIRE(tile.result() == http::status::ok);
  CHECK(tile[http::field::content_type] == "image/jpeg");
  CHECK(tile.body() == std::string(stored.data.begin(), stored.data.end()));
  CHECK(tile["X-Lightfield-Rect"] == "48,16,16,16");
  CHECK(tile["X-Lightfield-CRC32"] == fmt::format("{:08x}", stored.crc32));
  CHECK(tile[http::field::cache_control] == "public, max-age=31536000, immutable");
  CHECK(tile[http::field::accept_ranges] == "bytes");
  const std::string etag(tile[http::field::etag]);

  // The manifest names the version the tag carries; the tag is the tile's CRC and that version.
  const auto manifest = fetch(port, request(http::verb::get, "/datasets/tiled/manifest.json"));
  REQUIRE(manifest.result() == http::status::ok);
  CHECK(manifest[http::field::cache_control] == "no-cache");
  const std::string version(manifest[http::field::etag].substr(1, 8));
  CHECK(etag == fmt::format("\"{:08x}-{}\"", stored.crc32, version));
  CHECK(crc32({reinterpret_cast<const std::uint8_t*>(manifest.body().data()),
               manifest.body().size()}) == std::stoul(version, nullptr, 16));
  const auto list = fetch(port, request(http::verb::get, "/datasets"));
  CHECK(fetch(port, request(http::verb::get, "/datasets/")).body() == list.body());
  CHECK(list.body() ==
        "{\"datasets\": [{\"name\": \"tiled\", \"version\": \"" + version +
            "\"}, {\"name\": \"raw\", \"version\": \"" +
            std::string(fetch(port, request(http::verb::get,
                                            "/datasets/raw/manifest.json"))[http::field::etag]
                            .substr(1, 8)) +
            "\"}]}\n");

  // Revalidation, the version pinned in the URL, and HEAD.
  HttpRequest again = request(http::verb::get, path);
  again.set(http::field::if_none_match, etag);
  const auto unchanged = fetch(port, again);
  CHECK(unchanged.result() == http::status::not_modified);
  CHECK(unchanged.body().empty());
  CHECK(fetch(port, request(http::verb::get, path + "?v=" + version)).body() == tile.body());
  const auto other = fetch(port, request(http::verb::get, path + "?v=0badc0de"));
  CHECK(other.result() == http::status::not_found);
  CHECK(other.body() ==
        "dataset version 0badc0de is not served here (this one is " + version + ")\n");
  const auto head = fetch(port, request(http::verb::head, path));
  CHECK(head.body().empty());
  CHECK(head[http::field::content_length] == std::to_string(tile.body().size()));

  // One byte range; the end clamped; from the end; unsatisfiable; several (the whole tile).
  const auto range = [&](const std::string& spec) {
    HttpRequest r = request(http::verb::get, path);
    r.set(http::field::range, spec);
    return fetch(port, r);
  };
  const std::size_t size = tile.body().size();
  const auto part = range("bytes=2-9");
  CHECK(part.result() == http::status::partial_content);
  CHECK(part.body() == tile.body().substr(2, 8));
  CHECK(part[http::field::content_range] == fmt::format("bytes 2-9/{}", size));
  CHECK(range("bytes=10-999999").body() == tile.body().substr(10));
  CHECK(range("bytes=-4").body() == tile.body().substr(size - 4));
  const auto beyond = range(fmt::format("bytes={}-", size));
  CHECK(beyond.result() == http::status::range_not_satisfiable);
  CHECK(beyond[http::field::content_range] == fmt::format("bytes */{}", size));
  CHECK(range("bytes=0-1,4-5").body() == tile.body());

  // A raw dataset stored whole: one tile per image, its pixels as they are.
  const auto raw = fetch(port, request(http::verb::get, convert::tile_url_path("raw", 3, 2, 0, 0)));
  CHECK(raw.result() == http::status::ok);
  CHECK(raw[http::field::content_type] == "application/octet-stream");
  CHECK(raw["X-Lightfield-Rect"] == "0,0,40,30");
  CHECK(raw.body().size() == 40u * 30 * 3);

  // What does not exist says what and why.
  const auto status_and_text = [&](const std::string& target) {
    const auto r = fetch(port, request(http::verb::get, target));
    return std::to_string(r.result_int()) + " " + r.body();
  };
  CHECK(status_and_text("/datasets/nope/manifest.json") == "404 no dataset named nope\n");
  CHECK(status_and_text("/datasets/tiled/cameras/5/0/tiles/0/0") ==
        "404 no camera (5,0) in the 5x4 grid\n");
  CHECK(status_and_text("/datasets/tiled/cameras/0/0/tiles/3/0") ==
        "404 no tile (3,0): images have 3 rows of 4 tiles\n");
  CHECK(status_and_text("/datasets/tiled/cameras/x/0/tiles/0/0") ==
        "404 no camera (x,0) in the 5x4 grid\n");
  CHECK(status_and_text("/datasets/tiled/cameras/0/0") ==
        "404 no such resource: /datasets/tiled/cameras/0/0 (datasets have manifest.json and "
        "cameras/J/K/tiles/R/C)\n");
  CHECK(status_and_text("/datasets/ti%zzled") == "400 malformed path: /datasets/ti%zzled\n");
  CHECK(status_and_text("/datasets/ti%6Ced/manifest.json").substr(0, 4) == "200 ");
  CHECK(fetch(port, request(http::verb::post, path)).result() == http::status::method_not_allowed);
}

TEST_CASE("an HTTP listener without viewer files serves the datasets and says what is missing") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  testing::ServerProcess server(
      dir.path(), {"--dataset", (dir / "raw").string(), "--http-port", "0", "--web-root", ""});
  const auto page = fetch(server.http_port(), request(http::verb::get, "/"));
  CHECK(page.result() == http::status::not_found);
  CHECK(page.body() == "this server has no viewer files (lfserver --web-root)\n");
  CHECK(fetch(server.http_port(), request(http::verb::get, "/datasets")).result() ==
        http::status::ok);
  CHECK(server.log().find("no viewer files (--web-root)") != std::string::npos);
}

// The series of a Prometheus text exposition, "name{labels}" -> value; fails the test on a line
// that is neither a comment nor a sample, or a sample of a family without # TYPE.
std::map<std::string, double> parse_exposition(const std::string& text) {
  std::map<std::string, double> series;
  std::set<std::string> typed;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("# TYPE ", 0) == 0) {
      typed.insert(line.substr(7, line.find(' ', 7) - 7));
      continue;
    }
    if (line.rfind("# HELP ", 0) == 0) continue;
    const std::size_t space = line.rfind(' ');
    REQUIRE_MESSAGE(space != std::string::npos, line);
    const std::string key = line.substr(0, space);
    std::string family = key.substr(0, key.find('{'));
    for (const char* suffix : {"_bucket", "_sum", "_count"}) {
      const std::string s(suffix);
      if (family.size() > s.size() && family.ends_with(s) &&
          typed.count(family.substr(0, family.size() - s.size())) != 0) {
        family.resize(family.size() - s.size());
      }
    }
    INFO("no # TYPE for ", family);
    CHECK(typed.count(family) == 1);
    series[key] = std::stod(line.substr(space + 1));
  }
  return series;
}

TEST_CASE("GET /metrics: counters by type and code, histograms in seconds, per loop") {
  Fixture f({"--threads", "1", "--access-token", "sesame"});
  const std::uint16_t port = f.server->http_port();
  // Without the token: refused, saying why.
  const auto refused = fetch(port, request(http::verb::get, "/metrics"));
  CHECK(refused.result() == http::status::unauthorized);
  CHECK(refused[http::field::www_authenticate] == "Bearer realm=\"lfserver\"");
  CHECK(refused.body() == "an access token is required (Authorization: Bearer)\n");
  CHECK(fetch(port, with_token(request(http::verb::get, "/metrics"), "wrong")).body() ==
        "wrong access token\n");
  CHECK(fetch(port, request(http::verb::get, "/datasets")).result() == http::status::unauthorized);

  testing::Connection c(f.server->port());
  c.hello("sesame");
  for (std::uint32_t id = 1; id <= 3; ++id) {
    c.send(id, proto::Render{.dataset = "raw",
                             .eye = {0.1, -0.05, 5},
                             .look_at = {0, 0, -3},
                             .fov_y_degrees = 20,
                             .width = 32,
                             .height = 24,
                             .scheme = 1,
                             .encoding = proto::ImageEncoding::kJpeg,
                             .jpeg_quality = 80});
    as<proto::Frame>(*c.receive());
  }
  c.send(9, proto::GetMetadata{"nope"});
  CHECK(as<proto::ErrorReply>(*c.receive()).code == proto::ErrorCode::kUnknownDataset);

  const auto response = fetch(port, with_token(request(http::verb::get, "/metrics"), "sesame"));
  REQUIRE(response.result() == http::status::ok);
  CHECK(response[http::field::content_type] == "text/plain; version=0.0.4; charset=utf-8");
  const std::map<std::string, double> m = parse_exposition(response.body());
  CHECK(m.at("lfserver_connections_open{loop=\"0\"}") == 1);
  CHECK(m.at("lfserver_requests_total{loop=\"0\",type=\"HELLO\"}") == 1);
  CHECK(m.at("lfserver_requests_total{loop=\"0\",type=\"RENDER\"}") == 3);
  CHECK(m.at("lfserver_errors_total{loop=\"0\",code=\"unknown_dataset\"}") == 1);
  CHECK(m.at("lfserver_renders_total{loop=\"0\"}") == 3);
  // The refusals above; this request is counted once answered.
  CHECK(m.at("lfserver_http_requests_total{loop=\"0\"}") == 3);
  for (const char* h :
       {"lfserver_queue_seconds", "lfserver_render_seconds", "lfserver_encode_seconds"}) {
    CAPTURE(h);
    const std::string labels = "{loop=\"0\"";
    CHECK(m.at(h + std::string("_count") + labels + "}") == 3);
    CHECK(m.at(h + std::string("_bucket") + labels + ",le=\"+Inf\"}") == 3);
    // Cumulative: never decreasing, and every render took less than the last bound (4.2 s).
    double previous = 0;
    for (int e = 6; e <= 22; ++e) {
      const double n = m.at(fmt::format("{}_bucket{},le=\"{}\"}}", h, labels,
                                        static_cast<double>(std::uint64_t{1} << e) * 1e-6));
      CHECK(n >= previous);
      previous = n;
    }
    CHECK(previous == 3);
    CHECK(m.at(h + std::string("_sum") + labels + "}") > 0);
    CHECK(m.at(h + std::string("_sum") + labels + "}") < 3 * 4.2);
  }
}

}  // namespace
}  // namespace lf

namespace lf {
namespace {

TEST_CASE("spoilable renders: a newer one supersedes those not yet started, counted") {
  Fixture f({"--threads", "1"});
  const auto render = [](double x, int size) {
    return proto::Render{.dataset = "raw",
                         .eye = {x, -0.05, 5},
                         .look_at = {0, 0, -3},
                         .fov_y_degrees = 20,
                         .width = static_cast<std::uint16_t>(size),
                         .height = static_cast<std::uint16_t>(size),
                         .scheme = 3,
                         .encoding = proto::ImageEncoding::kRaw};
  };
  // In one write: a slow render without the flag, five spoilable ones, one more without the
  // flag. The loop dispatches all that it has read before the first job runs, and the
  // spoilable ones arrive while the slow one renders at the latest: only the newest of them is
  // rendered; renders without the flag are never spoiled and supersede nothing.
  std::vector<std::uint8_t> bytes = proto::encode_frame(1, render(0, 1024));
  for (std::uint32_t id = 2; id <= 6; ++id) {
    const auto frame = proto::encode_frame(id, render(0.01 * id, 64), proto::kFlagSpoilable);
    bytes.insert(bytes.end(), frame.begin(), frame.end());
  }
  const auto last = proto::encode_frame(7, render(0.2, 64));
  bytes.insert(bytes.end(), last.begin(), last.end());
  testing::Connection c(f.server->port());
  c.hello();
  c.send_bytes(bytes);
  std::map<std::uint32_t, proto::Message> replies;
  for (int i = 0; i < 7; ++i) {
    auto r = c.receive();
    REQUIRE(r);
    replies.emplace(r->header.request_id, r->message);
  }
  REQUIRE(replies.size() == 7);
  CHECK(std::holds_alternative<proto::Frame>(replies.at(1)));
  for (std::uint32_t id = 2; id <= 5; ++id) {
    CAPTURE(id);
    const auto* e = std::get_if<proto::ErrorReply>(&replies.at(id));
    REQUIRE(e != nullptr);
    CHECK(e->code == proto::ErrorCode::kSuperseded);
    CHECK(e->message == "superseded by a newer render before its work started");
  }
  CHECK(std::holds_alternative<proto::Frame>(replies.at(6)));
  CHECK(std::holds_alternative<proto::Frame>(replies.at(7)));
  // The connection carries on.
  c.send(8, proto::Ping{5});
  CHECK(as<proto::Pong>(*c.receive()).payload == 5);

  const auto metrics = fetch(f.server->http_port(), request(http::verb::get, "/metrics"));
  const std::map<std::string, double> m = parse_exposition(metrics.body());
  CHECK(m.at("lfserver_frames_spoiled_total{loop=\"0\"}") == 4);
  CHECK(m.at("lfserver_renders_total{loop=\"0\"}") == 3);
  CHECK(m.at("lfserver_errors_total{loop=\"0\",code=\"superseded\"}") == 4);
}

}  // namespace
}  // namespace lf
