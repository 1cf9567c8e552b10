#include "server/server.h"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/ssl.hpp>
#include <cmath>
#include <mutex>
#include <sstream>
#include <thread>

#include "auth/access_token.h"
#include "common/error.h"
#include "common/parallel.h"
#include "server/catalog.h"
#include "server/http_session.h"
#include "server/loop.h"
#include "server/partition_map.h"
#include "server/shared.h"
#include "server/tcp_session.h"

namespace lf {

namespace asio = boost::asio;
namespace beast = boost::beast;
using asio::ip::tcp;
using boost::system::error_code;

void ServerConfig::validate() const {
  const auto require = [](bool ok, const std::string& what) {
    if (!ok) throw Error(what);
  };
  require(!datasets.empty(), "no dataset to serve (give --dataset DIR)");
  require(threads >= 0 && threads <= 256, "threads must be 0 (one per core) to 256");
  require(max_connections >= 1, "max-connections must be at least 1");
  require(max_request_bytes >= 1024 && max_request_bytes <= protocol::kMaxPayloadBytes,
          "max-request-bytes must be 1024 .. " + std::to_string(protocol::kMaxPayloadBytes));
  require(max_in_flight >= 1, "max-in-flight must be at least 1");
  require(max_connections_per_subject >= 0,
          "max-connections-per-subject must be 0 (no limit) or positive");
  require(std::isfinite(renders_per_second_per_subject) && renders_per_second_per_subject >= 0,
          "renders-per-second-per-subject must be 0 (no limit) or positive");
  require(std::isfinite(render_burst) && render_burst >= 0,
          "render-burst must be 0 (the rate, at least 1) or positive");
  require(max_queued_bytes >= 64 * 1024, "max-queued-bytes must be at least 65536");
  // A raw frame's payload: 29 bytes of fixed fields, then 3 bytes a pixel.
  constexpr std::uint64_t kMaxFramePixels = (protocol::kMaxPayloadBytes - 29) / 3;
  require(max_frame_pixels >= 1 && max_frame_pixels <= kMaxFramePixels,
          "max-frame-pixels must be 1 .. " + std::to_string(kMaxFramePixels) +
              " (a raw frame's payload within " + std::to_string(protocol::kMaxPayloadBytes) +
              " bytes)");
  for (const double t : {idle_timeout_s, read_timeout_s, write_timeout_s, shutdown_grace_s}) {
    require(std::isfinite(t) && t > 0, "timeouts must be positive numbers of seconds");
  }
  require(std::isfinite(stats_interval_s) && stats_interval_s >= 0,
          "stats-interval must be 0 (off) or positive");
  require(http_port <= 65535, "http-port must be a port number (or negative: off)");
  require(max_http_request_bytes >= 1024, "max-http-request-bytes must be at least 1024");
  require(tls_certificate_file.empty() == tls_key_file.empty(),
          "tls-cert and tls-key go together: the certificate and its key");
  require(tls_client_ca_file.empty() || !tls_certificate_file.empty(),
          "tls-client-ca needs tls-cert and tls-key: client certificates are asked for in TLS");
}

std::string ServerConfig::describe() const {
  std::ostringstream out;
  for (const auto& d : datasets) out << "  dataset           " << d.string() << "\n";
  out << "  partition-map     " << (partition_map.empty() ? "(none)" : partition_map.string())
      << "\n";
  out << "  listen            " << listen_address << ":" << port << "\n"
      << "  threads           " << (threads == 0 ? hardware_threads() : threads) << " event loops\n"
      << "  max-connections   " << max_connections << "\n"
      << "  per subject       "
      << (max_connections_per_subject == 0
              ? std::string("no connection limit")
              : std::to_string(max_connections_per_subject) + " connections")
      << ", "
      << (renders_per_second_per_subject == 0
              ? std::string("no render limit")
              : fmt::format("{} renders/s (burst {})", renders_per_second_per_subject,
                            render_burst > 0 ? render_burst
                                             : std::max(1.0, renders_per_second_per_subject)))
      << "\n"
      << "  max-request-bytes " << max_request_bytes << "\n"
      << "  max-in-flight     " << max_in_flight << " per connection\n"
      << "  max-queued-bytes  " << max_queued_bytes << " per connection\n"
      << "  max-frame-pixels  " << max_frame_pixels << " per RENDER\n"
      << "  jpeg-dct          " << to_string(jpeg_dct) << " (RENDER's JPEG frames)\n"
      << "  timeouts          idle " << idle_timeout_s << " s, read " << read_timeout_s
      << " s, write " << write_timeout_s << " s, shutdown grace " << shutdown_grace_s << " s\n"
      << "  cache-bytes       " << cache_bytes << "\n"
      << "  access-token      " << (access_token.empty() ? "(none)" : "(set)") << "\n"
      << "  token-secret-file "
      << (token_secret_file.empty() ? "(none: no signed tokens)" : token_secret_file.string())
      << "\n"
      << "  tls               "
      << (tls_certificate_file.empty()
              ? std::string("(off: plain TCP)")
              : "certificate " + tls_certificate_file.string() + ", key " + tls_key_file.string() +
                    (tls_client_ca_file.empty()
                         ? std::string(", no client certificates")
                         : ", client certificates signed by " + tls_client_ca_file.string()))
      << "\n"
      << "  access-log        " << (access_log.empty() ? "(off)" : access_log) << "\n"
      << "  stats-interval    " << stats_interval_s << " s\n"
      << "  verify            " << (verify == Verify::kFull ? "full" : "structure") << "\n";
  out << "  http              ";
  if (http_port < 0) {
    out << "(off)\n";
  } else {
    out << listen_address << ":" << http_port << ", viewer "
        << (web_root.empty() ? std::string("(none)") : web_root.string()) << ", origins";
    if (allowed_origins.empty()) out << " (the page's own)";
    for (const std::string& origin : allowed_origins) out << " " << origin;
    out << ", requests up to " << max_http_request_bytes << " bytes\n";
  }
  return out.str();
}

namespace server {

protocol::Stats Shared::stats() const {
  protocol::Stats s;
  s.uptime_ms = micros_between(started, std::chrono::steady_clock::now()) / 1000;
  s.loops = static_cast<std::uint32_t>(loops.size());
  LogHistogram queue, render;
  for (const Loop* loop : loops) {
    const LoopStats& l = const_cast<Loop*>(loop)->stats();
    s.connections_open += l.connections_open.load(std::memory_order_relaxed);
    s.connections_total += l.connections_total.load(std::memory_order_relaxed);
    s.requests += l.requests.load(std::memory_order_relaxed);
    s.errors += l.errors.load(std::memory_order_relaxed);
    s.renders += l.renders.load(std::memory_order_relaxed);
    s.image_parts += l.image_parts.load(std::memory_order_relaxed);
    s.bytes_in += l.bytes_in.load(std::memory_order_relaxed);
    s.bytes_out += l.bytes_out.load(std::memory_order_relaxed);
    s.cache_hits += l.cache_hits.load(std::memory_order_relaxed);
    s.cache_misses += l.cache_misses.load(std::memory_order_relaxed);
    queue.merge(l.queue_us.snapshot());
    render.merge(l.render_us.snapshot());
  }
  s.queue_p50_us = static_cast<std::uint32_t>(queue.percentile(0.5));
  s.queue_p99_us = static_cast<std::uint32_t>(queue.percentile(0.99));
  s.render_p50_us = static_cast<std::uint32_t>(render.percentile(0.5));
  s.render_p99_us = static_cast<std::uint32_t>(render.percentile(0.99));
  return s;
}

}  // namespace server

namespace {

// The TLS context of the protocol listener: TLS 1.2 and later, the configured certificate and
// key, and the client CA when client certificates are required. Throws lf::Error naming a file
// it cannot load.
std::shared_ptr<asio::ssl::context> tls_context(const ServerConfig& config) {
  auto context = std::make_shared<asio::ssl::context>(asio::ssl::context::tls_server);
  context->set_options(asio::ssl::context::default_workarounds | asio::ssl::context::no_sslv2 |
                       asio::ssl::context::no_sslv3 | asio::ssl::context::no_tlsv1 |
                       asio::ssl::context::no_tlsv1_1 | asio::ssl::context::single_dh_use);
  SSL_CTX_set_min_proto_version(context->native_handle(), TLS1_2_VERSION);
  const auto load = [](const std::filesystem::path& file, const char* what, auto&& how) {
    error_code ec;
    how(ec);
    if (ec) {
      throw Error("cannot load the TLS " + std::string(what) + " " + file.string() + ": " +
                  ec.message());
    }
  };
  load(config.tls_certificate_file, "certificate", [&](error_code& ec) {
    context->use_certificate_chain_file(config.tls_certificate_file.string(), ec);
  });
  load(config.tls_key_file, "key", [&](error_code& ec) {
    context->use_private_key_file(config.tls_key_file.string(), asio::ssl::context::pem, ec);
  });
  if (SSL_CTX_check_private_key(context->native_handle()) != 1) {
    throw Error("the TLS key " + config.tls_key_file.string() + " is not the key of " +
                config.tls_certificate_file.string());
  }
  if (!config.tls_client_ca_file.empty()) {
    load(config.tls_client_ca_file, "client CA file", [&](error_code& ec) {
      context->load_verify_file(config.tls_client_ca_file.string(), ec);
    });
    context->set_verify_mode(asio::ssl::verify_peer | asio::ssl::verify_fail_if_no_peer_cert);
  }
  return context;
}

}  // namespace

struct Server::Impl {
  ServerConfig config;
  server::Catalog catalog;
  std::unique_ptr<server::TileStore> tiles;  // before the loops, which read it
  std::vector<std::unique_ptr<server::Loop>> loops;
  std::unique_ptr<server::Shared> shared;
  std::unique_ptr<tcp::acceptor> acceptor;
  // Null: the protocol listener is plain TCP. Replaced by SIGHUP's reload (on loop 0), read by
  // the loops that start sessions; a session's stream keeps the context it began with.
  std::atomic<std::shared_ptr<asio::ssl::context>> tls;
  std::unique_ptr<asio::signal_set> reload_signals;
  std::unique_ptr<tcp::acceptor> http_acceptor;  // null when the HTTP listener is off
  std::unique_ptr<asio::signal_set> signals;
  std::unique_ptr<asio::steady_timer> stats_timer;
  std::unique_ptr<asio::steady_timer> grace_timer;
  std::unique_ptr<asio::steady_timer> drain_timer;
  std::vector<asio::executor_work_guard<asio::io_context::executor_type>> guards;
  std::size_t next_loop = 0;
  std::once_flag stopping;
  protocol::Stats last_stats;
  std::chrono::steady_clock::time_point last_stats_time;

  server::Loop& loop0() { return *loops.front(); }
  // Binds a listening socket on the configured address.
  std::unique_ptr<tcp::acceptor> listen(std::uint16_t port, const char* what);
  // Accepts on `on`, handing each connection to the next loop in turn, where start(loop, socket)
  // makes its session.
  template <class Start>
  void accept(tcp::acceptor& on, Start start);
  void accept();
  void reject(server::Loop& loop, tcp::socket socket, bool http);
  void schedule_stats();
  // SIGHUP: the token secret and the TLS certificate, key and client CA read again; new
  // connections get them, open ones keep what they have. What cannot be read is kept as it was.
  void reload();
  void await_reload();
  void shutdown();
  void watch_drained();
};

Server::Server(ServerConfig config) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  config.validate();
  s.config = std::move(config);
  // Read first: a missing secret is a start-up error before any dataset is verified.
  const std::string token_secret = s.config.token_secret_file.empty()
                                       ? std::string()
                                       : auth::read_secret_file(s.config.token_secret_file);
  for (const auto& path : s.config.datasets) {
    std::string name = path.filename().string();
    if (name.empty()) name = path.parent_path().filename().string();
    if (s.catalog.find(name) >= 0) throw Error("two datasets are named \"" + name + "\"");
    spdlog::info("opening dataset {} ({})", name, path.string());
    s.catalog.add(name, std::make_unique<Dataset>(Dataset::open(path, s.config.verify)));
  }
  server::PartitionMap map;
  if (!s.config.partition_map.empty()) map = server::load_partition_map(s.config.partition_map);
  server::apply_partition_map(map, s.config.partition_map, s.catalog);
  for (const server::CatalogEntry& e : s.catalog.entries()) {
    if (e.holders.empty()) continue;
    spdlog::info("dataset {}: {} parts in the partition map, this server holds cameras {}..{}",
                 e.name, e.holders.size(), e.dataset->part().first, e.dataset->part().end - 1);
  }
  const int loops = s.config.threads == 0 ? hardware_threads() : s.config.threads;
  s.tiles = std::make_unique<server::TileStore>(s.catalog, s.config.cache_bytes, loops);
  for (int i = 0; i < loops; ++i) s.loops.push_back(std::make_unique<server::Loop>(i, *s.tiles));
  s.shared = std::make_unique<server::Shared>(s.config, s.catalog);
  for (auto& loop : s.loops) s.shared->loops.push_back(loop.get());
  s.shared->set_gate(server::AccessGate(s.config.access_token, token_secret));
  if (!s.config.access_log.empty()) {
    std::shared_ptr<spdlog::sinks::sink> sink;
    if (s.config.access_log == "-") {
      sink = std::make_shared<spdlog::sinks::stderr_sink_mt>();
    } else {
      sink = std::make_shared<spdlog::sinks::basic_file_sink_mt>(s.config.access_log);
    }
    s.shared->access_log = std::make_shared<spdlog::logger>("access", sink);
    s.shared->access_log->set_pattern("[%Y-%m-%d %H:%M:%S.%e] %v");
    s.shared->access_log->flush_on(spdlog::level::info);
  }

  if (!s.config.tls_certificate_file.empty()) s.tls.store(tls_context(s.config));
  s.acceptor = s.listen(s.config.port, "");
  if (s.config.http_port >= 0) {
    if (s.config.web_root.empty()) {
      spdlog::warn(
          "no viewer files (--web-root): the HTTP listener serves the datasets, the "
          "metrics and the WebSocket only");
    } else {
      s.shared->web = server::StaticFiles::load(s.config.web_root);
      spdlog::info("viewer: {} files, {} bytes, from {}", s.shared->web.count(),
                   s.shared->web.bytes(), s.config.web_root.string());
    }
    s.http_acceptor = s.listen(static_cast<std::uint16_t>(s.config.http_port), "HTTP ");
  }
}

std::unique_ptr<tcp::acceptor> Server::Impl::listen(std::uint16_t port, const char* what) {
  error_code ec;
  const auto address = asio::ip::make_address(config.listen_address, ec);
  if (ec) throw Error("'" + config.listen_address + "' is not an IP address");
  auto bound = std::make_unique<tcp::acceptor>(loop0().io());
  const tcp::endpoint endpoint(address, port);
  bound->open(endpoint.protocol(), ec);
  if (!ec) bound->set_option(tcp::acceptor::reuse_address(true), ec);
  if (!ec) bound->bind(endpoint, ec);
  if (!ec) bound->listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    throw Error(std::string("cannot listen for ") + what + "connections on " +
                config.listen_address + ":" + std::to_string(port) + ": " + ec.message());
  }
  return bound;
}

Server::~Server() = default;

std::uint16_t Server::port() const {
  return impl_->acceptor->local_endpoint().port();
}

int Server::http_port() const {
  return impl_->http_acceptor ? impl_->http_acceptor->local_endpoint().port() : -1;
}

template <class Start>
void Server::Impl::accept(tcp::acceptor& on, Start start) {
  server::Loop& target = *loops[next_loop];
  next_loop = (next_loop + 1) % loops.size();
  on.async_accept(target.io(), [this, &on, &target, start](error_code ec, tcp::socket socket) {
    if (ec == asio::error::operation_aborted || !on.is_open()) return;
    if (ec) {
      spdlog::warn("accept failed: {}", ec.message());
    } else if (shared->open_connections.load() >= config.max_connections) {
      reject(target, std::move(socket), &on == http_acceptor.get());
    } else {
      // Counted here, on the accepting thread, so the limit holds exactly (HTTP and protocol
      // connections alike); the session uncounts itself when it is destroyed.
      shared->open_connections.fetch_add(1);
      asio::post(target.io(), [&target, start, socket = std::move(socket)]() mutable {
        start(target, std::move(socket));
      });
    }
    accept(on, start);
  });
}

void Server::Impl::accept() {
  accept(*acceptor, [this](server::Loop& loop, tcp::socket socket) {
    if (const std::shared_ptr<asio::ssl::context> context = tls.load()) {
      std::make_shared<server::TlsSession>(
          loop, *shared, asio::ssl::stream<tcp::socket>(std::move(socket), *context))
          ->start();
    } else {
      std::make_shared<server::TcpSession>(loop, *shared, std::move(socket))->start();
    }
  });
  if (http_acceptor) {
    accept(*http_acceptor, [this](server::Loop& loop, tcp::socket socket) {
      if (const std::shared_ptr<asio::ssl::context> context = tls.load()) {
        std::make_shared<server::HttpsSession>(
            loop, *shared,
            beast::ssl_stream<beast::tcp_stream>(beast::tcp_stream(std::move(socket)), *context))
            ->start();
      } else {
        std::make_shared<server::HttpSession>(loop, *shared, beast::tcp_stream(std::move(socket)))
            ->start();
      }
    });
  }
}

void Server::Impl::reject(server::Loop& loop, tcp::socket socket, bool http) {
  // Over the limit: tell the client why, in its protocol, then close.
  auto sock = std::make_shared<tcp::socket>(std::move(socket));
  const std::string why =
      "too many connections (limit " + std::to_string(config.max_connections) + ")";
  auto bytes = std::make_shared<std::vector<std::uint8_t>>();
  if (http) {
    const std::string response =
        "HTTP/1.1 503 Service Unavailable\r\nContent-Type: text/plain; charset=utf-8\r\n"
        "Connection: close\r\nContent-Length: " +
        std::to_string(why.size() + 1) + "\r\n\r\n" + why + "\n";
    bytes->assign(response.begin(), response.end());
  } else {
    *bytes = protocol::encode_frame(0, protocol::ErrorReply{protocol::ErrorCode::kBusy, why});
  }
  asio::post(loop.io(), [sock, bytes] {
    asio::async_write(*sock, asio::buffer(*bytes), [sock, bytes](error_code, std::size_t) {
      error_code ignored;
      sock->shutdown(tcp::socket::shutdown_both, ignored);
      sock->close(ignored);
    });
  });
}

void Server::Impl::schedule_stats() {
  if (config.stats_interval_s <= 0) return;
  stats_timer->expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(config.stats_interval_s)));
  stats_timer->async_wait([this](error_code ec) {
    if (ec) return;
    const protocol::Stats now = shared->stats();
    const auto t = std::chrono::steady_clock::now();
    const double dt = std::chrono::duration<double>(t - last_stats_time).count();
    const auto hits = now.cache_hits - last_stats.cache_hits,
               misses = now.cache_misses - last_stats.cache_misses;
    spdlog::info(
        "stats: {} connections, {:.1f} requests/s, {:.2f} MB/s out, {:.2f} MB/s in, cache hit {}, "
        "queue p50 {:.2f} ms p99 {:.2f} ms",
        now.connections_open, static_cast<double>(now.requests - last_stats.requests) / dt,
        static_cast<double>(now.bytes_out - last_stats.bytes_out) / dt / 1e6,
        static_cast<double>(now.bytes_in - last_stats.bytes_in) / dt / 1e6,
        hits + misses == 0 ? std::string("-")
                           : fmt::format("{:.1f}%", 100.0 * static_cast<double>(hits) /
                                                        static_cast<double>(hits + misses)),
        now.queue_p50_us / 1000.0, now.queue_p99_us / 1000.0);
    last_stats = now;
    last_stats_time = t;
    schedule_stats();
  });
}

void Server::Impl::shutdown() {
  std::call_once(stopping, [this] {
    asio::post(loop0().io(), [this] {
      spdlog::info("shutting down: no new connections, finishing work in flight");
      error_code ignored;
      acceptor->close(ignored);
      if (http_acceptor) http_acceptor->close(ignored);
      if (reload_signals) reload_signals->cancel(ignored);
      if (signals) signals->cancel(ignored);
      if (stats_timer) stats_timer->cancel();
      for (auto& loop : loops) {
        asio::post(loop->io(), [l = loop.get()] {
          // Copy: connections leave the set as they close.
          const std::vector<server::Connection*> open(l->connections().begin(),
                                                      l->connections().end());
          for (server::Connection* c : open) c->begin_shutdown();
          const std::vector<server::HttpSessionBase*> http(l->http_sessions().begin(),
                                                           l->http_sessions().end());
          for (server::HttpSessionBase* h : http) h->close();
        });
      }
      grace_timer = std::make_unique<asio::steady_timer>(loop0().io());
      grace_timer->expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(config.shutdown_grace_s)));
      grace_timer->async_wait([this](error_code ec) {
        if (ec) return;
        spdlog::warn("shutdown grace period over: closing the remaining connections");
        for (auto& loop : loops) {
          asio::post(loop->io(), [l = loop.get()] {
            const std::vector<server::Connection*> open(l->connections().begin(),
                                                        l->connections().end());
            for (server::Connection* c : open) c->close();
          });
        }
      });
      watch_drained();
    });
  });
}

void Server::Impl::watch_drained() {
  // Once every connection is gone, release the loops: each returns from run() when idle.
  if (!drain_timer) drain_timer = std::make_unique<asio::steady_timer>(loop0().io());
  drain_timer->expires_after(std::chrono::milliseconds(20));
  drain_timer->async_wait([this](error_code ec) {
    if (ec) return;
    if (shared->open_connections.load() > 0) {
      watch_drained();
      return;
    }
    if (grace_timer) grace_timer->cancel();
    guards.clear();
  });
}

void Server::run(bool handle_signals) {
  Impl& s = *impl_;
  spdlog::info("lfserver listening on {}:{} with {} event loops, serving {} dataset{}",
               s.config.listen_address, port(), s.loops.size(), s.catalog.entries().size(),
               s.catalog.entries().size() == 1 ? "" : "s");
  if (handle_signals) {
    s.signals = std::make_unique<asio::signal_set>(s.loop0().io(), SIGINT, SIGTERM);
    s.signals->async_wait([this](error_code ec, int signal) {
      if (ec) return;
      spdlog::info("received {}", signal == SIGINT ? "SIGINT" : "SIGTERM");
      stop();
    });
  }
  if (handle_signals) {
    s.reload_signals = std::make_unique<asio::signal_set>(s.loop0().io(), SIGHUP);
    s.await_reload();
  }
  s.stats_timer = std::make_unique<asio::steady_timer>(s.loop0().io());
  s.last_stats_time = std::chrono::steady_clock::now();
  s.schedule_stats();
  s.accept();
  // Work guards keep every loop running until shutdown has drained the connections.
  for (auto& loop : s.loops) s.guards.push_back(asio::make_work_guard(loop->io()));
  std::vector<std::jthread> threads;
  for (std::size_t i = 1; i < s.loops.size(); ++i)
    threads.emplace_back([&s, i] { s.loops[i]->io().run(); });
  s.loop0().io().run();
  threads.clear();
  spdlog::info("lfserver stopped");
}

void Server::Impl::await_reload() {
  reload_signals->async_wait([this](error_code ec, int) {
    if (ec) return;
    reload();
    await_reload();
  });
}

void Server::Impl::reload() {
  std::vector<std::string> reloaded;
  if (!config.token_secret_file.empty()) {
    try {
      shared->set_gate(server::AccessGate(config.access_token,
                                          auth::read_secret_file(config.token_secret_file)));
      reloaded.push_back("token secret " + config.token_secret_file.string());
    } catch (const Error& e) {
      spdlog::error("SIGHUP: keeping the token secret in use: {}", e.what());
    }
  }
  if (tls.load()) {
    try {
      tls.store(tls_context(config));
      reloaded.push_back("TLS certificate " + config.tls_certificate_file.string());
    } catch (const Error& e) {
      spdlog::error("SIGHUP: keeping the TLS certificate in use: {}", e.what());
    }
  }
  std::string what;
  for (const std::string& r : reloaded) what += (what.empty() ? "" : ", ") + r;
  spdlog::info("SIGHUP: reloaded {}; open connections carry on", what.empty() ? "nothing" : what);
}

void Server::stop() {
  impl_->shutdown();
}

}  // namespace lf
