// What one connection can make the server hold is bounded: RENDER's size by max-frame-pixels, and
// the replies of a client that does not read (frames, rendered or being rendered, and the small
// replies of a ping flood) by max-queued-bytes, counted as what they occupy.
#include <poll.h>
#include <sys/socket.h>

#include <cerrno>
#include <thread>

#include "auth/access_token.h"
#include "common/file_io.h"
#include "convert/convert.h"
#include "dataset/dataset.h"
#include "render/geometry.h"
#include "testing/server_harness.h"

namespace lf {
namespace {

namespace proto = protocol;
using testing::as;

// A raw render of the "raw" test dataset, `size` pixels square.
proto::Render raw_render(const Dataset& d, int width, int height) {
  return convert::render_request("raw", default_viewer(d.geometry(), {0.2, 0.1, 7}, width, height),
                                 Scheme::kUVBilinear, {.encoding = proto::ImageEncoding::kRaw});
}

proto::Stats stats_of(std::uint16_t port) {
  testing::Connection probe(port);
  probe.hello();
  probe.send(1, proto::GetStats{});
  const auto r = probe.receive();
  REQUIRE(r);
  return as<proto::Stats>(*r);
}

// Waits until `count(stats)` stops changing (the same for a second, but for `per_probe`: what
// asking for the stats adds to it), and returns it.
std::uint64_t settled(std::uint16_t port, std::uint64_t (*count)(const proto::Stats&),
                      std::uint64_t per_probe = 0) {
  std::uint64_t last = count(stats_of(port));
  int same = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (same < 4 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    const std::uint64_t now = count(stats_of(port));
    same = now == last + per_probe ? same + 1 : 0;
    last = now;
  }
  CHECK_MESSAGE(same >= 4, "the server kept going for 30 s");
  return last;
}

// Sends `bytes` without blocking for more than `stall_s` at a time; returns how many were sent
// (fewer when the server stopped reading and the socket buffers filled).
std::size_t send_until_stalled(const testing::Connection& c, std::span<const std::uint8_t> bytes,
                               double stall_s) {
  std::size_t sent = 0;
  while (sent < bytes.size()) {
    pollfd p{c.fd(), POLLOUT, 0};
    if (::poll(&p, 1, static_cast<int>(stall_s * 1000)) <= 0) break;
    const ssize_t n =
        ::send(c.fd(), bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
    if (n <= 0) break;
    sent += static_cast<std::size_t>(n);
  }
  return sent;
}

struct Fixture {
  testing::TempDir dir;
  std::unique_ptr<testing::ServerProcess> server;
  explicit Fixture(std::vector<std::string> extra = {}) {
    testing::write_test_datasets(dir.path());
    std::vector<std::string> args = {"--dataset", (dir / "raw").string(), "--threads", "1"};
    args.insert(args.end(), extra.begin(), extra.end());
    server = std::make_unique<testing::ServerProcess>(dir.path(), args);
  }
};

TEST_CASE("a render over max-frame-pixels is refused with OUT_OF_RANGE naming the limit") {
  SUBCASE("the default: 8192 x 8192, a raw frame under the 256 MiB payload limit") {
    // Before the limit, 16384 x 16384 was rendered: 805 MB held for one request.
    Fixture f;
    const Dataset d = Dataset::open(f.dir / "raw");
    testing::Connection c(f.server->port());
    c.hello();
    c.send(1, raw_render(d, 16384, 16384));
    const auto r = c.receive(10);
    REQUIRE(r);
    CHECK(r->header.request_id == 1);
    const auto& e = as<proto::ErrorReply>(*r);
    CHECK(e.code == proto::ErrorCode::kOutOfRange);
    CHECK(e.message ==
          "frame size 16384x16384 is 268435456 pixels, over this server's limit of 67108864 "
          "(max-frame-pixels)");
  }
  SUBCASE("--max-frame-pixels: at the limit rendered, one pixel over refused, connection kept") {
    Fixture f({"--max-frame-pixels", "10000"});
    const Dataset d = Dataset::open(f.dir / "raw");
    testing::Connection c(f.server->port());
    c.hello();
    c.send(1, raw_render(d, 101, 100));
    auto r = c.receive();
    REQUIRE(r);
    CHECK(as<proto::ErrorReply>(*r).code == proto::ErrorCode::kOutOfRange);
    CHECK(as<proto::ErrorReply>(*r).message ==
          "frame size 101x100 is 10100 pixels, over this server's limit of 10000 "
          "(max-frame-pixels)");
    c.send(2, raw_render(d, 100, 100));
    r = c.receive();
    REQUIRE(r);
    CHECK(r->header.request_id == 2);
    CHECK(as<proto::Frame>(*r).data.size() == 100 * 100 * 3);
  }
  SUBCASE("a limit whose raw frame would exceed the payload limit is a start-up error") {
    testing::TempDir dir;
    testing::write_test_datasets(dir.path());
    const auto result =
        testing::run_command(testing::program("lfserver") + " --dataset " + (dir / "raw").string() +
                             " --max-frame-pixels 268435456 2>&1");
    CHECK(result.exit_code != 0);
    CHECK(result.output.find("max-frame-pixels must be 1 .. 89478475") != std::string::npos);
  }
}

TEST_CASE("a client that asks for frames and never reads them is not read from: frames bounded") {
  // 4 MiB of replies per connection, 768 KiB frames: the server renders what fits (counting the
  // frame being rendered), what the sockets hold, and then stops reading. Before renders counted
  // before they ran, it read and rendered all 64 requests (the in-flight limit) at once.
  constexpr std::size_t kLimit = 4u << 20;
  Fixture f({"--max-queued-bytes", std::to_string(kLimit)});
  const Dataset d = Dataset::open(f.dir / "raw");
  const std::uint64_t rss_before = f.server->resident_bytes();
  testing::Connection c(f.server->port(), 64 * 1024);
  c.hello();
  constexpr int kRequests = 64;
  for (std::uint32_t id = 1; id <= kRequests; ++id) c.send(id, raw_render(d, 512, 512));
  const std::uint64_t renders =
      settled(f.server->port(), [](const proto::Stats& s) { return s.renders; });
  const std::uint64_t rss_after = f.server->resident_bytes();
  const std::size_t frame = 512 * 512 * 3;
  // The queue's limit and one frame over it, then the server's send buffer (at most 4 MiB, Linux's
  // default tcp_wmem maximum) and this socket's small receive buffer.
  const std::uint64_t bound = (kLimit + frame + (4u << 20) + (256u << 10)) / frame + 1;
  MESSAGE("frames rendered for a client that does not read: "
          << renders << " of " << kRequests << " (bound " << bound << "); server RSS grew by "
          << (rss_after - rss_before) / 1024 << " KiB");
  CHECK(renders >= 1);
  CHECK(renders <= bound);
  // Reading them all drains the backlog: every request is answered.
  for (int i = 0; i < kRequests; ++i) {
    const auto r = c.receive(30);
    REQUIRE(r);
    CHECK(as<proto::Frame>(*r).data.size() == frame);
  }
}

TEST_CASE("a ping flood that never reads its pongs is bounded by what the pongs occupy") {
  // A PONG is 32 bytes on the wire, but queued it holds a queue slot and an allocation: counted
  // by its bytes alone, 16 MiB of them occupied 2.7 times that. Counted by footprint, the server
  // reads fewer than one ping per 48 bytes of the limit (plus what the sockets hold) before it
  // stops reading; counted by bytes it read one per 32.
  constexpr std::size_t kLimit = 16u << 20;
  Fixture f;
  const std::uint64_t rss_before = f.server->resident_bytes();
  testing::Connection c(f.server->port(), 64 * 1024);
  c.hello();
  constexpr std::size_t kPings = 1'000'000;
  std::vector<std::uint8_t> flood;
  flood.reserve(kPings * 24);
  for (std::size_t i = 0; i < kPings; ++i) proto::append_frame(flood, 2, proto::Ping{i});
  const std::size_t sent = send_until_stalled(c, flood, 2);
  const std::uint64_t requests = settled(
      f.server->port(), [](const proto::Stats& s) { return s.requests; }, 2);
  const std::uint64_t rss_after = f.server->resident_bytes();
  // What the kernel holds of the pongs (the server's send buffer, at most 4 MiB by Linux's
  // default tcp_wmem, and this socket's receive buffer), in pongs.
  const std::uint64_t in_sockets = ((4u << 20) + (256u << 10)) / 32;
  MESSAGE("pings read from a client that does not read: "
          << requests << " (" << sent << " bytes sent); server RSS grew by "
          << (rss_after - rss_before) / 1024 << " KiB");
  CHECK(requests < kLimit / 48 + in_sockets);
  // Under the sanitizers the server's memory is the sanitizer's too (shadow, redzones, the
  // quarantine of freed blocks): the bound on what is read above holds there; this one is the
  // release build's.
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  CHECK(rss_after - rss_before < 2 * kLimit);
#endif
}

// ---- Per subject ----------------------------------------------------------------------------

// lfserver serving "raw" with signed tokens and the per-subject limits in `extra`.
struct SubjectFixture {
  testing::TempDir dir;
  std::string secret = "subject limits";
  std::unique_ptr<testing::ServerProcess> server;
  explicit SubjectFixture(std::vector<std::string> extra) {
    testing::write_test_datasets(dir.path());
    write_file_atomic(dir / "secret", secret);
    std::vector<std::string> args = {"--dataset", (dir / "raw").string(), "--token-secret-file",
                                     (dir / "secret").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    server = std::make_unique<testing::ServerProcess>(dir.path(), args);
  }
  std::string token(const std::string& subject) const {
    return auth::mint({.subject = subject,
                       .datasets = {"*"},
                       .rights = auth::parse_rights("read,render"),
                       .expiry_s = auth::unix_now_s() + 3600},
                      secret);
  }
};

TEST_CASE("per subject: connections beyond the limit are refused at HELLO, others' are not") {
  SubjectFixture f({"--max-connections-per-subject", "2"});
  const std::uint16_t port = f.server->port();
  auto a1 = std::make_unique<testing::Connection>(port);
  testing::Connection a2(port), a3(port), b1(port), b2(port);
  a1->hello(f.token("alice"));
  a2.hello(f.token("alice"));
  a3.send(1, proto::Hello{1, 1, 0, "limits_test", f.token("alice")});
  const auto refused = a3.receive();
  REQUIRE(refused);
  const proto::ErrorReply& e = as<proto::ErrorReply>(*refused);
  CHECK(e.code == proto::ErrorCode::kBusy);
  CHECK(e.message ==
        "alice has 2 connections open, the limit per subject (max-connections-per-subject)");
  CHECK(a3.closed_by_server());
  // Another subject is not held back by alice.
  b1.hello(f.token("bob"));
  b2.hello(f.token("bob"));
  // A connection of alice's ends: another may open.
  a1.reset();
  bool admitted = false;
  for (int attempt = 0; attempt < 50 && !admitted; ++attempt) {
    testing::Connection again(port);
    again.send(1, proto::Hello{1, 1, 0, "limits_test", f.token("alice")});
    const auto r = again.receive();
    REQUIRE(r);
    admitted = std::holds_alternative<proto::Welcome>(r->message);
    if (!admitted) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  CHECK(admitted);
}

TEST_CASE("per subject: renders beyond the rate get BUSY with when to retry, others render") {
  SubjectFixture f({"--renders-per-second-per-subject", "4", "--render-burst", "3"});
  const std::uint16_t port = f.server->port();
  const Dataset d = Dataset::open(f.dir / "raw");
  testing::Connection alice(port), bob(port);
  alice.hello(f.token("alice"));
  bob.hello(f.token("bob"));
  // Six at once: the burst of three renders, the other three are refused.
  for (std::uint32_t id = 1; id <= 6; ++id) alice.send(id, raw_render(d, 16, 12));
  int frames = 0;
  double retry_after_s = 0;
  for (int i = 0; i < 6; ++i) {
    const auto r = alice.receive();
    REQUIRE(r);
    if (std::holds_alternative<proto::Frame>(r->message)) {
      ++frames;
      continue;
    }
    const proto::ErrorReply& e = as<proto::ErrorReply>(*r);
    CHECK(e.code == proto::ErrorCode::kBusy);
    CHECK(e.message.find("alice may render 4 frames per second (burst 3): retry in ") == 0);
    CHECK(e.retry_after_s > 0);
    CHECK(e.retry_after_s <= 0.25 + 1e-9);  // one token at 4 per second
    retry_after_s = e.retry_after_s;
  }
  CHECK(frames == 3);
  // Bob has his own bucket.
  bob.send(1, raw_render(d, 16, 12));
  CHECK(std::holds_alternative<proto::Frame>(bob.receive()->message));
  // After the hint's wait, alice renders again.
  std::this_thread::sleep_for(std::chrono::duration<double>(retry_after_s + 0.02));
  alice.send(7, raw_render(d, 16, 12));
  const auto again = alice.receive();
  REQUIRE(again);
  CHECK(std::holds_alternative<proto::Frame>(again->message));
}

}  // namespace
}  // namespace lf
