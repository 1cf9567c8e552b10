// Access control against a real lfserver: signed tokens (auth/access_token.h) checked at HELLO
// and per request over TCP and HTTP, the plain --access-token beside them, and `lfserver token`.
#include <sys/socket.h>
#include <sys/time.h>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http.hpp>
#include <fstream>
#include <thread>

#include "auth/access_token.h"
#include "common/file_io.h"
#include "testing/server_harness.h"

namespace lf {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace proto = protocol;
using testing::as;

constexpr const char* kSecret = "correct horse battery staple";

// lfserver serving "tiled" and "raw", with a token secret file (and any extra arguments).
struct Fixture {
  testing::TempDir dir;
  std::unique_ptr<testing::ServerProcess> server;
  explicit Fixture(std::vector<std::string> extra = {}) {
    testing::write_test_datasets(dir.path());
    write_file_atomic(dir / "secret", std::string(kSecret) + "\n");
    std::vector<std::string> args = {
        "--dataset",           (dir / "tiled").string(),  "--dataset",   (dir / "raw").string(),
        "--token-secret-file", (dir / "secret").string(), "--http-port", "0"};
    args.insert(args.end(), extra.begin(), extra.end());
    server = std::make_unique<testing::ServerProcess>(dir.path(), args);
  }
};

std::string token(const std::string& rights, std::vector<std::string> datasets = {"*"},
                  std::int64_t ttl_s = 3600, const std::string& secret = kSecret) {
  return auth::mint({.subject = "alice",
                     .datasets = std::move(datasets),
                     .rights = auth::parse_rights(rights),
                     .expiry_s = auth::unix_now_s() + ttl_s},
                    secret);
}

proto::Render render_of(const std::string& dataset) {
  return {.dataset = dataset,
          .eye = {0.1, -0.05, 5},
          .look_at = {0, 0, -3},
          .fov_y_degrees = 20,
          .width = 32,
          .height = 24,
          .scheme = 1,
          .encoding = proto::ImageEncoding::kRaw};
}

// HELLO with `presented`: the ERROR it gets (which must be fatal: the connection closes after).
proto::ErrorReply refused_hello(std::uint16_t port, const std::string& presented) {
  testing::Connection c(port);
  c.send(1, proto::Hello{1, 1, 0, "access_test", presented});
  const auto r = c.receive();
  REQUIRE(r.has_value());
  const proto::ErrorReply e = as<proto::ErrorReply>(*r);
  CHECK(c.closed_by_server());
  return e;
}

// The error a request gets, which must not close the connection.
proto::ErrorReply refused(testing::Connection& c, std::uint32_t id, const proto::Message& m) {
  c.send(id, m);
  const auto r = c.receive();
  REQUIRE(r.has_value());
  CHECK(r->header.request_id == id);
  return as<proto::ErrorReply>(*r);
}

http::response<http::string_body> fetch(std::uint16_t port, const std::string& target,
                                        const std::string& bearer = "") {
  asio::io_context io;
  asio::ip::tcp::socket socket(io);
  socket.connect({asio::ip::address_v4::loopback(), port});
  const timeval timeout{10, 0};
  ::setsockopt(socket.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  http::request<http::string_body> r(http::verb::get, target, 11);
  r.set(http::field::host, "127.0.0.1");
  if (!bearer.empty()) r.set(http::field::authorization, "Bearer " + bearer);
  r.prepare_payload();
  http::write(socket, r);
  beast::flat_buffer buffer;
  http::response<http::string_body> response;
  http::read(socket, buffer, response);
  return response;
}

TEST_CASE("a signed token with the rights gets its requests answered") {
  Fixture f;
  testing::Connection c(f.server->port());
  c.hello(token("read,render,stats"));
  c.send(2, proto::GetMetadata{"tiled"});
  as<proto::Metadata>(*c.receive());
  c.send(3, render_of("raw"));
  as<proto::Frame>(*c.receive());
  c.send(4, proto::GetStats{});
  as<proto::Stats>(*c.receive());
}

TEST_CASE(
    "a request outside the token's rights is FORBIDDEN, naming the right, and the rest goes on") {
  Fixture f;
  testing::Connection c(f.server->port());
  c.hello(token("read"));
  const proto::ErrorReply render = refused(c, 2, render_of("raw"));
  CHECK(render.code == proto::ErrorCode::kForbidden);
  CHECK(render.message == "token for alice does not allow render");
  const proto::ErrorReply stats = refused(c, 3, proto::GetStats{});
  CHECK(stats.code == proto::ErrorCode::kForbidden);
  CHECK(stats.message == "token for alice does not allow stats");
  // Still connected, and what it may do is answered.
  c.send(4, proto::GetMetadata{"raw"});
  as<proto::Metadata>(*c.receive());
}

TEST_CASE("a dataset the token does not name is FORBIDDEN, naming it, and lists only its own") {
  Fixture f;
  testing::Connection c(f.server->port());
  c.hello(token("read,render", {"raw"}));
  const proto::ErrorReply metadata = refused(c, 2, proto::GetMetadata{"tiled"});
  CHECK(metadata.code == proto::ErrorCode::kForbidden);
  CHECK(metadata.message == "token for alice does not allow dataset tiled");
  CHECK(refused(c, 3, render_of("tiled")).message ==
        "token for alice does not allow dataset tiled");
  CHECK(refused(c, 4, proto::GetImage{"tiled", 0, 0, {}, proto::WantedEncoding::kStored}).code ==
        proto::ErrorCode::kForbidden);
  c.send(5, proto::ListDatasets{});
  const auto list = as<proto::DatasetList>(*c.receive());
  REQUIRE(list.datasets.size() == 1);
  CHECK(list.datasets[0].name == "raw");
  c.send(6, render_of("raw"));
  as<proto::Frame>(*c.receive());
}

TEST_CASE("bad tokens are refused at HELLO, fatally, saying what is wrong") {
  Fixture f;
  const std::uint16_t port = f.server->port();
  const proto::ErrorReply none = refused_hello(port, "");
  CHECK(none.code == proto::ErrorCode::kUnauthorized);
  CHECK(none.message == "an access token is required");
  const proto::ErrorReply other = refused_hello(port, token("read", {"*"}, 3600, "other secret"));
  CHECK(other.code == proto::ErrorCode::kUnauthorized);
  CHECK(other.message == "bad token signature (not signed with this server's secret)");
  const proto::ErrorReply expired = refused_hello(port, token("read", {"*"}, -10));
  CHECK(expired.code == proto::ErrorCode::kUnauthorized);
  CHECK(expired.message.starts_with("token for alice expired at "));
  const proto::ErrorReply garbage = refused_hello(port, "sesame");
  CHECK(garbage.code == proto::ErrorCode::kUnauthorized);
  CHECK(garbage.message == "malformed token: it does not start with lf1.");
}

TEST_CASE("a token that expires during a connection: its next request is refused, fatally") {
  Fixture f;
  testing::Connection c(f.server->port());
  // Valid for 2 s from the next whole second: at least 1 s, at most 2 s.
  c.hello(token("read", {"*"}, 2));
  c.send(2, proto::GetMetadata{"raw"});
  as<proto::Metadata>(*c.receive());
  std::this_thread::sleep_for(std::chrono::milliseconds(2100));
  c.send(3, proto::Ping{7});
  CHECK(as<proto::Pong>(*c.receive()).payload == 7);  // needs no right: not checked
  const proto::ErrorReply e = refused(c, 4, proto::GetMetadata{"raw"});
  CHECK(e.code == proto::ErrorCode::kUnauthorized);
  CHECK(e.message.starts_with("token for alice expired at "));
  CHECK(c.closed_by_server());
}

TEST_CASE("with --access-token too, either it or a signed token is accepted") {
  Fixture f({"--access-token", "sesame"});
  testing::Connection plain(f.server->port());
  plain.hello("sesame");
  plain.send(2, proto::GetStats{});
  as<proto::Stats>(*plain.receive());
  testing::Connection signed_token(f.server->port());
  signed_token.hello(token("read"));
  CHECK(refused(signed_token, 2, proto::GetStats{}).code == proto::ErrorCode::kForbidden);
  const proto::ErrorReply wrong = refused_hello(f.server->port(), "open sesame");
  CHECK(wrong.code == proto::ErrorCode::kUnauthorized);
  CHECK(wrong.message == "wrong access token");
}

TEST_CASE("HTTP: a bearer token reads tiles and metrics as its rights allow, 401 and 403 say why") {
  Fixture f;
  const std::uint16_t port = f.server->http_port();
  const std::string reader = token("read", {"tiled"});
  CHECK(fetch(port, "/datasets/tiled/manifest.json", reader).result() == http::status::ok);
  CHECK(fetch(port, "/datasets", reader).result() == http::status::ok);
  const auto other = fetch(port, "/datasets/raw/manifest.json", reader);
  CHECK(other.result() == http::status::forbidden);
  CHECK(other.body() == "token for alice does not allow dataset raw\n");
  const auto metrics = fetch(port, "/metrics", reader);
  CHECK(metrics.result() == http::status::forbidden);
  CHECK(metrics.body() == "token for alice does not allow stats\n");
  CHECK(fetch(port, "/metrics", token("stats")).result() == http::status::ok);
  const auto none = fetch(port, "/metrics");
  CHECK(none.result() == http::status::unauthorized);
  CHECK(none.body() == "an access token is required (Authorization: Bearer)\n");
  const auto expired = fetch(port, "/datasets", token("read", {"*"}, -1));
  CHECK(expired.result() == http::status::unauthorized);
  CHECK(expired.body().starts_with("token for alice expired at "));
}

TEST_CASE("lfserver token mints a token the server accepts, and refuses bad flags") {
  Fixture f;
  const std::string lfserver = testing::program("lfserver");
  const std::string secret = (f.dir / "secret").string();
  const testing::CommandResult minted =
      testing::run_command("(" + lfserver + " token --secret-file " + secret +
                           " --subject bob --datasets raw --rights read,render --ttl 1h >" +
                           (f.dir / "token").string() + ")");
  REQUIRE_MESSAGE(minted.exit_code == 0, minted.output);
  CHECK(minted.output.find("token for bob: rights read,render, expires ") != std::string::npos);
  const std::string t = auth::read_token_file(f.dir / "token");
  const auth::Verified v = auth::verify(t, kSecret, auth::unix_now_s());
  REQUIRE_MESSAGE(v.claims, v.refusal);
  CHECK(v.claims->subject == "bob");
  CHECK(v.claims->datasets == std::vector<std::string>{"raw"});
  CHECK(auth::rights_string(v.claims->rights) == "read,render");
  CHECK(v.claims->expiry_s > auth::unix_now_s() + 3500);
  testing::Connection c(f.server->port());
  c.hello(t);
  c.send(2, render_of("raw"));
  as<proto::Frame>(*c.receive());

  const auto run = [&](const std::string& flags) {
    return testing::run_command(lfserver + " token --secret-file " + secret + " " + flags);
  };
  const testing::CommandResult bad_right = run("--subject bob --rights read,write");
  CHECK(bad_right.exit_code == 2);
  CHECK(bad_right.output.find("--rights: unknown right \"write\"") != std::string::npos);
  const testing::CommandResult bad_ttl = run("--subject bob --rights read --ttl 8w");
  CHECK(bad_ttl.exit_code == 2);
  CHECK(bad_ttl.output.find("--ttl: bad duration \"8w\"") != std::string::npos);
  CHECK(run("--rights read").exit_code == 2);  // no subject
  std::string many;
  for (int i = 0; i < 80; ++i)
    many += (i == 0 ? "" : ",") + std::string("dataset") + std::to_string(i);
  const testing::CommandResult too_long = run("--subject bob --rights read --datasets " + many);
  CHECK(too_long.exit_code == 2);
  CHECK(too_long.output.find("over HELLO's 1024: name fewer datasets, or '*'") !=
        std::string::npos);
  const testing::CommandResult no_secret =
      testing::run_command(lfserver + " token --secret-file " + (f.dir / "absent").string() +
                           " --subject a --rights read");
  CHECK(no_secret.exit_code == 1);
  CHECK(no_secret.output.find("token secret file") != std::string::npos);
}

TEST_CASE("a missing or empty secret file stops the server at start-up, saying so") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  write_file_atomic(dir / "empty", std::string_view("\n"));
  const std::string lfserver = testing::program("lfserver");
  const testing::CommandResult empty =
      testing::run_command(lfserver + " --port 0 --dataset " + (dir / "raw").string() +
                           " --token-secret-file " + (dir / "empty").string());
  CHECK(empty.exit_code == 1);
  CHECK(empty.output.find("token secret file " + (dir / "empty").string() + " is empty") !=
        std::string::npos);
  const testing::CommandResult absent =
      testing::run_command(lfserver + " --port 0 --dataset " + (dir / "raw").string() +
                           " --token-secret-file " + (dir / "absent").string());
  CHECK(absent.exit_code == 1);
  CHECK(absent.output.find("token secret file") != std::string::npos);
}

}  // namespace
}  // namespace lf
