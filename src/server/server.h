// The lightfield-serve daemon: serves light field datasets to many concurrent clients over the
// binary protocol (docs/protocol.md) under the three transmission models: whole datasets
// (local), single images and tiles (on-demand) and rendered frames (remote).
//
// One single-threaded event loop per core; each connection lives on one loop for its whole
// life, so the hot path takes no locks. Datasets are mapped read-only and shared by all loops.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "codec/jpeg.h"
#include "dataset/dataset.h"

namespace lf {

struct ServerConfig {
  std::vector<std::filesystem::path> datasets;  // each served under its directory name
  // Which servers hold which cameras of datasets split over several (docs/operations.md,
  // "Partitioning a dataset over servers"); empty: none. A served part needs an entry.
  std::filesystem::path partition_map;
  std::string listen_address = "127.0.0.1";
  std::uint16_t port = 7420;  // 0: any free port (see Server::port())
  // The HTTP listener (the browser viewer's page and its WebSocket, docs/protocol.md): off when
  // negative, 0 for any free port (see Server::http_port()).
  int http_port = -1;
  std::filesystem::path web_root;                  // the viewer's files; empty: none served
  std::vector<std::string> allowed_origins;        // WebSocket origins; empty: the page's own only
  std::size_t max_http_request_bytes = 16 * 1024;  // an HTTP request's head, and its body
  int threads = 0;                                 // event loops; 0: one per core
  int max_connections = 1024;
  // Per subject (a signed token's subject, else the peer's address; docs/security.md): 0 is no
  // limit. Connections beyond it are refused at HELLO (BUSY); renders beyond the rate (a token
  // bucket of render_burst, 0: max(1, rate)) get a BUSY with a retry hint.
  int max_connections_per_subject = 0;
  double renders_per_second_per_subject = 0;
  double render_burst = 0;
  std::uint32_t max_request_bytes = 64 * 1024;  // largest request payload accepted
  int max_in_flight = 64;                       // requests per connection before reading pauses
  std::size_t max_queued_bytes = 16u << 20;  // reply backlog per connection before reading pauses
  double idle_timeout_s = 300;               // no request at all for this long: closed
  double read_timeout_s = 10;                // a started frame must arrive within this
  double write_timeout_s = 30;               // a reply must drain within this
  // Decoded tiles for rendering, one copy for all loops: the bound on all decoded bytes held
  // (lfserver --help says how it is counted and when it is exceeded).
  std::size_t cache_bytes = 512u << 20;
  std::string access_token;  // required in hello when not empty
  // Signed tokens (docs/operations.md, "Access tokens") are accepted when set: the file holds
  // the secret they are signed with. With access_token too, either is accepted.
  std::filesystem::path token_secret_file;
  // TLS on the protocol's TCP listener (docs/security.md): the server's certificate chain and key
  // (PEM), both or neither; with a client CA, clients must present a certificate it signed
  // (mutual TLS), whose common name a signed token must then name as its subject.
  std::filesystem::path tls_certificate_file, tls_key_file, tls_client_ca_file;
  std::string access_log;        // "" off, "-" to the log, else a file
  double stats_interval_s = 10;  // periodic stats line; 0: off
  double shutdown_grace_s = 10;  // in-flight work gets this long on SIGINT/SIGTERM
  Verify verify = Verify::kFull;
  std::string server_name = "lfserver";
  // The largest RENDER (width x height) accepted: 8192 x 8192, a raw frame of 192 MiB, under the
  // protocol's 256 MiB payload limit.
  std::uint64_t max_frame_pixels = std::uint64_t{8192} * 8192;
  // The forward DCT of RENDER's JPEG frames (docs/results.md measures both).
  JpegDct jpeg_dct = JpegDct::kAccurate;

  // Throws lf::Error naming the unusable option.
  void validate() const;
  // One line per option, as printed at start-up.
  std::string describe() const;
};

class Server {
 public:
  // Opens (and verifies) every dataset and binds the listening socket; throws lf::Error.
  explicit Server(ServerConfig config);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  std::uint16_t port() const;  // the bound port
  int http_port() const;       // the HTTP listener's bound port, or -1 when it is off

  // Serves until stop() or SIGINT/SIGTERM (when handle_signals), then finishes in-flight work
  // within the grace period and returns.
  void run(bool handle_signals = true);
  // Thread-safe: stop accepting, let in-flight work finish, close, return from run().
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lf
