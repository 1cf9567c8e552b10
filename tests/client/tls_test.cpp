// TLS on the protocol's TCP listener, against a real lfserver with certificates the test makes
// with the openssl command line: lfloadgen (the client library) speaks it when it trusts the
// server's CA and refuses a server it cannot verify; a plaintext client gets nothing from a TLS
// port; mutual TLS admits certificates of its CA only, and binds a signed token to the
// certificate's name.

#include "auth/access_token.h"
#include "common/file_io.h"
#include "testing/server_harness.h"

namespace lf {
namespace {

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

}  // namespace
}  // namespace lf
