#include "testing/server_harness.h"

#include <csignal>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <fstream>
#include <limits>

#include "common/file_io.h"
#include "dataset/dataset.h"

namespace lf::testing {

namespace fs = std::filesystem;

ServerProcess::ServerProcess(const fs::path& dir, const std::vector<std::string>& args) {
  static int counter = 0;
  const std::string tag = std::to_string(::getpid()) + "-" + std::to_string(counter++);
  const fs::path port_file = dir / ("port-" + tag);
  const fs::path http_port_file = dir / ("http-port-" + tag);
  std::vector<std::string> argv = {
      program("lfserver"), "--port-file", port_file.string(), "--stats-interval", "0",
      "--log-level",       "debug"};
  // An ephemeral port unless the arguments name one (a server restarted on the same port).
  if (std::find(args.begin(), args.end(), "--port") == args.end())
    argv.insert(argv.end(), {"--port", "0"});
  argv.insert(argv.end(), args.begin(), args.end());
  const bool http = std::find(args.begin(), args.end(), "--http-port") != args.end();
  if (http) argv.insert(argv.end(), {"--http-port-file", http_port_file.string()});
  process_.emplace(argv, dir / ("server-" + tag + ".log"));
  // The port files appear (written atomically) once the server listens; the HTTP one, when
  // asked for, after the TCP one.
  const auto listening = [&] {
    return fs::exists(port_file) && (!http || fs::exists(http_port_file));
  };
  const bool ready =
      wait_until([&] { return listening() || !process_->running(); }, std::chrono::seconds(30));
  if (!ready) FAIL("lfserver did not start within 30 s:\n" << log());
  if (!listening()) FAIL("lfserver exited at start-up:\n" << log());
  port_ = static_cast<std::uint16_t>(std::stoi(read_text_file(port_file)));
  if (http) http_port_ = static_cast<std::uint16_t>(std::stoi(read_text_file(http_port_file)));
}

int ServerProcess::stop(int signal) {
  // The server's own grace period is shorter; a server that outlives this is a failure anyway.
  return process_->stop(signal, 60);
}

void ServerProcess::signal(int signal) {
  ::kill(process_->pid(), signal);
}

bool ServerProcess::running() {
  return process_->running();
}

std::string ServerProcess::log() const {
  return process_->log();
}

std::uint64_t ServerProcess::resident_bytes() const {
  std::ifstream in("/proc/" + std::to_string(process_->pid()) + "/status");
  std::string key;
  while (in >> key) {
    if (key == "VmRSS:") {
      std::uint64_t kib = 0;
      in >> kib;
      return kib * 1024;
    }
    in.ignore(std::numeric_limits<std::streamsize>::max(), '\n');
  }
  FAIL("no VmRSS for lfserver (pid " << process_->pid() << ")");
  return 0;
}

Connection::Connection(std::uint16_t port, int receive_buffer_bytes) {
  fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  REQUIRE(fd_ >= 0);
  if (receive_buffer_bytes > 0) {
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &receive_buffer_bytes, sizeof receive_buffer_bytes);
  }
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(port);
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  REQUIRE_MESSAGE(::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0,
                  "connect: " << std::strerror(errno));
  const int one = 1;
  ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
}

Connection::~Connection() {
  close();
}

void Connection::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void Connection::send_bytes(std::span<const std::uint8_t> bytes) {
  std::size_t sent = 0;
  while (sent < bytes.size()) {
    const ssize_t n = ::send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    REQUIRE_MESSAGE(n > 0, "send: " << std::strerror(errno));
    sent += static_cast<std::size_t>(n);
  }
}

void Connection::send(std::uint32_t id, const protocol::Message& message, std::uint16_t flags) {
  auto frame = protocol::encode_frame(id, message);
  frame[6] = static_cast<std::uint8_t>(flags);
  frame[7] = static_cast<std::uint8_t>(flags >> 8);
  send_bytes(frame);
}

bool Connection::read_exact(std::uint8_t* out, std::size_t n,
                            std::chrono::steady_clock::time_point deadline) {
  std::size_t got = 0;
  while (got < n) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          deadline - std::chrono::steady_clock::now())
                          .count();
    if (left <= 0) return false;
    pollfd p{fd_, POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(left));
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) return false;
    const ssize_t r = ::recv(fd_, out + got, n - got, 0);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    got += static_cast<std::size_t>(r);
  }
  return true;
}

std::optional<Reply> Connection::receive(double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<long>(timeout_s * 1000));
  std::uint8_t header[protocol::kHeaderBytes];
  if (!read_exact(header, sizeof header, deadline)) return std::nullopt;
  Reply r;
  REQUIRE(protocol::parse_header(header, r.header) == protocol::HeaderStatus::kOk);
  r.payload.resize(r.header.payload_length);
  if (!read_exact(r.payload.data(), r.payload.size(), deadline)) return std::nullopt;
  protocol::Decoded d = protocol::decode_payload(r.header, r.payload);
  r.ok = d.ok;
  if (d.ok) r.message = std::move(d.message);
  return r;
}

bool Connection::closed_by_server(double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<long>(timeout_s * 1000));
  std::uint8_t sink[65536];
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          deadline - std::chrono::steady_clock::now())
                          .count();
    if (left <= 0) return false;
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left)) <= 0) return false;
    const ssize_t r = ::recv(fd_, sink, sizeof sink, 0);
    if (r == 0 || (r < 0 && errno == ECONNRESET)) return true;
    if (r < 0 && errno != EINTR) return true;
  }
}

bool Connection::readable(double timeout_s) {
  using namespace std::chrono;
  const auto deadline = steady_clock::now() + milliseconds(static_cast<long>(timeout_s * 1000));
  while (true) {
    const auto left = duration_cast<milliseconds>(deadline - steady_clock::now()).count();
    pollfd p{fd_, POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(std::max<long>(left, 0)));
    if (ready < 0 && errno == EINTR) continue;
    return ready > 0;
  }
}

protocol::Welcome Connection::hello(const std::string& token) {
  send(1, protocol::Hello{1, 1, 0, "test", token});
  const auto r = receive();
  REQUIRE(r.has_value());
  return as<protocol::Welcome>(*r);
}

void write_depth_dataset(const fs::path& dir) {
  DatasetSpec spec;
  SlabGeometry& g = spec.geometry;
  g.cameras_u = 5;
  g.cameras_v = 4;
  g.camera_spacing_u = g.camera_spacing_v = 0.5;
  g.focal_distance = 4;
  g.image_width = 48;
  g.image_height = 40;
  g.pixel_pitch_s = g.pixel_pitch_t = 2.0 / 48;
  spec.tile_size = 16;
  spec.depth = true;
  DatasetWriter writer(dir, spec, false);
  for (int c = 0; c < g.camera_count(); ++c) {
    writer.add_image(c, smooth_image(48, 40, static_cast<std::uint64_t>(c)));
    std::vector<float> depth(48 * 40);
    for (int y = 0; y < 40; ++y) {
      for (int x = 0; x < 48; ++x)
        depth[static_cast<std::size_t>(y) * 48 + x] =
            3.2f + 0.3f * static_cast<float>((x / 8 + y / 8 + c) % 4);
    }
    writer.add_depth(c, depth);
  }
  writer.commit();
}

void write_test_datasets(const fs::path& dir) {
  {
    DatasetSpec spec;
    SlabGeometry& g = spec.geometry;
    g.cameras_u = 5;
    g.cameras_v = 4;
    g.camera_spacing_u = g.camera_spacing_v = 0.5;
    g.focal_distance = 4;
    g.image_width = 64;
    g.image_height = 48;
    g.pixel_pitch_s = g.pixel_pitch_t = 2.0 / 64;
    spec.encoding = Encoding::kJpeg;
    spec.jpeg_quality = 95;
    spec.subsampling = ChromaSubsampling::k444;
    spec.tile_size = 16;
    spec.background = {9, 8, 7};
    DatasetWriter writer(dir / "tiled", spec, false);
    for (int c = 0; c < g.camera_count(); ++c)
      writer.add_image(c, smooth_image(64, 48, static_cast<std::uint64_t>(c)));
    writer.commit();
  }
  {
    DatasetSpec spec;
    SlabGeometry& g = spec.geometry;
    g.cameras_u = 4;
    g.cameras_v = 3;
    g.camera_spacing_u = g.camera_spacing_v = 0.6;
    g.focal_distance = 3;
    g.image_width = 40;
    g.image_height = 30;
    g.pixel_pitch_s = g.pixel_pitch_t = 0.05;
    spec.encoding = Encoding::kRaw;
    spec.tile_size = 0;
    DatasetWriter writer(dir / "raw", spec, false);
    for (int c = 0; c < g.camera_count(); ++c)
      writer.add_image(c, noise_image(40, 30, static_cast<std::uint64_t>(c)));
    writer.commit();
  }
}

}  // namespace lf::testing
