// Bad input never crashes the server or harms other clients: a campaign of malformed, slow,
// greedy and vanishing clients runs while good clients keep checking their answers.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <array>
#include <atomic>
#include <limits>
#include <thread>

#include "common/crc32.h"
#include "common/file_io.h"
#include "dataset/dataset.h"
#include "dataset/decoded.h"
#include "render/render.h"
#include "testing/server_harness.h"

namespace lf {
namespace {

namespace proto = protocol;
using testing::as;

proto::ErrorCode error_of(const testing::Reply& r) {
  return as<proto::ErrorReply>(r).code;
}

// Sends raw bytes on a fresh connection and returns the first reply.
std::optional<testing::Reply> first_reply(std::uint16_t port,
                                          const std::vector<std::uint8_t>& bytes,
                                          bool hello = true) {
  testing::Connection c(port);
  if (hello) c.hello();
  c.send_bytes(bytes);
  return c.receive(10);
}

std::vector<std::uint8_t> frame(proto::MessageType type, std::uint32_t id,
                                std::vector<std::uint8_t> payload) {
  std::vector<std::uint8_t> out;
  proto::append_header(out, type, id, static_cast<std::uint32_t>(payload.size()));
  out.insert(out.end(), payload.begin(), payload.end());
  return out;
}

// This end's address as the server names its peer: "127.0.0.1:54321" (empty if unknown).
std::string local_address(const testing::Connection& c) {
  sockaddr_in addr{};
  socklen_t size = sizeof addr;
  char ip[INET_ADDRSTRLEN];
  if (::getsockname(c.fd(), reinterpret_cast<sockaddr*>(&addr), &size) != 0 ||
      ::inet_ntop(AF_INET, &addr.sin_addr, ip, sizeof ip) == nullptr) {
    return {};
  }
  return std::string(ip) + ":" + std::to_string(ntohs(addr.sin_port));
}

proto::Render good_render(const Dataset& d, double x) {
  const Viewer v = default_viewer(d.geometry(), {x, 0.1, 7}, 32, 32);
  proto::Render r;
  r.dataset = "raw";
  r.eye = v.eye;
  r.look_at = v.look_at;
  r.up = v.up;
  r.fov_y_degrees = v.fov_y_degrees;
  r.width = r.height = 32;
  return r;
}

TEST_CASE("each malformed request gets its error, and fatal ones close only that connection") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  testing::ServerProcess server(
      dir.path(), {"--dataset", (dir / "raw").string(), "--dataset", (dir / "tiled").string(),
                   "--max-request-bytes", "4096", "--read-timeout", "1"});
  const Dataset d = Dataset::open(dir / "raw");
  const std::uint16_t port = server.port();

  SUBCASE("bad magic") {
    auto bytes = proto::encode_frame(1, proto::Ping{1});
    bytes[0] = 'X';
    testing::Connection c(port);
    c.send_bytes(bytes);
    auto r = c.receive();
    REQUIRE(r);
    CHECK(error_of(*r) == proto::ErrorCode::kBadMagic);
    CHECK(r->header.request_id == 0);  // no header to take an id from
    CHECK(c.closed_by_server());
  }
  SUBCASE("HTTP on the wrong port") {
    const std::string get = "GET / HTTP/1.1\r\nHost: x\r\n\r\n";
    testing::Connection c(port);
    c.send_bytes(std::span(reinterpret_cast<const std::uint8_t*>(get.data()), get.size()));
    auto r = c.receive();
    REQUIRE(r);
    CHECK(error_of(*r) == proto::ErrorCode::kBadMagic);
    CHECK(c.closed_by_server());
  }
  SUBCASE("bad version") {
    auto bytes = proto::encode_frame(1, proto::Ping{1});
    bytes[4] = 9;
    testing::Connection c(port);
    c.send_bytes(bytes);
    auto r = c.receive();
    REQUIRE(r);
    CHECK(error_of(*r) == proto::ErrorCode::kUnsupportedVersion);
    CHECK(c.closed_by_server());
  }
  SUBCASE("hello with versions the server does not speak") {
    testing::Connection c(port);
    c.send(1, proto::Hello{2, 3, 0, "future", ""});
    auto r = c.receive();
    REQUIRE(r);
    CHECK(error_of(*r) == proto::ErrorCode::kUnsupportedVersion);
    CHECK(c.closed_by_server());
  }
  SUBCASE("a request before hello") {
    testing::Connection c(port);
    c.send(1, proto::ListDatasets{});
    auto r = c.receive();
    REQUIRE(r);
    CHECK(error_of(*r) == proto::ErrorCode::kHelloRequired);
    CHECK(c.closed_by_server());
  }
  SUBCASE("oversized frame") {
    std::vector<std::uint8_t> bytes;
    proto::append_header(bytes, proto::Render::kType, 5, 1u << 20);
    auto r = first_reply(port, bytes);
    REQUIRE(r);
    CHECK(error_of(*r) == proto::ErrorCode::kFrameTooLarge);
    CHECK(r->header.request_id == 5);
  }
  SUBCASE("unknown type, truncated payload, trailing bytes: answered, connection kept") {
    testing::Connection c(port);
    c.hello();
    c.send_bytes(frame(static_cast<proto::MessageType>(200), 1, {}));
    auto r = c.receive();
    REQUIRE(r);
    CHECK(error_of(*r) == proto::ErrorCode::kUnknownType);
    auto render = proto::encode_frame(2, good_render(d, 0));
    std::vector<std::uint8_t> short_payload(render.begin() + proto::kHeaderBytes, render.end() - 3);
    c.send_bytes(frame(proto::Render::kType, 2, short_payload));
    r = c.receive();
    REQUIRE(r);
    CHECK(error_of(*r) == proto::ErrorCode::kMalformed);
    std::vector<std::uint8_t> long_payload(render.begin() + proto::kHeaderBytes, render.end());
    long_payload.push_back(0);
    c.send_bytes(frame(proto::Render::kType, 3, long_payload));
    r = c.receive();
    REQUIRE(r);
    CHECK(error_of(*r) == proto::ErrorCode::kMalformed);
    c.send_bytes(frame(proto::Welcome::kType, 4, {}));
    r = c.receive();
    REQUIRE(r);
    CHECK(error_of(*r) == proto::ErrorCode::kUnknownType);
    c.send(5, proto::Ping{5});
    r = c.receive();
    REQUIRE(r);
    CHECK(as<proto::Pong>(*r).payload == 5);
  }
  SUBCASE("unknown dataset and camera, rectangles and fields out of range") {
    testing::Connection c(port);
    c.hello();
    c.send(1, proto::GetMetadata{"nope"});
    auto r = c.receive();
    REQUIRE(r);
    CHECK(error_of(*r) == proto::ErrorCode::kUnknownDataset);
    CHECK(as<proto::ErrorReply>(*r).message == "no dataset named \"nope\"");
    c.send(2, proto::GetImage{"raw", 4, 0, {}, proto::WantedEncoding::kStored});
    r = c.receive();
    REQUIRE(r);
    CHECK(error_of(*r) == proto::ErrorCode::kUnknownCamera);
    c.send(3, proto::GetImage{"raw", 0, 0, {30, 20, 20, 20}, proto::WantedEncoding::kStored});
    r = c.receive();
    REQUIRE(r);
    CHECK(error_of(*r) == proto::ErrorCode::kOutOfRange);
    auto bad_scheme = proto::encode_frame(4, good_render(d, 0));
    bad_scheme[proto::kHeaderBytes + 2 + 3 + 80 + 4] = 7;  // scheme byte
    c.send_bytes(bad_scheme);
    r = c.receive();
    REQUIRE(r);
    CHECK(error_of(*r) == proto::ErrorCode::kOutOfRange);
    c.send(5, proto::GetDataset{"missing", proto::WantedEncoding::kStored});
    r = c.receive();
    REQUIRE(r);
    CHECK(error_of(*r) == proto::ErrorCode::kUnknownDataset);
  }
  SUBCASE("NaN, infinite and unusable viewpoints") {
    testing::Connection c(port);
    c.hello();
    const double nan = std::numeric_limits<double>::quiet_NaN(),
                 inf = std::numeric_limits<double>::infinity();
    std::uint32_t id = 10;
    for (const auto& change : std::vector<std::function<void(proto::Render&)>>{
             [&](proto::Render& r) { r.eye.x = nan; }, [&](proto::Render& r) { r.look_at.z = inf; },
             [&](proto::Render& r) {
               r.up = {0, 0, 0};
             },
             [&](proto::Render& r) { r.fov_y_degrees = -inf; },
             [&](proto::Render& r) { r.eye.z = -100; },
             [&](proto::Render& r) { r.look_at = r.eye; }}) {
      proto::Render req = good_render(d, 0);
      change(req);
      c.send(id, req);
      auto r = c.receive();
      REQUIRE(r);
      CHECK(r->header.request_id == id);
      CHECK(error_of(*r) == proto::ErrorCode::kInvalidViewpoint);
      ++id;
    }
    c.send(99, good_render(d, 0));
    auto r = c.receive();
    REQUIRE(r);
    as<proto::Frame>(*r);
  }
  SUBCASE("a client trickling a frame is dropped by the read timeout") {
    testing::Connection c(port);
    c.hello();
    const auto bytes = proto::encode_frame(1, proto::Ping{1});
    bool dropped = false;
    for (std::size_t i = 0; i < bytes.size(); ++i) {
      c.send_bytes(std::span(&bytes[i], 1));
      // The trickle is the test: a byte every 400 ms, unless the server answers first. With a
      // read timeout of 1 s the frame cannot be complete in time.
      if (auto r = c.receive(0.4)) {
        CHECK(error_of(*r) == proto::ErrorCode::kTimeout);
        CHECK(r->header.request_id == 0);  // the connection's error, not the frame's
        dropped = true;
        break;
      }
    }
    CHECK(dropped);
    CHECK(c.closed_by_server());
  }
  CHECK(server.running());
}

TEST_CASE("server-to-client types sent by a client get UNKNOWN_TYPE, whatever their payload") {
  // Before, their payloads were decoded first: an empty WELCOME was MALFORMED.
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  testing::ServerProcess server(dir.path(), {"--dataset", (dir / "raw").string()});
  testing::Connection c(server.port());
  c.hello();
  const std::vector<proto::Message> replies = {
      proto::Welcome{},   proto::DatasetList{}, proto::Metadata{},
      proto::ImageData{}, proto::DatasetEnd{},  proto::Frame{},
      proto::Pong{},      proto::ErrorReply{},  proto::Stats{}};
  std::uint32_t id = 10;
  for (const proto::Message& m : replies) {
    const std::string name = proto::name_of(proto::type_of(m));
    for (const bool empty : {true, false}) {
      CAPTURE(name);
      CAPTURE(empty);
      if (empty) {
        c.send_bytes(frame(proto::type_of(m), id, {}));
      } else {
        c.send(id, m);
      }
      const auto r = c.receive();
      REQUIRE(r);
      CHECK(r->header.request_id == id);
      CHECK(error_of(*r) == proto::ErrorCode::kUnknownType);
      CHECK(as<proto::ErrorReply>(*r).message == name + " is a server-to-client message");
      ++id;
    }
  }
  c.send(99, proto::Ping{99});
  const auto r = c.receive();
  REQUIRE(r);
  CHECK(as<proto::Pong>(*r).payload == 99);
}

TEST_CASE("ERROR texts are valid UTF-8: a request's invalid bytes come back as U+FFFD") {
  // Before, the name was echoed byte for byte, and an ERROR was not valid UTF-8.
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  testing::ServerProcess server(dir.path(), {"--dataset", (dir / "raw").string()});
  testing::Connection c(server.port());
  c.hello();
  c.send(3, proto::GetMetadata{"a\xff\xfe b\xc3 \xe2\x82\xac \xed\xa0\x80"});
  const auto r = c.receive();
  REQUIRE(r);
  CHECK(r->header.request_id == 3);
  CHECK(error_of(*r) == proto::ErrorCode::kUnknownDataset);
  // Each invalid byte one U+FFFD (a surrogate's three bytes three); the euro sign kept.
  CHECK(as<proto::ErrorReply>(*r).message ==
        "no dataset named \"a\xef\xbf\xbd\xef\xbf\xbd b\xef\xbf\xbd \xe2\x82\xac "
        "\xef\xbf\xbd\xef\xbf\xbd\xef\xbf\xbd\"");
}

// Breaks the entropy-coded data of one stored JPEG tile (an end-of-image marker early in its
// scan), leaving its headers whole: structure verification passes, decoding fails.
void corrupt_tile(const std::filesystem::path& dataset, int camera, int tile) {
  const std::filesystem::path pack = dataset / kPackFile;
  std::vector<std::uint8_t> bytes;
  {
    const Dataset d = Dataset::open(dataset);
    const auto stored = d.tile_bytes(camera, tile);
    const std::vector<std::uint8_t> copy(stored.begin(), stored.end());
    bytes = read_file(pack);
    const auto at = std::search(bytes.begin(), bytes.end(), copy.begin(), copy.end());
    REQUIRE(at != bytes.end());
    const std::array<std::uint8_t, 2> sos = {0xFF, 0xDA};
    auto scan =
        std::search(at, at + static_cast<std::ptrdiff_t>(copy.size()), sos.begin(), sos.end());
    REQUIRE(scan != at + static_cast<std::ptrdiff_t>(copy.size()));
    scan += 2 + ((scan[2] << 8) | scan[3]);  // past the scan header
    scan[4] = 0xFF;
    scan[5] = 0xD9;
  }
  write_file_atomic(pack, bytes);
}

TEST_CASE(
    "a corrupt stored tile: INTERNAL naming dataset, camera and tile, never a path; "
    "mid-stream, the stream's last reply") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  corrupt_tile(dir / "tiled", 2, 0);
  testing::ServerProcess server(dir.path(), {"--dataset", (dir / "tiled").string(), "--dataset",
                                             (dir / "raw").string(), "--verify", "structure"});
  testing::Connection c(server.port());
  c.hello();
  const auto check_error = [&](const testing::Reply& r, std::uint32_t id) {
    CHECK(r.header.request_id == id);
    CHECK(error_of(r) == proto::ErrorCode::kInternal);
    const std::string& text = as<proto::ErrorReply>(r).message;
    // Before, the text began with the pack file's absolute path.
    CHECK(text.starts_with("dataset tiled: camera (2,0) tile 0: corrupt JPEG"));
    CHECK(text.find(dir.path().string()) == std::string::npos);
    CHECK(text.find(kPackFile) == std::string::npos);
  };
  SUBCASE("a cut image") {
    c.send(1, proto::GetImage{"tiled", 2, 0, {}, proto::WantedEncoding::kRaw});
    const auto r = c.receive();
    REQUIRE(r);
    check_error(*r, 1);
    // The server's log has the file.
    CHECK(server.log().find((dir / "tiled" / kPackFile).string() + ": camera (2,0) tile 0") !=
          std::string::npos);
  }
  SUBCASE("a dataset stream: the images before it, then the ERROR and no DATASET_END") {
    c.send(5, proto::GetDataset{"tiled", proto::WantedEncoding::kRaw});
    for (int camera = 0; camera < 2; ++camera) {
      const auto r = c.receive();
      REQUIRE(r);
      CHECK(r->header.request_id == 5);
      CHECK(as<proto::ImageData>(*r).camera_j == camera);
    }
    auto r = c.receive();
    REQUIRE(r);
    check_error(*r, 5);
    // The stream is over: nothing more for it, and a new one may start (no BUSY).
    c.send(6, proto::Ping{6});
    r = c.receive();
    REQUIRE(r);
    CHECK(as<proto::Pong>(*r).payload == 6);
    c.send(7, proto::GetDataset{"raw", proto::WantedEncoding::kStored});
    int parts = 0;
    while (true) {
      r = c.receive();
      REQUIRE(r);
      CHECK(r->header.request_id == 7);
      if (std::holds_alternative<proto::DatasetEnd>(r->message)) break;
      as<proto::ImageData>(*r);
      ++parts;
    }
    CHECK(parts == 12);
  }
}

TEST_CASE(
    "request ids: errors carry their request's, ids may repeat, and a malformed HELLO "
    "leaves the connection waiting for HELLO") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  testing::ServerProcess server(dir.path(),
                                {"--dataset", (dir / "raw").string(), "--idle-timeout", "1"});
  const std::uint16_t port = server.port();
  SUBCASE("a repeated id is answered each time, each reply with it") {
    testing::Connection c(port);
    c.hello();
    c.send(7, proto::Ping{1});
    c.send(7, proto::Ping{2});
    c.send(7, proto::GetMetadata{"nope"});
    for (const std::uint64_t payload : {1, 2}) {
      const auto r = c.receive();
      REQUIRE(r);
      CHECK(r->header.request_id == 7);
      CHECK(as<proto::Pong>(*r).payload == payload);
    }
    const auto r = c.receive();
    REQUIRE(r);
    CHECK(r->header.request_id == 7);
    CHECK(error_of(*r) == proto::ErrorCode::kUnknownDataset);
  }
  SUBCASE("the idle timeout's ERROR has id 0") {
    testing::Connection c(port);
    c.hello();
    const auto r = c.receive(5);
    REQUIRE(r);
    CHECK(error_of(*r) == proto::ErrorCode::kTimeout);
    CHECK(r->header.request_id == 0);
    CHECK(c.closed_by_server());
  }
  SUBCASE("a malformed HELLO is MALFORMED with its id, not fatal; a good HELLO may follow") {
    testing::Connection c(port);
    auto hello = proto::encode_frame(4, proto::Hello{1, 1, 0, "test", ""});
    c.send_bytes(
        frame(proto::Hello::kType, 4,
              std::vector<std::uint8_t>(hello.begin() + proto::kHeaderBytes, hello.end() - 1)));
    auto r = c.receive();
    REQUIRE(r);
    CHECK(r->header.request_id == 4);
    CHECK(error_of(*r) == proto::ErrorCode::kMalformed);
    c.hello();
    c.send(5, proto::Ping{5});
    r = c.receive();
    REQUIRE(r);
    CHECK(as<proto::Pong>(*r).payload == 5);
  }
  SUBCASE("after a malformed HELLO anything but HELLO is a fatal HELLO_REQUIRED") {
    testing::Connection c(port);
    c.send_bytes(frame(proto::Hello::kType, 4, {1, 0}));
    auto r = c.receive();
    REQUIRE(r);
    CHECK(error_of(*r) == proto::ErrorCode::kMalformed);
    c.send(5, proto::Ping{5});
    r = c.receive();
    REQUIRE(r);
    CHECK(r->header.request_id == 5);
    CHECK(error_of(*r) == proto::ErrorCode::kHelloRequired);
    CHECK(c.closed_by_server());
  }
}

TEST_CASE(
    "the write timeout times each write: a slow conversation stays, a client that stops "
    "reading is closed without an ERROR") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  testing::ServerProcess server(dir.path(),
                                {"--dataset", (dir / "raw").string(), "--write-timeout", "1"});
  const Dataset d = Dataset::open(dir / "raw");
  SUBCASE("requests and replies spread over three write timeouts: not closed") {
    testing::Connection c(server.port());
    c.hello();
    for (std::uint32_t id = 1; id <= 8; ++id) {
      c.send(id, proto::Ping{id});
      const auto r = c.receive();
      REQUIRE(r);
      CHECK(as<proto::Pong>(*r).payload == id);
      // The pause is the test: the connection outlives the write timeout several times over.
      std::this_thread::sleep_for(std::chrono::milliseconds(400));
    }
  }
  SUBCASE("replies not taken: closed about a write timeout later, after whole frames only") {
    testing::Connection c(server.port(), 64 * 1024);
    c.hello();
    const auto start = std::chrono::steady_clock::now();
    for (std::uint32_t id = 1; id <= 32; ++id) {
      proto::Render r = good_render(d, 0);
      r.width = r.height = 512;
      c.send(id, r);
    }
    const std::string address = local_address(c);
    REQUIRE(!address.empty());
    const auto timed_out = [&] {
      return server.log().find(address + ": replies not read within 1 s") != std::string::npos;
    };
    REQUIRE(testing::wait_until(timed_out, std::chrono::seconds(10)));
    const double after_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    MESSAGE("closed " << after_s << " s after the requests");
    CHECK(after_s >= 1);
    // What reached this socket before the close: FRAMEs, never an ERROR about the timeout.
    while (const auto r = c.receive(2)) as<proto::Frame>(*r);
  }
}

TEST_CASE("a campaign of bad clients while good clients keep getting correct answers") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  testing::ServerProcess server(
      dir.path(), {"--dataset", (dir / "raw").string(), "--dataset", (dir / "tiled").string(),
                   "--read-timeout", "1", "--write-timeout", "2", "--max-queued-bytes", "65536"});
  const std::uint16_t port = server.port();
  const Dataset d = Dataset::open(dir / "raw");
  const DecodedLightField light_field = decode_all(d, 1);

  std::atomic<bool> done{false};
  std::atomic<int> good_frames{0}, wrong_frames{0}, unanswered{0};
  constexpr int kGood = 3;
  std::array<std::atomic<int>, kGood> frames_of{};  // per good client
  std::vector<std::thread> good;
  for (int g = 0; g < kGood; ++g) {
    good.emplace_back([&, g] {
      testing::Connection c(port);
      c.hello();
      std::uint32_t id = 1;
      while (!done) {
        const proto::Render req = good_render(d, 0.05 * g + 0.001 * id);
        c.send(id, req);
        auto r = c.receive(20);
        if (!r || !std::holds_alternative<proto::Frame>(r->message) || r->header.request_id != id) {
          ++wrong_frames;
          return;
        }
        Viewer v{req.eye, req.look_at, req.up, req.fov_y_degrees, req.width, req.height};
        Image local;
        render(light_field.view(), v, {}, local);
        const auto& frame = std::get<proto::Frame>(r->message);
        if (std::equal(frame.data.begin(), frame.data.end(), local.pixels.begin(),
                       local.pixels.end())) {
          ++good_frames;
          ++frames_of[static_cast<std::size_t>(g)];
        } else {
          ++wrong_frames;
        }
        ++id;
      }
    });
  }

  const auto attack = [&](int kind) {
    testing::Connection c(port);
    switch (kind % 7) {
      case 0: {  // garbage
        std::vector<std::uint8_t> junk(1000);
        for (std::size_t i = 0; i < junk.size(); ++i)
          junk[i] = static_cast<std::uint8_t>(i * 37 + static_cast<std::size_t>(kind));
        c.send_bytes(junk);
        break;
      }
      case 1: {  // a frame cut short, then gone
        c.hello();
        auto bytes = proto::encode_frame(1, good_render(d, 0));
        c.send_bytes(std::span(bytes).first(bytes.size() / 2));
        break;
      }
      case 2: {  // a dataset stream, never read, then gone mid-transfer
        c.hello();
        c.send(1, proto::GetDataset{"tiled", proto::WantedEncoding::kRaw});
        if (!c.readable(30)) ++unanswered;  // the stream has started
        break;
      }
      case 3: {  // many renders, replies never read: back-pressure, then the write timeout
        c.hello();
        for (std::uint32_t i = 0; i < 200; ++i) {
          proto::Render r = good_render(d, 0);
          r.width = r.height = 256;
          c.send(i, r);
        }
        // Its writes stall until the write timeout closes the connection; the server's log
        // tells when, by this client's address.
        const std::string address = local_address(c);
        const auto timed_out = [&] {
          return server.log().find(address + ": replies not read within") != std::string::npos;
        };
        if (address.empty() || !testing::wait_until(timed_out, std::chrono::seconds(30))) {
          ++unanswered;
        }
        break;
      }
      case 4: {  // oversized header claim
        std::vector<std::uint8_t> bytes;
        proto::append_header(bytes, proto::Hello::kType, 1, 0xFFFFFFFFu);
        c.send_bytes(bytes);
        break;
      }
      case 5: {  // silent: opens and says nothing for a while (the pause is the attack), then goes
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        break;
      }
      case 6: {  // NaN viewpoints in a loop
        c.hello();
        for (std::uint32_t i = 0; i < 20; ++i) {
          proto::Render r = good_render(d, 0);
          r.eye.y = std::numeric_limits<double>::quiet_NaN();
          c.send(i, r);
        }
        for (int i = 0; i < 20; ++i) {
          auto reply = c.receive(5);
          if (!reply || error_of(*reply) != proto::ErrorCode::kInvalidViewpoint) ++wrong_frames;
        }
        break;
      }
    }
  };
  std::vector<std::thread> attackers;
  for (int a = 0; a < 4; ++a) {
    attackers.emplace_back([&, a] {
      for (int round = 0; round < 12; ++round) attack(a * 12 + round);
    });
  }
  for (auto& t : attackers) t.join();
  // After the campaign every good client still gets its frames: a few more each (unless one
  // has failed already, which the checks below report).
  std::array<int, kGood> after_campaign{};
  for (std::size_t g = 0; g < after_campaign.size(); ++g) after_campaign[g] = frames_of[g];
  const auto served_again = [&] {
    for (std::size_t g = 0; g < after_campaign.size(); ++g) {
      if (frames_of[g] < after_campaign[g] + 3) return wrong_frames > 0;
    }
    return true;
  };
  CHECK_MESSAGE(testing::wait_until(served_again, std::chrono::seconds(30)),
                "good clients stalled after the campaign");
  done = true;
  for (auto& t : good) t.join();

  CHECK(wrong_frames == 0);
  CHECK(unanswered == 0);
  CHECK(good_frames > 30);
  CHECK(server.running());
  testing::Connection probe(port);
  probe.hello();
  probe.send(1, proto::GetStats{});
  auto s = probe.receive();
  REQUIRE(s);
  MESSAGE("good frames " << good_frames.load() << ", server errors "
                         << as<proto::Stats>(*s).errors);
  CHECK(server.stop() == 0);
}

}  // namespace
}  // namespace lf
