// Integration-test harness: a real lfserver process on an ephemeral loopback port, blocking
// protocol connections to it, and small datasets to serve.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "common/process.h"
#include "protocol/messages.h"
#include "testing/testing.h"

namespace lf::testing {

// lfserver started with the given extra arguments plus --port 0 (unless they have --port), a
// port file and its log in `dir` (and an HTTP port file when the arguments have --http-port);
// stopped (SIGTERM) by stop() or killed by the destructor.
class ServerProcess {
 public:
  ServerProcess(const std::filesystem::path& dir, const std::vector<std::string>& args);

  std::uint16_t port() const { return port_; }
  std::uint16_t http_port() const { return http_port_; }  // with --http-port
  // Sends `signal` and waits; returns the exit status (-1 if it died of a signal).
  int stop(int signal = 15);
  // Sends `signal` and returns at once (SIGHUP: a reload).
  void signal(int signal);
  bool running();
  std::string log() const;
  // Its resident memory now (VmRSS of /proc/PID/status), in bytes.
  std::uint64_t resident_bytes() const;

 private:
  std::optional<ChildProcess> process_;
  std::uint16_t port_ = 0;
  std::uint16_t http_port_ = 0;
};

struct Reply {
  protocol::FrameHeader header;
  std::vector<std::uint8_t> payload;
  protocol::Message message;  // its spans point into payload
  bool ok = false;            // decoded
};

// A blocking TCP connection speaking the protocol.
class Connection {
 public:
  // With receive_buffer_bytes > 0, the socket's receive buffer is that (before connecting, so
  // the kernel does not grow it): what a test of a client that does not read holds down.
  explicit Connection(std::uint16_t port, int receive_buffer_bytes = 0);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  void send_bytes(std::span<const std::uint8_t> bytes);
  void send(std::uint32_t id, const protocol::Message& message, std::uint16_t flags = 0);
  // The next frame, or nothing on end of stream, error or timeout.
  std::optional<Reply> receive(double timeout_s = 20);
  // True if the server closes the connection within the timeout (after any pending frames).
  bool closed_by_server(double timeout_s = 10);
  // True once bytes from the server wait to be read (or it has closed) within the timeout;
  // reads nothing.
  bool readable(double timeout_s = 10);
  // HELLO, and the WELCOME.
  protocol::Welcome hello(const std::string& token = "");
  void close();
  int fd() const { return fd_; }

 private:
  bool read_exact(std::uint8_t* out, std::size_t n, std::chrono::steady_clock::time_point deadline);
  int fd_ = -1;
};

template <class T>
const T& as(const Reply& r) {
  REQUIRE_MESSAGE(r.ok, "reply did not decode");
  const T* m = std::get_if<T>(&r.message);
  if (m == nullptr) {
    const auto* e = std::get_if<protocol::ErrorReply>(&r.message);
    const std::string what =
        std::string("unexpected ") + protocol::name_of(protocol::type_of(r.message)) +
        (e ? ": " + protocol::to_string(e->code) + ": " + e->message : std::string());
    FAIL(what);
  }
  return *m;
}

// Writes the test datasets into `dir`: "tiled" (5x4 cameras, 64x48 px, JPEG q95 4:4:4 in 16 px
// tiles, smooth images) and "raw" (4x3 cameras, 40x30 px, raw, whole images, noise).
void write_test_datasets(const std::filesystem::path& dir);
// A small tiled JPEG dataset with a depth map per camera at `dir` (5x4 cameras, 48x40 px, 16 px
// tiles): blocks of depth around D, each camera's own, so that depth-corrected frames read every
// part of the rules.
void write_depth_dataset(const std::filesystem::path& dir);

}  // namespace lf::testing
