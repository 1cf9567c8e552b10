// The servers lfbench server measures, started as child processes on loopback, and the tiles
// both serve: lfserver from the dataset's mapping, nginx from a directory of the same bytes.
#include <grp.h>
#include <pwd.h>
#include <signal.h>
#include <unistd.h>

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <algorithm>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>
#include <deque>
#include <fstream>
#include <functional>
#include <set>
#include <thread>

#include "client/connection.h"
#include "common/error.h"
#include "common/file_io.h"
#include "convert/convert.h"
#include "lfbench/server_bench.h"

namespace lf::bench {

namespace asio = boost::asio;
namespace fs = std::filesystem;
namespace proto = protocol;
using asio::ip::tcp;
using Clock = std::chrono::steady_clock;

namespace {

// A line of /proc/PID/status in kB ("VmRSS:   1234 kB"), as bytes; 0 when it is not there.
std::uint64_t status_kb_as_bytes(int pid, const std::string& key) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key, 0) == 0) return std::stoull(line.substr(key.size())) * 1024;
  }
  return 0;
}

class ServerProcess final : public ServerUnderTest {
 public:
  ServerProcess(const std::vector<std::string>& argv, const fs::path& log, bool tree)
      : process_(argv, log), tree_(tree) {}
  ~ServerProcess() override { process_.stop(SIGTERM, 15); }
  std::uint16_t port() const override { return port_; }
  std::uint16_t http_port() const override { return http_port_; }
  CpuTime cpu() const override {
    return tree_ ? process_tree_cpu(process_.pid()) : process_cpu(process_.pid());
  }
  std::vector<pid_t> serving_processes() const override {
    return tree_ ? child_processes(process_.pid()) : std::vector<pid_t>{process_.pid()};
  }
  std::uint64_t resident_bytes() const override { return status_bytes("VmRSS:"); }
  std::uint64_t peak_resident_bytes() const override { return status_bytes("VmHWM:"); }
  ChildProcess& process() { return process_; }
  void set_port(std::uint16_t port) { port_ = port; }
  void set_http_port(std::uint16_t port) { http_port_ = port; }

 private:
  std::uint64_t status_bytes(const std::string& key) const {
    return status_kb_as_bytes(process_.pid(), key);
  }
  ChildProcess process_;
  bool tree_;  // workers are child processes (nginx)
  std::uint16_t port_ = 0, http_port_ = 0;
};

bool accepts_connections(std::uint16_t port) {
  asio::io_context io;
  tcp::socket socket(io);
  boost::system::error_code ec;
  socket.connect({asio::ip::address_v4::loopback(), port}, ec);
  return !ec;
}

// A proxy process in front of a server: its port, and both processes' CPU time.
class Front final : public ServerUnderTest {
 public:
  Front(std::unique_ptr<ServerProcess> proxy, const ServerUnderTest& behind)
      : proxy_(std::move(proxy)), behind_(behind) {}
  std::uint16_t port() const override { return proxy_->port(); }
  CpuTime cpu() const override { return proxy_->cpu() + behind_.cpu(); }
  // The server's behind it: the proxy's own memory is not what a measurement is after.
  std::uint64_t resident_bytes() const override { return behind_.resident_bytes(); }
  std::uint64_t peak_resident_bytes() const override { return behind_.peak_resident_bytes(); }

 private:
  std::unique_ptr<ServerProcess> proxy_;
  const ServerUnderTest& behind_;
};

// Starts a proxy on a port that was free a moment ago, until it accepts connections; tries
// another port if that one was taken meanwhile. `start` writes its configuration for a port and
// starts it.
std::unique_ptr<ServerProcess> start_on_free_port(
    const std::string& name,
    const std::function<std::unique_ptr<ServerProcess>(std::uint16_t)>& start,
    const std::function<std::string()>& logs) {
  std::string failure;
  for (int attempt = 0; attempt < 3; ++attempt) {
    const std::uint16_t port = free_loopback_port();
    auto server = start(port);
    server->set_port(port);
    const auto deadline = Clock::now() + std::chrono::seconds(10);
    while (server->process().running() && !accepts_connections(port) && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (server->process().running() && accepts_connections(port)) {
      // Worker processes are up once the master has forked them; give them a moment to start.
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      return server;
    }
    failure = server->process().log() + logs();
    if (failure.find("Address already in use") == std::string::npos &&
        failure.find("cannot bind") == std::string::npos) {
      break;
    }
  }
  throw Error(name + " did not start:\n" + failure);
}

// The user nginx's workers run as when it is started as root: nobody, with its own group.
std::string worker_user() {
  if (::geteuid() != 0) return "";
  const passwd* pw = ::getpwnam("nobody");
  if (pw == nullptr) return "";
  const group* gr = ::getgrgid(pw->pw_gid);
  return gr == nullptr ? std::string("nobody") : std::string("nobody ") + gr->gr_name;
}

}  // namespace

std::unique_ptr<ServerUnderTest> start_lfserver(const ServerBenchSettings& s, const fs::path& dir,
                                                int threads,
                                                const std::vector<std::string>& extra_args) {
  fs::create_directories(dir);
  const fs::path port_file = dir / "port", http_port_file = dir / "http-port";
  fs::remove(port_file);
  fs::remove(http_port_file);
  const bool http =
      std::find(extra_args.begin(), extra_args.end(), "--http-port") != extra_args.end();
  std::vector<std::string> argv{s.lfserver.string(),
                                "--dataset",
                                s.dataset.string(),
                                "--port",
                                "0",
                                "--port-file",
                                port_file.string(),
                                "--threads",
                                std::to_string(threads),
                                "--stats-interval",
                                "0",
                                "--verify",
                                "structure",
                                "--max-connections",
                                "4096",
                                "--log-level",
                                "warn"};
  argv.insert(argv.end(), extra_args.begin(), extra_args.end());
  if (http) argv.insert(argv.end(), {"--http-port-file", http_port_file.string()});
  auto server = std::make_unique<ServerProcess>(argv, dir / "lfserver.log", false);
  const auto deadline = Clock::now() + std::chrono::seconds(60);
  while (!fs::exists(port_file) || (http && !fs::exists(http_port_file))) {
    if (!server->process().running())
      throw Error("lfserver exited at start-up:\n" + server->process().log());
    if (Clock::now() > deadline)
      throw Error("lfserver did not start within 60 s:\n" + server->process().log());
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  server->set_port(static_cast<std::uint16_t>(std::stoi(read_text_file(port_file))));
  if (http) {
    server->set_http_port(static_cast<std::uint16_t>(std::stoi(read_text_file(http_port_file))));
  }
  return server;
}

std::unique_ptr<ServerUnderTest> start_floor_server(const fs::path& dir, const std::string& io,
                                                    std::size_t reply_bytes) {
  fs::create_directories(dir);
  const fs::path port_file = dir / "port";
  fs::remove(port_file);
  auto server = std::make_unique<ServerProcess>(
      std::vector<std::string>{fs::read_symlink("/proc/self/exe").string(), "floor-server",
                               "--port-file", port_file.string(), "--io", io, "--reply-bytes",
                               std::to_string(reply_bytes)},
      dir / "floor-server.log", false);
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while (!fs::exists(port_file)) {
    if (!server->process().running() || Clock::now() > deadline)
      throw Error("lfbench floor-server --io " + io + " did not start:\n" +
                  server->process().log());
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  server->set_port(static_cast<std::uint16_t>(std::stoi(read_text_file(port_file))));
  return server;
}

std::unique_ptr<ServerUnderTest> start_nginx(const ServerBenchSettings& s, const fs::path& dir,
                                             const fs::path& root, int workers) {
  fs::create_directories(dir / "tmp");
  // nginx cannot report a port it chose, so it is given one that was free a moment ago; if
  // another program takes it meanwhile, nginx fails to bind and another is tried.
  std::string failure;
  for (int attempt = 0; attempt < 3; ++attempt) {
    NginxSettings n;
    n.prefix = fs::absolute(dir);
    n.root = fs::absolute(root);
    n.port = free_loopback_port();
    n.workers = workers;
    n.user = worker_user();
    n.sendfile = s.nginx_sendfile;
    const fs::path conf = n.prefix / "nginx.conf";
    write_file_atomic(conf, nginx_config(n));
    fs::remove(n.prefix / "error.log");
    auto server = std::make_unique<ServerProcess>(
        std::vector<std::string>{s.nginx.string(), "-p", n.prefix.string() + "/", "-c",
                                 conf.string(), "-e", (n.prefix / "error.log").string(), "-g",
                                 "daemon off;"},
        n.prefix / "nginx.out", true);
    server->set_port(n.port);
    const auto deadline = Clock::now() + std::chrono::seconds(10);
    while (server->process().running() && !accepts_connections(n.port) && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (server->process().running() && accepts_connections(n.port)) {
      // The workers are up once the master has forked them; give them a moment to start.
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      return server;
    }
    std::error_code ec;
    failure =
        server->process().log() +
        (fs::exists(n.prefix / "error.log", ec) ? read_text_file(n.prefix / "error.log") : "");
    if (failure.find("Address already in use") == std::string::npos) break;
  }
  throw Error("nginx did not start:\n" + failure);
}

std::unique_ptr<ServerUnderTest> start_haproxy(const ServerBenchSettings& s, const fs::path& dir,
                                               const ServerUnderTest& lfserver) {
  fs::create_directories(dir);
  auto proxy = start_on_free_port(
      "haproxy",
      [&](std::uint16_t port) {
        const std::string config =
            "# Written by lfbench server: configs/haproxy.cfg's proxy, one backend, no checks.\n"
            "global\n  maxconn 8000\n"
            "defaults\n  mode tcp\n  timeout connect 2s\n  timeout client 300s\n"
            "  timeout server 300s\n"
            "frontend lightfield\n  bind 127.0.0.1:" +
            std::to_string(port) +
            "\n  default_backend lfservers\n"
            "backend lfservers\n  balance leastconn\n  server replica 127.0.0.1:" +
            std::to_string(lfserver.port()) + "\n";
        write_file_atomic(dir / "haproxy.cfg", config);
        return std::make_unique<ServerProcess>(
            std::vector<std::string>{s.haproxy.string(), "-db", "-f",
                                     (dir / "haproxy.cfg").string()},
            dir / "haproxy.log", false);
      },
      [] { return std::string(); });
  return std::make_unique<Front>(std::move(proxy), lfserver);
}

std::unique_ptr<ServerUnderTest> start_nginx_cache(const ServerBenchSettings& s,
                                                   const fs::path& dir,
                                                   const ServerUnderTest& lfserver) {
  const fs::path prefix = fs::absolute(dir);
  fs::create_directories(prefix / "tmp");
  fs::remove_all(prefix / "cache");
  fs::create_directories(prefix / "cache");
  // The cache is written by nginx's worker, which may run as another user.
  fs::permissions(prefix / "cache", fs::perms::all);
  auto proxy = start_on_free_port(
      "nginx",
      [&](std::uint16_t port) {
        NginxSettings n;
        n.prefix = prefix;
        n.port = port;
        n.user = worker_user();
        write_file_atomic(prefix / "nginx.conf",
                          nginx_cache_config(n, lfserver.http_port(), prefix / "cache"));
        fs::remove(prefix / "error.log");
        return std::make_unique<ServerProcess>(
            std::vector<std::string>{s.nginx.string(), "-p", prefix.string() + "/", "-c",
                                     (prefix / "nginx.conf").string(), "-e",
                                     (prefix / "error.log").string(), "-g", "daemon off;"},
            prefix / "nginx.out", true);
      },
      [&] {
        std::error_code ec;
        return fs::exists(prefix / "error.log", ec) ? read_text_file(prefix / "error.log")
                                                    : std::string();
      });
  return std::make_unique<Front>(std::move(proxy), lfserver);
}

std::vector<StoredTile> stored_tiles(const Dataset& dataset, const std::string& served_name) {
  const SlabGeometry& g = dataset.geometry();
  const TileGrid& grid = dataset.tile_grid();
  const std::string extension = dataset.spec().encoding == Encoding::kJpeg ? ".jpg" : ".rgb";
  std::vector<StoredTile> tiles;
  for (int camera = 0; camera < g.camera_count(); ++camera) {
    for (int tile = 0; tile < grid.count(); ++tile) {
      StoredTile t;
      t.camera = camera;
      t.tile = tile;
      t.request = convert::tile_request(served_name, g, grid, {camera, tile});
      t.bytes = dataset.tile_bytes(camera, tile);
      t.file = "/c" + std::to_string(camera) + "/t" + std::to_string(tile) + extension;
      t.url = convert::tile_url_path(served_name, g, grid, {camera, tile});
      tiles.push_back(std::move(t));
    }
  }
  return tiles;
}

void write_tile_files(const std::vector<StoredTile>& tiles, const fs::path& root) {
  fs::remove_all(root);
  // Plain writes, not atomic ones: this is a scratch copy, rewritten whole by every run.
  for (const StoredTile& t : tiles) {
    const fs::path file = root / t.file.substr(1);
    fs::create_directories(file.parent_path());
    std::ofstream out(file, std::ios::binary);
    out.write(reinterpret_cast<const char*>(t.bytes.data()),
              static_cast<std::streamsize>(t.bytes.size()));
    if (!out) throw Error("cannot write " + file.string());
  }
}

void verify_lfserver_tiles(std::uint16_t port, const std::vector<StoredTile>& tiles) {
  asio::io_context io;
  std::exception_ptr failure;
  asio::co_spawn(
      io,
      [&]() -> asio::awaitable<void> {
        auto c = std::make_shared<client::Connection>(io);
        co_await c->open("127.0.0.1", port, "lfbench-verify", "", std::chrono::seconds(10));
        // A window of requests in flight; replies to stored tiles come back in order.
        constexpr std::size_t kWindow = 32;
        std::deque<std::pair<std::uint32_t, const StoredTile*>> in_flight;
        std::size_t next = 0;
        while (next < tiles.size() || !in_flight.empty()) {
          while (next < tiles.size() && in_flight.size() < kWindow) {
            in_flight.emplace_back(c->send(tiles[next].request), &tiles[next]);
            ++next;
          }
          const auto [id, tile] = in_flight.front();
          in_flight.pop_front();
          const client::Reply r = co_await c->receive(id, std::chrono::seconds(30));
          c->forget(id);
          const auto* image = std::get_if<proto::ImageData>(&r.message);
          const std::string which =
              "camera " + std::to_string(tile->camera) + " tile " + std::to_string(tile->tile);
          if (image == nullptr)
            throw Error("lfserver did not answer GET_IMAGE for " + which + " with an IMAGE");
          if (!std::equal(image->data.begin(), image->data.end(), tile->bytes.begin(),
                          tile->bytes.end())) {
            throw Error("lfserver sent other bytes than the dataset's for " + which);
          }
        }
        c->close();
      },
      [&](std::exception_ptr e) { failure = e; });
  io.run();
  if (failure) std::rethrow_exception(failure);
}

proto::Stats lfserver_stats(std::uint16_t port) {
  asio::io_context io;
  std::exception_ptr failure;
  proto::Stats stats;
  asio::co_spawn(
      io,
      [&]() -> asio::awaitable<void> {
        auto c = std::make_shared<client::Connection>(io);
        co_await c->open("127.0.0.1", port, "lfbench-stats", "", std::chrono::seconds(10));
        const std::uint32_t id = c->send(proto::GetStats{});
        const client::Reply r = co_await c->receive(id, std::chrono::seconds(30));
        c->forget(id);
        const auto* reply = std::get_if<proto::Stats>(&r.message);
        if (reply == nullptr) throw Error("lfserver did not answer GET_STATS with STATS");
        stats = *reply;
        c->close();
      },
      [&](std::exception_ptr e) { failure = e; });
  io.run();
  if (failure) std::rethrow_exception(failure);
  return stats;
}

void verify_nginx_files(std::uint16_t port, const std::vector<StoredTile>& tiles) {
  asio::io_context io;
  // Seventeen files spread over the list, the first and the last among them.
  std::set<std::size_t> sample;
  for (std::size_t k = 0; k <= 16; ++k) sample.insert(k * (tiles.size() - 1) / 16);
  for (const std::size_t i : sample) {
    const StoredTile& t = tiles[i];
    tcp::socket socket(io);
    socket.connect({asio::ip::address_v4::loopback(), port});
    const std::string request =
        "GET " + t.file + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
    asio::write(socket, asio::buffer(request));
    std::string response;
    boost::system::error_code ec;
    asio::read(socket, asio::dynamic_buffer(response), ec);
    if (ec && ec != asio::error::eof) throw Error("nginx: reading " + t.file + ": " + ec.message());
    const std::size_t body = response.find("\r\n\r\n");
    if (response.rfind("HTTP/1.1 200", 0) != 0 || body == std::string::npos) {
      throw Error("nginx did not serve " + t.file + ": " + response.substr(0, response.find('\r')) +
                  " (as root its workers run as nobody, who must be able to read the files)");
    }
    const std::string_view data = std::string_view(response).substr(body + 4);
    if (!std::equal(data.begin(), data.end(), t.bytes.begin(), t.bytes.end(),
                    [](char a, std::uint8_t b) { return static_cast<std::uint8_t>(a) == b; })) {
      throw Error("nginx served other bytes than the dataset's for " + t.file);
    }
  }
}

}  // namespace lf::bench
