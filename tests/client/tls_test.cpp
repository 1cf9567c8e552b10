// TLS on the protocol's TCP listener, against a real lfserver with certificates the test makes
// with the openssl command line: lfloadgen (the client library) speaks it when it trusts the
// server's CA and refuses a server it cannot verify; a plaintext client gets nothing from a TLS
// port; mutual TLS admits certificates of its CA only, and binds a signed token to the
// certificate's name.

#include <csignal>

#include <boost/asio/ssl.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/core/tcp_stream.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>

#include "auth/access_token.h"
#include "client/connection.h"
#include "common/file_io.h"
#include "testing/front_harness.h"
#include "testing/run_client.h"
#include "testing/server_harness.h"

namespace lf {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace fs = std::filesystem;
namespace proto = protocol;

void openssl(const std::string& args) {
  const auto r = testing::run_command("openssl " + args);
  const std::string what = "openssl " + args + "\n" + r.output;
  REQUIRE_MESSAGE(r.exit_code == 0, what);
}

// A CA, and certificates it signs: the server's for 127.0.0.1, clients' by common name.
struct Certificates {
  fs::path dir;
  explicit Certificates(const fs::path& where, const std::string& ca = "ca") : dir(where) {
    openssl("req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=" + ca + " -keyout " +
            (dir / (ca + ".key")).string() + " -out " + (dir / (ca + ".pem")).string());
    ca_name = ca;
  }
  // NAME.pem and NAME.key, signed by this CA; with `ip`, for that address too.
  void sign(const std::string& name, const std::string& ip = "") {
    const fs::path key = dir / (name + ".key"), csr = dir / (name + ".csr"),
                   pem = dir / (name + ".pem"), ext = dir / (name + ".ext");
    openssl("req -newkey rsa:2048 -nodes -subj /CN=" + name + " -keyout " + key.string() +
            " -out " + csr.string());
    write_file_atomic(ext, ip.empty()
                               ? "basicConstraints=CA:FALSE\n"
                               : "basicConstraints=CA:FALSE\nsubjectAltName=IP:" + ip + "\n");
    openssl("x509 -req -days 2 -in " + csr.string() + " -CA " + ca_pem().string() + " -CAkey " +
            (dir / (ca_name + ".key")).string() + " -CAcreateserial -extfile " + ext.string() +
            " -out " + pem.string());
  }
  fs::path ca_pem() const { return dir / (ca_name + ".pem"); }
  fs::path pem(const std::string& name) const { return dir / (name + ".pem"); }
  fs::path key(const std::string& name) const { return dir / (name + ".key"); }
  std::string ca_name;
};

struct Fixture {
  testing::TempDir dir;
  std::unique_ptr<Certificates> certs, rogue;
  std::unique_ptr<testing::ServerProcess> server;
  static constexpr const char* kSecret = "tls test secret";
  // `mutual`: client certificates of the CA required, and signed tokens (kSecret) too.
  explicit Fixture(bool mutual = false) {
    testing::write_test_datasets(dir.path());
    certs = std::make_unique<Certificates>(dir.path());
    certs->sign("server", "127.0.0.1");
    certs->sign("alice");
    rogue = std::make_unique<Certificates>(dir.path(), "rogue");
    rogue->sign("mallory");
    std::vector<std::string> args = {"--dataset",  (dir / "tiled").string(),
                                     "--tls-cert", certs->pem("server").string(),
                                     "--tls-key",  certs->key("server").string()};
    if (mutual) {
      write_file_atomic(dir / "secret", kSecret);
      for (const std::string& a : {std::string("--tls-client-ca"), certs->ca_pem().string(),
                                   std::string("--token-secret-file"), (dir / "secret").string()})
        args.push_back(a);
    }
    server = std::make_unique<testing::ServerProcess>(dir.path(), args);
  }
  std::string token_file(const std::string& subject) const {
    const fs::path file = dir / ("token-" + subject);
    write_file_atomic(file, auth::mint({.subject = subject,
                                        .datasets = {"*"},
                                        .rights = auth::parse_rights("read,render"),
                                        .expiry_s = auth::unix_now_s() + 3600},
                                       kSecret));
    return file.string();
  }
  testing::CommandResult loadgen(const std::string& args) const {
    return testing::run_command(
        testing::program("lfloadgen") +
        " --quiet --reconnect-attempts 0 --server 127.0.0.1:" + std::to_string(server->port()) +
        " --out " + (dir / "out").string() + " --size 40x30 --frames 3 " + args);
  }
};

TEST_CASE("TLS: clients that trust the server's CA render and fetch; others are refused") {
  Fixture f;
  const auto ok = f.loadgen("--mode all --clients 2 --tls-ca " + f.certs->ca_pem().string());
  REQUIRE_MESSAGE(ok.exit_code == 0, ok.output);
  CHECK(ok.output.find("ondemand") != std::string::npos);

  // A client that trusts another CA cannot verify the server, and says so.
  const auto untrusted =
      f.loadgen("--mode remote --clients 1 --tls-ca " + f.rogue->ca_pem().string());
  CHECK(untrusted.exit_code != 0);
  CHECK(untrusted.output.find("TLS handshake with 127.0.0.1:") != std::string::npos);
  CHECK(untrusted.output.find("certificate verify failed") != std::string::npos);

  // A plaintext client on the TLS port gets no frame of the protocol, and is closed.
  testing::Connection plain(f.server->port());
  plain.send(1, proto::Hello{1, 1, 0, "tls_test", ""});
  const auto reply = plain.receive(5);
  CHECK((!reply || !reply->ok));
  CHECK(plain.closed_by_server());
  CHECK(f.server->log().find("TLS handshake failed") != std::string::npos);
  // The server carries on.
  CHECK(f.loadgen("--mode remote --clients 1 --tls-ca " + f.certs->ca_pem().string()).exit_code ==
        0);
}

TEST_CASE("mutual TLS: certificates of the client CA only; a signed token must be its holder's") {
  Fixture f(true);
  const std::string ca = " --tls-ca " + f.certs->ca_pem().string();
  const std::string alice = " --tls-cert " + f.certs->pem("alice").string() + " --tls-key " +
                            f.certs->key("alice").string();
  // alice's certificate and alice's token: in.
  const auto ok = f.loadgen("--mode remote --clients 2" + ca + alice + " --token-file " +
                            f.token_file("alice"));
  REQUIRE_MESSAGE(ok.exit_code == 0, ok.output);
  // No certificate, or one of another CA: the handshake fails.
  const auto none =
      f.loadgen("--mode remote --clients 1" + ca + " --token-file " + f.token_file("alice"));
  CHECK(none.exit_code != 0);
  CHECK(none.output.find("cannot reach the server") != std::string::npos);
  const auto rogue =
      f.loadgen("--mode remote --clients 1" + ca + " --tls-cert " +
                f.rogue->pem("mallory").string() + " --tls-key " +
                f.rogue->key("mallory").string() + " --token-file " + f.token_file("mallory"));
  CHECK(rogue.exit_code != 0);
  CHECK(f.server->log().find("TLS handshake failed") != std::string::npos);
  // alice's certificate with bob's token: refused at HELLO, saying why.
  const auto borrowed =
      f.loadgen("--mode remote --clients 1" + ca + alice + " --token-file " + f.token_file("bob"));
  CHECK(borrowed.exit_code != 0);
  CHECK(borrowed.output.find("token for bob presented with the certificate of alice") !=
        std::string::npos);
}

TEST_CASE(
    "TLS on the HTTP listener: HTTPS requests and the protocol over WSS; plain HTTP refused") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  Certificates certs(dir.path());
  certs.sign("server", "127.0.0.1");
  testing::ServerProcess server(dir.path(), {"--dataset", (dir / "tiled").string(), "--tls-cert",
                                             certs.pem("server").string(), "--tls-key",
                                             certs.key("server").string(), "--http-port", "0"});
  asio::io_context io;
  asio::ssl::context tls(asio::ssl::context::tls_client);
  tls.load_verify_file(certs.ca_pem().string());
  tls.set_verify_mode(asio::ssl::verify_peer);
  const auto connect = [&] {
    auto stream = std::make_unique<beast::ssl_stream<beast::tcp_stream>>(io, tls);
    X509_VERIFY_PARAM_set1_ip_asc(SSL_get0_param(stream->native_handle()), "127.0.0.1");
    beast::get_lowest_layer(*stream).connect(
        asio::ip::tcp::endpoint(asio::ip::make_address("127.0.0.1"), server.http_port()));
    stream->handshake(asio::ssl::stream_base::client);
    return stream;
  };

  SUBCASE("HTTPS") {
    auto stream = connect();
    http::request<http::string_body> get(http::verb::get, "/datasets/", 11);
    get.set(http::field::host, "127.0.0.1");
    http::write(*stream, get);
    beast::flat_buffer buffer;
    http::response<http::string_body> response;
    http::read(*stream, buffer, response);
    CHECK(response.result() == http::status::ok);
    CHECK(response.body().find("tiled") != std::string::npos);
  }
  SUBCASE("the protocol over WSS, from the page's own https origin") {
    beast::websocket::stream<beast::ssl_stream<beast::tcp_stream>> ws(std::move(*connect()));
    ws.set_option(beast::websocket::stream_base::decorator([&](beast::websocket::request_type& r) {
      r.set(http::field::origin, "https://127.0.0.1:" + std::to_string(server.http_port()));
    }));
    ws.handshake("127.0.0.1:" + std::to_string(server.http_port()), "/ws");
    ws.binary(true);
    ws.write(asio::buffer(proto::encode_frame(1, proto::Hello{1, 1, 0, "tls_test", ""})));
    beast::flat_buffer buffer;
    ws.read(buffer);
    const auto* bytes = static_cast<const std::uint8_t*>(buffer.data().data());
    proto::FrameHeader header;
    REQUIRE(proto::parse_header(std::span(bytes, buffer.size()), header) ==
            proto::HeaderStatus::kOk);
    const proto::Decoded d = proto::decode_payload(
        header, std::span(bytes + proto::kHeaderBytes, buffer.size() - proto::kHeaderBytes));
    REQUIRE(d.ok);
    CHECK(std::holds_alternative<proto::Welcome>(d.message));
  }
  SUBCASE("plain HTTP on the TLS port gets no response") {
    // The server answers the handshake it expected with an alert and closes: no HTTP response
    // to parse.
    CHECK_THROWS(testing::http_get(server.http_port(), "/datasets/"));
    CHECK(server.log().find("HTTP TLS handshake failed") != std::string::npos);
  }
}

TEST_CASE("SIGHUP reloads the TLS certificate and the token secret; open connections carry on") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  Certificates old_ca(dir.path(), "old"), new_ca(dir.path(), "new");
  old_ca.sign("server-old", "127.0.0.1");
  new_ca.sign("server-new", "127.0.0.1");
  fs::copy_file(old_ca.pem("server-old"), dir / "server.pem");
  fs::copy_file(old_ca.key("server-old"), dir / "server.key");
  write_file_atomic(dir / "secret", "the old secret");
  testing::ServerProcess server(
      dir.path(), {"--dataset", (dir / "tiled").string(), "--tls-cert",
                   (dir / "server.pem").string(), "--tls-key", (dir / "server.key").string(),
                   "--token-secret-file", (dir / "secret").string()});
  const auto token = [](const std::string& secret) {
    return auth::mint({.subject = "alice",
                       .datasets = {"*"},
                       .rights = auth::parse_rights("read"),
                       .expiry_s = auth::unix_now_s() + 3600},
                      secret);
  };
  const auto old_tls = client::make_tls_context(
      {.ca_file = old_ca.ca_pem(), .certificate_file = {}, .key_file = {}});
  const auto new_tls = client::make_tls_context(
      {.ca_file = new_ca.ca_pem(), .certificate_file = {}, .key_file = {}});
  const std::chrono::milliseconds timeout(10000);
  testing::run_client([&](asio::io_context& io) -> asio::awaitable<void> {
    const auto ping = [&](client::Connection& c) -> asio::awaitable<bool> {
      const std::uint32_t id = c.send(proto::Ping{7});
      const client::Reply r = co_await c.receive(id, timeout);
      co_return std::holds_alternative<proto::Pong>(r.message);
    };
    // Opened with the old certificate and secret, before the reload.
    auto open = std::make_shared<client::Connection>(io);
    open->use_tls(old_tls);
    co_await open->open("127.0.0.1", server.port(), "tls_test", token("the old secret"), timeout);
    CHECK(co_await ping(*open));

    fs::copy_file(new_ca.pem("server-new"), dir / "server.pem",
                  fs::copy_options::overwrite_existing);
    fs::copy_file(new_ca.key("server-new"), dir / "server.key",
                  fs::copy_options::overwrite_existing);
    write_file_atomic(dir / "secret", "the new secret");
    server.signal(SIGHUP);
    asio::steady_timer pause(io);
    for (int i = 0; i < 100 && server.log().find("SIGHUP: reloaded") == std::string::npos; ++i) {
      pause.expires_after(std::chrono::milliseconds(50));
      co_await pause.async_wait(asio::use_awaitable);
    }
    CHECK(server.log().find("SIGHUP: reloaded token secret") != std::string::npos);
    // The open connection carries on.
    CHECK(co_await ping(*open));
    // New connections: the new certificate (the old CA no longer verifies it) and the new secret.
    const auto refused = [&](std::shared_ptr<asio::ssl::context> tls,
                             std::string presented) -> asio::awaitable<std::string> {
      auto c = std::make_shared<client::Connection>(io);
      c->use_tls(std::move(tls));
      try {
        co_await c->open("127.0.0.1", server.port(), "tls_test", std::move(presented), timeout);
      } catch (const client::ClientError& e) {
        co_return e.what();
      }
      c->close();
      co_return "";
    };
    const std::string old_certificate = co_await refused(old_tls, token("the new secret"));
    CHECK(old_certificate.find("certificate verify failed") != std::string::npos);
    const std::string old_secret = co_await refused(new_tls, token("the old secret"));
    CHECK(old_secret.find("bad token signature") != std::string::npos);
    CHECK((co_await refused(new_tls, token("the new secret"))).empty());
    open->close();
  });
  CHECK(server.running());
}

}  // namespace
}  // namespace lf
