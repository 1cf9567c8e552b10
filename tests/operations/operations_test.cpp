// Operations as a user runs them: the install (programs, files, a systemd unit systemd accepts),
// lfserver replicas behind a real HAProxy with the shipped configs/haproxy.cfg, and tiles through
// a real nginx proxy cache with the shipped configs/nginx-tile-cache.conf. Everything on loopback;
// HAProxy's and nginx's tests skip (saying so) where the program is absent.
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http.hpp>
#include <csignal>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include <fmt/format.h>

#include "common/crc32.h"
#include "common/file_io.h"
#include "common/process.h"
#include "protocol/messages.h"
#include "testing/front_harness.h"
#include "testing/server_harness.h"

namespace lf {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace proto = protocol;
namespace fs = std::filesystem;
using testing::as;

using testing::config_file;
using testing::NginxCache;
using testing::replace_all;
using testing::required_program;

// One HTTP GET on a fresh connection, with extra header fields.
http::response<http::string_body> get(
    std::uint16_t port, const std::string& target,
    const std::vector<std::pair<std::string, std::string>>& fields = {}) {
  return testing::http_get(port, target, fields);
}

// ---- The install ---------------------------------------------------------------------------

TEST_CASE("cmake --install: programs, the viewer's files, the configuration and a valid unit") {
  testing::TempDir dir;
  const fs::path stage = dir / "stage";
  const auto installed = testing::run_command("DESTDIR=" + stage.string() + " cmake --install " +
                                              fs::current_path().string() + " 2>&1");
  REQUIRE_MESSAGE(installed.exit_code == 0, installed.output);
  // The prefix the build was configured with, as the manifest lists what it installed.
  const std::string manifest = read_text_file(fs::current_path() / "install_manifest.txt");
  const auto listed = [&](const std::string& tail) {
    std::istringstream lines(manifest);
    std::string line;
    while (std::getline(lines, line)) {
      if (line.ends_with(tail)) return fs::path(line);
    }
    FAIL("nothing installed as ..." << tail);
    return fs::path();
  };
  for (const char* p : {"/bin/lfserver", "/bin/lfloadgen", "/bin/lfgen", "/bin/lfrender"}) {
    const fs::path installed_program = stage / listed(p).relative_path();
    CHECK(::access(installed_program.c_str(), X_OK) == 0);
  }
  const fs::path web = stage / listed("/share/lightfield-serve/web/index.html").relative_path();
  CHECK(fs::exists(web.parent_path() / "paths"));
  const fs::path ini = stage / listed("/lightfield-serve/server.ini").relative_path();
  CHECK(read_text_file(ini).find("\ndataset = /var/lib/lightfield-serve/datasets/default\n") !=
        std::string::npos);
  CHECK(fs::exists(stage / listed("/doc/lightfield-serve/operations.md").relative_path()));
  CHECK(fs::exists(stage / listed("/examples/haproxy.cfg").relative_path()));

  // The unit names the installed program and configuration; systemd accepts it as it is (its
  // paths moved into the staging directory, where the program is) and rates its sandbox.
  const fs::path unit_path = listed("/systemd/system/lfserver.service");
  const std::string unit = read_text_file(stage / unit_path.relative_path());
  const fs::path bin = listed("/bin/lfserver");
  CHECK(unit.find("ExecStart=" + bin.string() + " --config " +
                  ini.string().substr(stage.string().size())) != std::string::npos);
  const fs::path analyze = find_program("systemd-analyze");
  if (analyze.empty()) {
    MESSAGE("skipped: systemd-analyze is not installed: the unit is not verified");
    return;
  }
  const fs::path staged_unit = dir / "lfserver.service";
  write_file_atomic(staged_unit,
                    replace_all(unit, "ExecStart=" + bin.string(),
                                "ExecStart=" + (stage / bin.relative_path()).string()));
  const auto verified =
      testing::run_command(analyze.string() + " verify --man=no " + staged_unit.string() + " 2>&1");
  CHECK_MESSAGE(verified.exit_code == 0, verified.output);
  CHECK_MESSAGE(verified.output.empty(), verified.output);
  const auto security = testing::run_command(analyze.string() + " security --offline=true " +
                                             staged_unit.string() + " 2>&1");
  const std::size_t at = security.output.find("Overall exposure level for lfserver.service: ");
  REQUIRE_MESSAGE(at != std::string::npos, security.output);
  const double exposure = std::stod(security.output.substr(at + 45));
  MESSAGE("systemd-analyze security: exposure " << exposure << " (0 safest, 10 unsandboxed)");
  CHECK(exposure <= 2.0);
}

// ---- Replicas behind HAProxy ---------------------------------------------------------------

// The hex after each `tcp-check send-binary` of the configuration, in order.
std::vector<std::string> check_sends(const std::string& config) {
  std::vector<std::string> out;
  std::istringstream lines(config);
  std::string line;
  while (std::getline(lines, line)) {
    const std::string key = "tcp-check send-binary ";
    const std::size_t at = line.find(key);
    if (at != std::string::npos && line.find('#') > at) out.push_back(line.substr(at + key.size()));
  }
  return out;
}

std::string hex(const std::vector<std::uint8_t>& bytes) {
  std::string out;
  for (const std::uint8_t b : bytes) out += fmt::format("{:02x}", b);
  return out;
}

TEST_CASE("HAProxy's health check sends a real HELLO and BYE, and expects a WELCOME") {
  const std::string config = config_file("haproxy.cfg");
  const std::vector<std::string> sends = check_sends(config);
  REQUIRE(sends.size() == 2);
  CHECK(sends[0] ==
        hex(proto::encode_frame(1, proto::Hello{.client_name = "haproxy", .access_token = ""})));
  CHECK(sends[1] == hex(proto::encode_frame(2, proto::Bye{})));
  // The expected bytes are a WELCOME's header up to its type.
  const std::string welcome = hex(proto::encode_frame(1, proto::Welcome{}));
  CHECK(config.find("tcp-check expect binary " + welcome.substr(0, 12) + "\n") !=
        std::string::npos);
}

// A server's counters, over a connection of its own.
proto::Stats stats_of(std::uint16_t port) {
  testing::Connection c(port);
  c.hello();
  c.send(2, proto::GetStats{});
  const auto r = c.receive();
  REQUIRE(r);
  return as<proto::Stats>(*r);
}

// What HAProxy's admin socket answers to one command.
std::string haproxy_command(const fs::path& socket_path, const std::string& command) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  REQUIRE(fd >= 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", socket_path.c_str());
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return {};
  }
  const std::string line = command + "\n";
  REQUIRE(::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size()));
  std::string out;
  char buffer[4096];
  for (ssize_t n; (n = ::read(fd, buffer, sizeof buffer)) > 0;) out.append(buffer, n);
  ::close(fd);
  return out;
}

// HAProxy running configs/haproxy.cfg with the replicas' ports and a frontend port of its own,
// plus an admin socket to read the servers' states from.
class Haproxy {
 public:
  Haproxy(const fs::path& program, const fs::path& dir, std::uint16_t replica_a,
          std::uint16_t replica_b)
      : socket_(dir / "haproxy.sock") {
    port_ = free_loopback_port();
    std::string config = config_file("haproxy.cfg");
    config = replace_all(config, "bind 127.0.0.1:7400", fmt::format("bind 127.0.0.1:{}", port_));
    config = replace_all(config, "127.0.0.1:7420", fmt::format("127.0.0.1:{}", replica_a));
    config = replace_all(config, "127.0.0.1:7430", fmt::format("127.0.0.1:{}", replica_b));
    config =
        replace_all(config, "    maxconn 8000\n",
                    "    maxconn 8000\n    stats socket " + socket_.string() + " level admin\n");
    write_file_atomic(dir / "haproxy.cfg", config);
    process_.emplace(
        std::vector<std::string>{program.string(), "-db", "-f", (dir / "haproxy.cfg").string()},
        dir / "haproxy.log");
  }
  std::uint16_t port() const { return port_; }
  std::string log() const { return process_->log(); }
  // The state HAProxy's checks give a server: "UP", "DOWN", "UP 1/2"...
  std::string state(const std::string& server) const {
    std::istringstream csv(haproxy_command(socket_, "show stat"));
    std::string line;
    while (std::getline(csv, line)) {
      std::vector<std::string> cells;
      std::istringstream fields(line);
      for (std::string cell; std::getline(fields, cell, ',');) cells.push_back(cell);
      if (cells.size() > 17 && cells[0] == "lfservers" && cells[1] == server) return cells[17];
    }
    return {};
  }

 private:
  fs::path socket_;
  std::uint16_t port_ = 0;
  std::optional<ChildProcess> process_;
};

proto::Render small_render(double x) {
  return proto::Render{.dataset = "raw",
                       .eye = {x, -0.05, 5},
                       .look_at = {0, 0, -3},
                       .fov_y_degrees = 20,
                       .width = 48,
                       .height = 32,
                       .scheme = 1};
}

TEST_CASE("replicas behind a real HAProxy: balanced, a draining replica leaves losing nothing") {
  const fs::path haproxy = required_program("haproxy");
  if (haproxy.empty()) return;
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  const std::vector<std::string> args = {"--dataset", (dir / "raw").string(), "--threads", "1"};
  fs::create_directories(dir / "a");
  fs::create_directories(dir / "b");
  testing::ServerProcess a(dir / "a", args), b(dir / "b", args);
  Haproxy proxy(haproxy, dir.path(), a.port(), b.port());
  REQUIRE_MESSAGE(
      testing::wait_until(
          [&] { return proxy.state("replica-a") == "UP" && proxy.state("replica-b") == "UP"; },
          std::chrono::seconds(20)),
      "the replicas did not come up in HAProxy:\n"
          << proxy.log());

  // Least connections: six clients, three on each.
  std::vector<std::unique_ptr<testing::Connection>> clients;
  for (int i = 0; i < 6; ++i) {
    clients.push_back(std::make_unique<testing::Connection>(proxy.port()));
    clients.back()->hello();
  }
  // Each count includes the connection that asks (and may include a health check's): at least
  // four on each means three clients on each.
  CHECK(stats_of(a.port()).connections_open >= 4);
  CHECK(stats_of(b.port()).connections_open >= 4);

  // A render in flight on every client, then replica A is told to stop: every render is answered
  // (A finishes its own before closing), and A leaves HAProxy's pool.
  // Each render is followed by a PING: its PONG says the replica has read the render (one
  // stream, in order), so the stop comes after every render has arrived, not while one is still
  // in HAProxy's buffers.
  std::vector<bool> framed(clients.size(), false);
  for (std::size_t i = 0; i < clients.size(); ++i) {
    clients[i]->send(10, small_render(0.01 * static_cast<double>(i)));
    clients[i]->send(11, proto::Ping{.payload = i});
  }
  for (std::size_t i = 0; i < clients.size(); ++i) {
    while (true) {
      const auto r = clients[i]->receive();
      REQUIRE(r);
      if (r->header.request_id == 11) break;
      CHECK(as<proto::Frame>(*r).width == 48);
      framed[i] = true;
    }
  }
  int a_exit = -2;
  std::thread stopping([&] { a_exit = a.stop(SIGTERM); });
  for (std::size_t i = 0; i < clients.size(); ++i) {
    if (framed[i]) continue;
    const auto r = clients[i]->receive();
    CHECK(r);
    if (r) CHECK(as<proto::Frame>(*r).width == 48);
  }
  stopping.join();
  CHECK(a_exit == 0);
  CHECK(testing::wait_until([&] { return proxy.state("replica-a") == "DOWN"; },
                            std::chrono::seconds(10)));
  // New clients all reach B and are served.
  const std::uint64_t before = stats_of(b.port()).connections_total;
  for (int i = 0; i < 8; ++i) {
    testing::Connection c(proxy.port());
    c.hello();
    c.send(3, small_render(0.02));
    const auto r = c.receive();
    REQUIRE(r);
    as<proto::Frame>(*r);
  }
  // All on B: eight clients, the connection asking (health checks may add more).
  CHECK(stats_of(b.port()).connections_total >= before + 8 + 1);
}

// A CSV file's rows as maps from its header's names.
std::vector<std::map<std::string, std::string>> read_csv(const fs::path& file) {
  std::istringstream in(read_text_file(file));
  std::string line;
  std::vector<std::string> names;
  std::vector<std::map<std::string, std::string>> rows;
  const auto split = [](const std::string& text) {
    std::vector<std::string> cells;
    std::istringstream fields(text);
    for (std::string cell; std::getline(fields, cell, ',');) cells.push_back(cell);
    return cells;
  };
  if (std::getline(in, line)) names = split(line);
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = split(line);
    std::map<std::string, std::string> row;
    for (std::size_t i = 0; i < names.size() && i < cells.size(); ++i) row[names[i]] = cells[i];
    rows.push_back(std::move(row));
  }
  return rows;
}

TEST_CASE("failover: 200 clients per model through HAProxy carry on when a replica dies") {
  const fs::path haproxy = required_program("haproxy");
  if (haproxy.empty()) return;
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  const std::vector<std::string> args = {"--dataset", (dir / "tiled").string(), "--threads", "1"};
  fs::create_directories(dir / "a");
  fs::create_directories(dir / "b");
  testing::ServerProcess a(dir / "a", args), b(dir / "b", args);
  Haproxy proxy(haproxy, dir.path(), a.port(), b.port());
  REQUIRE_MESSAGE(
      testing::wait_until(
          [&] { return proxy.state("replica-a") == "UP" && proxy.state("replica-b") == "UP"; },
          std::chrono::seconds(20)),
      "the replicas did not come up in HAProxy:\n"
          << proxy.log());

  // One load generator per model, all at once, each bounded by time; the on-demand clients
  // cache few images, so they keep fetching.
  constexpr double kRunSeconds = 8;
  const std::vector<std::string> modes = {"local", "remote", "ondemand"};
  std::vector<std::unique_ptr<ChildProcess>> loads;
  for (const std::string& mode : modes) {
    loads.push_back(std::make_unique<ChildProcess>(
        std::vector<std::string>{testing::program("lfloadgen"),
                                 "--server",
                                 fmt::format("127.0.0.1:{}", proxy.port()),
                                 "--dataset",
                                 "tiled",
                                 "--mode",
                                 mode,
                                 "--clients",
                                 "200",
                                 "--frames",
                                 "100000",
                                 "--duration",
                                 fmt::format("{}", kRunSeconds),
                                 "--size",
                                 "32",
                                 "--cache-images",
                                 "4",
                                 "--save-frames",
                                 "0",
                                 "--timeout",
                                 "30000",
                                 "--out",
                                 (dir / mode).string(),
                                 "--quiet"},
        dir / ("lfloadgen-" + mode + ".log")));
  }
  // A third of the way in, replica A dies without a word.
  std::this_thread::sleep_for(std::chrono::duration<double>(kRunSeconds / 3));
  CHECK(a.stop(SIGKILL) == -1);
  const auto killed_at = std::chrono::steady_clock::now();
  for (std::size_t m = 0; m < modes.size(); ++m) {
    CAPTURE(modes[m]);
    const int status = loads[m]->wait();
    CHECK_MESSAGE(status == 0, loads[m]->log());
    const auto summary = read_csv(dir / modes[m] / "summary.csv");
    REQUIRE(summary.size() == 1);
    const auto& s = summary.front();
    // Every client carried on: none failed for good, nothing arrived wrong.
    CHECK(s.at("clients") == "200");
    CHECK(s.at("failed_clients") == "0");
    CHECK(s.at("checksum_errors") == "0");
    CHECK(std::stoi(s.at("frames")) > 200);
    // Clients on A came back through B. At most the frame each of them had under way is lost.
    const int reconnects = std::stoi(s.at("reconnects"));
    const int lost = std::stoi(s.at("frames_lost"));
    if (modes[m] != "local") CHECK(reconnects > 0);  // local clients may be done with the server
    CHECK(lost <= reconnects);
    // The longest a frame took that a reconnect delayed.
    double stall_ms = 0;
    for (const auto& row : read_csv(dir / modes[m] / "frames.csv")) {
      if (row.at("reconnects") != "0") stall_ms = std::max(stall_ms, std::stod(row.at("total_ms")));
    }
    MESSAGE(modes[m] << ": " << s.at("frames") << " frames, " << reconnects << " reconnects, "
                     << s.at("frames_retried") << " frames completed late, " << lost
                     << " lost; longest delayed frame " << stall_ms << " ms");
  }
  // B served everyone after A's death (and HAProxy took A out).
  CHECK(proxy.state("replica-a") == "DOWN");
  CHECK(std::chrono::steady_clock::now() - killed_at < std::chrono::seconds(60));
  CHECK(b.running());
}

// ---- Tiles through an nginx cache ------------------------------------------------------------

// The count of HTTP requests an lfserver has answered, from its /metrics.
double http_requests(std::uint16_t port) {
  const std::string text = get(port, "/metrics").body();
  const std::string key = "lfserver_http_requests_total{loop=\"0\"} ";
  const std::size_t at = text.find(key);
  REQUIRE(at != std::string::npos);
  return std::stod(text.substr(at + key.size()));
}

TEST_CASE("tiles through a real nginx cache: the second pass never reaches lfserver") {
  const fs::path nginx = required_program("nginx");
  if (nginx.empty()) return;
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  fs::create_directories(dir / "web");
  write_file_atomic(dir / "web" / "index.html", std::string_view("<!doctype html>"));
  testing::ServerProcess server(
      dir.path(), {"--dataset", (dir / "tiled").string(), "--threads", "1", "--http-port", "0",
                   "--web-root", (dir / "web").string()});
  fs::create_directories(dir / "nginx");
  NginxCache cache(nginx, dir / "nginx", server.http_port());

  // Every tile of the dataset (5x4 cameras, 3 rows of 4 tiles), through the cache twice.
  std::vector<std::string> paths;
  for (int j = 0; j < 5; ++j) {
    for (int k = 0; k < 4; ++k) {
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 4; ++c) {
          paths.push_back(fmt::format("/datasets/tiled/cameras/{}/{}/tiles/{}/{}", j, k, r, c));
        }
      }
    }
  }
  std::vector<std::string> first;
  for (const std::string& p : paths) {
    const auto r = get(cache.port(), p);
    REQUIRE(r.result() == http::status::ok);
    CHECK(r["X-Cache-Status"] == "MISS");
    // Nothing served wrong: the bytes are those the CRC-32 names, and lfserver's own.
    const auto& body = r.body();
    CHECK(fmt::format("{:08x}", crc32({reinterpret_cast<const std::uint8_t*>(body.data()),
                                       body.size()})) == r["X-Lightfield-CRC32"]);
    first.push_back(body);
  }
  CHECK(get(server.http_port(), paths[7]).body() == first[7]);
  const double before = http_requests(server.http_port());
  for (std::size_t i = 0; i < paths.size(); ++i) {
    const auto r = get(cache.port(), paths[i]);
    CHECK(r["X-Cache-Status"] == "HIT");
    CHECK(r.body() == first[i]);
  }
  // A byte range of a cached tile, served by the cache.
  const auto part = get(cache.port(), paths[3], {{"Range", "bytes=4-11"}});
  CHECK(part.result() == http::status::partial_content);
  CHECK(part.body() == first[3].substr(4, 8));
  // Only the metrics request that read `before` was answered since.
  CHECK(http_requests(server.http_port()) == before + 1);
}

TEST_CASE("lfloadgen through the nginx cache: local and on-demand tiles, the second run cached") {
  const fs::path nginx = required_program("nginx");
  if (nginx.empty()) return;
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  testing::ServerProcess server(dir.path(), {"--dataset", (dir / "tiled").string(), "--threads",
                                             "1", "--http-port", "0", "--web-root", ""});
  fs::create_directories(dir / "nginx");
  NginxCache cache(nginx, dir / "nginx", server.http_port());

  constexpr int kClients = 12;
  // One run of a model: metadata over the protocol, every tile through the cache. Returns the
  // tiles its clients fetched.
  const auto run = [&](const std::string& mode, const std::string& name) {
    ChildProcess load({testing::program("lfloadgen"),
                       "--server",
                       fmt::format("127.0.0.1:{}", server.port()),
                       "--http-tiles",
                       fmt::format("127.0.0.1:{}", cache.port()),
                       "--dataset",
                       "tiled",
                       "--mode",
                       mode,
                       "--clients",
                       std::to_string(kClients),
                       "--frames",
                       "20",
                       "--size",
                       "32",
                       "--cache-images",
                       "4",
                       "--save-frames",
                       "0",
                       "--out",
                       (dir / name).string(),
                       "--quiet"},
                      dir / (name + ".log"));
    CHECK_MESSAGE(load.wait() == 0, load.log());
    const auto summary = read_csv(dir / name / "summary.csv");
    REQUIRE(summary.size() == 1);
    CHECK(summary.front().at("failed_clients") == "0");
    CHECK(summary.front().at("checksum_errors") == "0");
    CHECK(summary.front().at("frames") == std::to_string(kClients * 20));
    long fetched = 0;
    for (const auto& row : read_csv(dir / name / "frames.csv")) {
      CHECK(row.at("status") == "ok");
      fetched += std::stol(row.at("images_fetched"));
    }
    return fetched;
  };
  for (const std::string mode : {"ondemand", "local"}) {
    CAPTURE(mode);
    run(mode, mode + "-1");
    // The second run: every tile from the cache. lfserver's HTTP listener answers only each
    // client's look-up of the dataset's version (GET /datasets/, revalidated) and the metrics.
    const double before = http_requests(server.http_port());
    const long fetched = run(mode, mode + "-2");
    const double answered = http_requests(server.http_port()) - before;
    MESSAGE(mode << ": " << fetched << " tiles fetched through the cache, " << answered
                 << " requests reached lfserver");
    CHECK(fetched > 10 * kClients);
    CHECK(answered <= kClients + 1);
  }
}

}  // namespace
}  // namespace lf
