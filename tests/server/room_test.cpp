// Rooms against a real lfserver (docs/protocol.md, "Rooms"): one view shared by its members in
// the order the server accepted its moves, frames rendered once per format and identical to a
// RENDER of the same view, late joiners, roles and control passed on, the end of a room, access
// rights, and a room whose members do not all read.
#include <atomic>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "auth/access_token.h"
#include "common/file_io.h"
#include "convert/convert.h"
#include "dataset/dataset.h"
#include "testing/front_harness.h"
#include "testing/server_harness.h"

namespace lf {
namespace {

namespace proto = protocol;
using testing::as;
using Clock = std::chrono::steady_clock;

struct Fixture {
  testing::TempDir dir;
  std::unique_ptr<testing::ServerProcess> server;
  explicit Fixture(std::vector<std::string> extra = {}) {
    testing::write_test_datasets(dir.path());
    std::vector<std::string> args = {"--dataset", (dir / "tiled").string(), "--threads", "2"};
    args.insert(args.end(), extra.begin(), extra.end());
    server = std::make_unique<testing::ServerProcess>(dir.path(), args);
  }
};

proto::RoomView view_at(double x) {
  return {.eye = {x, -0.05, 5}, .look_at = {0, 0, -3}, .fov_y_degrees = 20};
}

constexpr proto::WantedFrame kRaw{.width = 32,
                                  .height = 24,
                                  .scheme = 1,
                                  .encoding = proto::ImageEncoding::kRaw,
                                  .jpeg_quality = 90,
                                  .subsampling = proto::Subsampling::k420};
constexpr proto::WantedFrame kJpeg{.width = 40,
                                   .height = 30,
                                   .scheme = 3,
                                   .encoding = proto::ImageEncoding::kJpeg,
                                   .jpeg_quality = 80,
                                   .subsampling = proto::Subsampling::k420};
constexpr proto::WantedFrame kViewsOnly{};

proto::RoomJoined create(testing::Connection& c, std::uint32_t id, proto::RoomPolicy policy,
                         const proto::WantedFrame& wanted, const proto::RoomView& view) {
  c.send(id, proto::CreateRoom{.dataset = "tiled",
                               .policy = policy,
                               .role = proto::RoomRole::kController,
                               .wanted = wanted,
                               .view = view});
  const auto r = c.receive();
  REQUIRE(r.has_value());
  CHECK(r->header.request_id == id);
  return as<proto::RoomJoined>(*r);
}

proto::RoomJoined join(testing::Connection& c, std::uint32_t id, const std::string& room,
                       proto::RoomRole role, const proto::WantedFrame& wanted) {
  c.send(id, proto::JoinRoom{.room = room, .role = role, .wanted = wanted});
  const auto r = c.receive();
  REQUIRE(r.has_value());
  CHECK(r->header.request_id == id);
  return as<proto::RoomJoined>(*r);
}

// One update of a member's stream (request `id`), and its frame when `frames`.
struct Update {
  proto::RoomViewUpdate view;
  std::vector<std::uint8_t> frame;
};
Update next_update(testing::Connection& c, std::uint32_t id, bool frames) {
  const auto r = c.receive();
  REQUIRE(r.has_value());
  CHECK(r->header.request_id == id);
  Update u{as<proto::RoomViewUpdate>(*r), {}};
  if (frames) {
    const auto f = c.receive();
    REQUIRE(f.has_value());
    CHECK(f->header.request_id == id);
    const proto::Frame& frame = as<proto::Frame>(*f);
    u.frame.assign(frame.data.begin(), frame.data.end());
  }
  return u;
}

proto::RoomViewUpdate move(testing::Connection& c, std::uint32_t id, const proto::RoomView& view) {
  c.send(id, proto::MoveRoom{view});
  // The mover's own stream may deliver its update before the answer: skip to the answer.
  while (true) {
    const auto r = c.receive();
    REQUIRE(r.has_value());
    if (r->header.request_id == id) return as<proto::RoomViewUpdate>(*r);
  }
}

proto::ErrorReply refused(testing::Connection& c, std::uint32_t id, const proto::Message& m) {
  c.send(id, m);
  while (true) {
    const auto r = c.receive();
    REQUIRE(r.has_value());
    if (r->header.request_id == id) return as<proto::ErrorReply>(*r);
  }
}

// The sum of a Prometheus family's samples over its labels.
double sum_of(const std::string& exposition, const std::string& family) {
  double sum = 0;
  std::istringstream in(exposition);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(family + "{", 0) == 0 || line.rfind(family + " ", 0) == 0)
      sum += std::stod(line.substr(line.rfind(' ') + 1));
  }
  return sum;
}

std::uint64_t renders(std::uint16_t port) {
  testing::Connection c(port);
  c.hello();
  c.send(1, proto::GetStats{});
  return as<proto::Stats>(*c.receive()).renders;
}

TEST_CASE(
    "a room shares one view: every member sees each move in order, frames rendered once "
    "per format") {
  Fixture f;
  testing::Connection controller(f.server->port()), raw_viewer(f.server->port()),
      jpeg_viewer(f.server->port()), views_only(f.server->port()), plain(f.server->port());
  for (auto* c : {&controller, &raw_viewer, &jpeg_viewer, &views_only, &plain}) c->hello();

  const proto::RoomJoined created =
      create(controller, 10, proto::RoomPolicy::kSingleController, kRaw, view_at(0.1));
  CHECK(created.room.size() == 32);  // 128 random bits, in hex
  CHECK(created.dataset == "tiled");
  CHECK(created.member == 1);
  CHECK(created.controller == 1);
  CHECK(created.role == proto::RoomRole::kController);
  // Its first update: the room's first view, control taken by member 1.
  const Update first = next_update(controller, 10, true);
  CHECK(first.view.view == view_at(0.1));
  CHECK(first.view.controller == 1);
  CHECK(first.frame.size() == 32 * 24 * 3);

  const proto::RoomJoined j1 = join(raw_viewer, 20, created.room, proto::RoomRole::kViewer, kRaw);
  CHECK(j1.member == 2);
  CHECK(j1.controller == 1);
  CHECK(j1.members == 2);
  const proto::RoomJoined j2 = join(jpeg_viewer, 30, created.room, proto::RoomRole::kViewer, kJpeg);
  const proto::RoomJoined j3 =
      join(views_only, 40, created.room, proto::RoomRole::kViewer, kViewsOnly);
  CHECK(j3.members == 4);
  // Late joiners get the current view at once, with the same sequence number.
  CHECK(next_update(raw_viewer, 20, true).view.sequence == first.view.sequence);
  CHECK(next_update(jpeg_viewer, 30, true).view.sequence == first.view.sequence);
  CHECK(next_update(views_only, 40, false).view.sequence == first.view.sequence);
  const std::uint64_t renders_before = renders(f.server->port());

  std::uint64_t last = first.view.sequence;
  for (int i = 1; i <= 3; ++i) {
    const proto::RoomView view = view_at(0.1 + 0.05 * i);
    const proto::RoomViewUpdate accepted = move(controller, 100 + i, view);
    CHECK(accepted.sequence == last + 1);
    CHECK(accepted.author == 1);
    CHECK(accepted.view == view);
    last = accepted.sequence;
    const Update raw = next_update(raw_viewer, 20, true);
    const Update jpeg = next_update(jpeg_viewer, 30, true);
    const Update bare = next_update(views_only, 40, false);
    for (const Update* u : {&raw, &jpeg, &bare}) {
      CHECK(u->view.sequence == accepted.sequence);
      CHECK(u->view.view == view);
      CHECK(u->view.members == 4);
    }
    CHECK(next_update(controller, 10, true).frame == raw.frame);  // the same bytes
    // A room's frame is the frame RENDER gives for its view and format.
    proto::Render render;
    render.dataset = "tiled";
    render.eye = view.eye;
    render.look_at = view.look_at;
    render.up = view.up;
    render.fov_y_degrees = view.fov_y_degrees;
    render.width = kRaw.width;
    render.height = kRaw.height;
    render.scheme = kRaw.scheme;
    render.encoding = kRaw.encoding;
    plain.send(200 + i, render);
    const auto rendered = plain.receive();
    REQUIRE(rendered.has_value());
    const proto::Frame& direct = as<proto::Frame>(*rendered);
    CHECK(std::vector<std::uint8_t>(direct.data.begin(), direct.data.end()) == raw.frame);
    CHECK(jpeg.frame.size() > 2);
    CHECK(jpeg.frame[0] == 0xff);
    CHECK(jpeg.frame[1] == 0xd8);
  }
  // Two formats in use, three moves: six renders (and the three RENDERs of the check above).
  CHECK(renders(f.server->port()) - renders_before == 3 * 2 + 3);

  raw_viewer.send(50, proto::LeaveRoom{});
  const auto left = raw_viewer.receive();
  REQUIRE(left.has_value());
  const proto::RoomLeft& counts = as<proto::RoomLeft>(*left);
  CHECK(counts.views == 4);
  CHECK(counts.frames == 4);
  CHECK(counts.spoiled == 0);
  // Gone: no more updates for it.
  move(controller, 110, view_at(0.3));
  CHECK_FALSE(raw_viewer.readable(0.3));
}

TEST_CASE(
    "roles: viewers watch, a single controller hands control on when it leaves, multiple "
    "controllers are ordered") {
  Fixture f;
  testing::Connection a(f.server->port()), b(f.server->port()), v(f.server->port());
  for (auto* c : {&a, &b, &v}) c->hello();

  SUBCASE("single controller") {
    const proto::RoomJoined room =
        create(a, 1, proto::RoomPolicy::kSingleController, kViewsOnly, view_at(0));
    next_update(a, 1, false);
    const proto::RoomJoined waiting =
        join(b, 2, room.room, proto::RoomRole::kController, kViewsOnly);
    CHECK(waiting.controller == room.member);
    next_update(b, 2, false);
    join(v, 3, room.room, proto::RoomRole::kViewer, kViewsOnly);
    next_update(v, 3, false);

    const proto::ErrorReply viewer = refused(v, 30, proto::MoveRoom{view_at(0.2)});
    CHECK(viewer.code == proto::ErrorCode::kForbidden);
    CHECK(viewer.message.find("as a viewer") != std::string::npos);
    const proto::ErrorReply second = refused(b, 20, proto::MoveRoom{view_at(0.2)});
    CHECK(second.code == proto::ErrorCode::kForbidden);
    CHECK(second.message.find("single controller, member 1") != std::string::npos);

    a.send(10, proto::LeaveRoom{});
    as<proto::RoomLeft>(*a.receive());
    // Control passes to the earliest member that joined to control: an update says so.
    const Update handed = next_update(b, 2, false);
    CHECK(handed.view.controller == waiting.member);
    CHECK(handed.view.author == 0);
    CHECK(handed.view.view == view_at(0));
    CHECK(next_update(v, 3, false).view.sequence == handed.view.sequence);
    const proto::RoomViewUpdate moved = move(b, 21, view_at(0.2));
    CHECK(moved.author == waiting.member);
    CHECK(next_update(v, 3, false).view.view == view_at(0.2));
  }

  SUBCASE("multiple controllers") {
    const proto::RoomJoined room =
        create(a, 1, proto::RoomPolicy::kMultipleControllers, kViewsOnly, view_at(0));
    CHECK(room.controller == 0);
    next_update(a, 1, false);
    join(b, 2, room.room, proto::RoomRole::kController, kViewsOnly);
    next_update(b, 2, false);
    join(v, 3, room.room, proto::RoomRole::kViewer, kViewsOnly);
    next_update(v, 3, false);
    // Both move, unsynchronised; every member sees one order, the last move last.
    for (int i = 0; i < 20; ++i) {
      a.send(100 + i, proto::MoveRoom{view_at(0.01 * i)});
      b.send(200 + i, proto::MoveRoom{view_at(-0.01 * i)});
    }
    std::vector<std::uint64_t> seen_by_v;
    proto::RoomView last_view;
    while (seen_by_v.empty() || seen_by_v.back() < 1 + 40) {
      const Update u = next_update(v, 3, false);
      if (!seen_by_v.empty()) CHECK(u.view.sequence > seen_by_v.back());
      seen_by_v.push_back(u.view.sequence);
      last_view = u.view.view;
    }
    CHECK(seen_by_v.back() == 41);
    // What a controller saw of its own stream ends with the same view.
    proto::RoomView a_last;
    std::uint64_t a_sequence = 0;
    while (a_sequence < 41) {
      const auto r = a.receive();
      REQUIRE(r.has_value());
      if (r->header.request_id == 1) {
        const auto& u = as<proto::RoomViewUpdate>(*r);
        CHECK(u.sequence > a_sequence);
        a_sequence = u.sequence;
        a_last = u.view;
      }
    }
    CHECK(a_last == last_view);
  }
}

TEST_CASE("room errors: unknown rooms, membership, a room that ended, bad views and formats") {
  Fixture f;
  testing::Connection a(f.server->port()), b(f.server->port());
  a.hello();
  b.hello();
  CHECK(refused(a, 1, proto::JoinRoom{.room = "nope", .role = proto::RoomRole::kViewer}).code ==
        proto::ErrorCode::kUnknownRoom);
  CHECK(refused(a, 2, proto::MoveRoom{view_at(0)}).code == proto::ErrorCode::kRoomMembership);
  CHECK(refused(a, 3, proto::LeaveRoom{}).code == proto::ErrorCode::kRoomMembership);
  CHECK(refused(a, 4, proto::CreateRoom{.dataset = "none", .view = view_at(0)}).code ==
        proto::ErrorCode::kUnknownDataset);
  proto::RoomView nan_view = view_at(0);
  nan_view.eye.x = std::numeric_limits<double>::quiet_NaN();
  CHECK(refused(a, 5, proto::CreateRoom{.dataset = "tiled", .view = nan_view}).code ==
        proto::ErrorCode::kInvalidViewpoint);
  proto::WantedFrame half{};
  half.width = 10;
  CHECK(refused(a, 6, proto::CreateRoom{.dataset = "tiled", .wanted = half, .view = view_at(0)})
            .code == proto::ErrorCode::kOutOfRange);

  const proto::RoomJoined room =
      create(a, 7, proto::RoomPolicy::kSingleController, kViewsOnly, view_at(0));
  next_update(a, 7, false);
  const proto::ErrorReply twice =
      refused(a, 8, proto::JoinRoom{.room = room.room, .role = proto::RoomRole::kViewer});
  CHECK(twice.code == proto::ErrorCode::kRoomMembership);
  CHECK(twice.message.find("already a member of room " + room.room) != std::string::npos);
  CHECK(refused(a, 9, proto::MoveRoom{nan_view}).code == proto::ErrorCode::kInvalidViewpoint);

  // The last member leaves: the room ends, and its name is unknown after.
  a.send(10, proto::LeaveRoom{});
  as<proto::RoomLeft>(*a.receive());
  CHECK(refused(b, 11, proto::JoinRoom{.room = room.room, .role = proto::RoomRole::kViewer}).code ==
        proto::ErrorCode::kUnknownRoom);
  // So does a room whose members' connections close.
  const proto::RoomJoined second =
      create(b, 12, proto::RoomPolicy::kSingleController, kViewsOnly, view_at(0));
  b.close();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the server sees the close
  testing::Connection c(f.server->port());
  c.hello();
  CHECK(
      refused(c, 13, proto::JoinRoom{.room = second.room, .role = proto::RoomRole::kViewer}).code ==
      proto::ErrorCode::kUnknownRoom);
}

TEST_CASE(
    "rooms under signed tokens: control to create and move, render for frames, the "
    "room's dataset") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  const std::string secret = "a room's secret";
  write_file_atomic(dir / "secret", secret + "\n");
  testing::ServerProcess server(
      dir.path(), {"--dataset", (dir / "tiled").string(), "--dataset", (dir / "raw").string(),
                   "--token-secret-file", (dir / "secret").string()});
  const auto token = [&](const std::string& subject, const std::string& rights,
                         std::vector<std::string> datasets) {
    return auth::mint({.subject = subject,
                       .datasets = std::move(datasets),
                       .rights = auth::parse_rights(rights),
                       .expiry_s = auth::unix_now_s() + 3600},
                      secret);
  };
  testing::Connection alice(server.port()), bob(server.port()), carol(server.port());
  alice.hello(token("alice", "read,render,control", {"*"}));
  bob.hello(token("bob", "read", {"tiled"}));
  carol.hello(token("carol", "read,render,control", {"raw"}));

  const auto refusal = [](testing::Connection& c, std::uint32_t id, const proto::Message& m) {
    const proto::ErrorReply e = refused(c, id, m);
    CHECK(e.code == proto::ErrorCode::kForbidden);
    return e.message;
  };
  CHECK(refusal(bob, 1, proto::CreateRoom{.dataset = "tiled", .view = view_at(0)}) ==
        "token for bob does not allow control");
  CHECK(refusal(carol, 2, proto::CreateRoom{.dataset = "tiled", .view = view_at(0)}) ==
        "token for carol does not allow dataset tiled");

  const proto::RoomJoined room =
      create(alice, 3, proto::RoomPolicy::kMultipleControllers, kRaw, view_at(0));
  next_update(alice, 3, true);
  CHECK(refusal(
            bob, 4,
            proto::JoinRoom{.room = room.room, .role = proto::RoomRole::kViewer, .wanted = kRaw}) ==
        "token for bob does not allow render");
  CHECK(refusal(bob, 5,
                proto::JoinRoom{.room = room.room,
                                .role = proto::RoomRole::kController,
                                .wanted = kViewsOnly}) == "token for bob does not allow control");
  CHECK(refusal(carol, 6,
                proto::JoinRoom{
                    .room = room.room, .role = proto::RoomRole::kViewer, .wanted = kViewsOnly}) ==
        "token for carol does not allow dataset tiled");
  // What the token allows: watching the views.
  join(bob, 7, room.room, proto::RoomRole::kViewer, kViewsOnly);
  CHECK(next_update(bob, 7, false).view.view == view_at(0));
  move(alice, 8, view_at(0.2));
  CHECK(next_update(bob, 7, false).view.view == view_at(0.2));
  CHECK(refusal(bob, 9, proto::MoveRoom{view_at(0.3)}) == "token for bob does not allow control");
}

TEST_CASE(
    "a room of 1 controller and 200 viewers, 20 of which never read: the others see every "
    "view in order, the server's memory stays bounded") {
  Fixture f({"--write-timeout", "2", "--http-port", "0"});
  const std::uint16_t port = f.server->port();
  testing::Connection controller(port);
  controller.hello();
  const proto::RoomJoined room =
      create(controller, 1, proto::RoomPolicy::kSingleController, kJpeg, view_at(0));
  next_update(controller, 1, true);

  constexpr int kReaders = 180, kIdle = 20, kMoves = 60;
  // The idle ones: small receive buffers, joined, never read again, wanting large frames (raw,
  // 147 KB each) that soon block the server's writes to them. Unbounded, their backlog would be
  // 20 x 60 x 147 KB.
  constexpr proto::WantedFrame kLarge{.width = 256,
                                      .height = 192,
                                      .scheme = 1,
                                      .encoding = proto::ImageEncoding::kRaw,
                                      .jpeg_quality = 90,
                                      .subsampling = proto::Subsampling::k420};
  std::vector<std::unique_ptr<testing::Connection>> idle;
  for (int i = 0; i < kIdle; ++i) {
    idle.push_back(std::make_unique<testing::Connection>(port, 4096));
    idle.back()->hello();
    join(*idle.back(), 2, room.room, proto::RoomRole::kViewer, kLarge);
  }
  std::vector<std::unique_ptr<testing::Connection>> readers;
  for (int i = 0; i < kReaders; ++i) {
    readers.push_back(std::make_unique<testing::Connection>(port));
    readers.back()->hello();
    join(*readers.back(), 2, room.room, proto::RoomRole::kViewer, kJpeg);
    next_update(*readers.back(), 2, true);
  }
  const std::uint64_t resident_before = f.server->resident_bytes();
  const std::uint64_t renders_before = renders(port);

  // When each move was sent, by its sequence number; each reader's sequence numbers and the
  // longest it waited for one.
  std::vector<std::atomic<std::int64_t>> sent_us(kMoves + 8);
  const auto t0 = Clock::now();
  const auto since = [&] {
    return std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - t0).count();
  };
  std::vector<std::vector<std::uint64_t>> seen(kReaders);
  std::vector<std::int64_t> worst_delay_us(kReaders, 0);
  std::vector<std::thread> threads;
  const std::uint64_t last_sequence = 2;  // created (1), control taken (2)
  for (int i = 0; i < kReaders; ++i) {
    threads.emplace_back([&, i] {
      while (seen[i].empty() || seen[i].back() < last_sequence + kMoves) {
        const auto r = readers[i]->receive(30);
        if (!r || !r->ok) return;
        const auto* u = std::get_if<proto::RoomViewUpdate>(&r->message);
        if (u == nullptr) continue;  // its FRAME
        seen[i].push_back(u->sequence);
        const std::int64_t sent = sent_us[u->sequence - last_sequence - 1].load();
        worst_delay_us[i] = std::max(worst_delay_us[i], since() - sent);
      }
    });
  }
  // Each move once both its renders are done (and 10 ms), so that none is skipped as moved on
  // from however slow the build (the sanitizers'): every reader is due every view.
  testing::Connection stats(port);
  stats.hello();
  const auto rendered = [&] {
    stats.send(1, proto::GetStats{});
    return as<proto::Stats>(*stats.receive()).renders;
  };
  for (int m = 0; m < kMoves; ++m) {
    sent_us[m].store(since());
    const proto::RoomViewUpdate accepted = move(controller, 100 + m, view_at(0.002 * m));
    CHECK(accepted.sequence == last_sequence + 1 + m);
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    while (rendered() < renders_before + 2 * (m + 1) && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  for (std::thread& t : threads) t.join();

  for (int i = 0; i < kReaders; ++i) {
    CAPTURE(i);
    REQUIRE(seen[i].size() == kMoves);
    for (int m = 0; m < kMoves; ++m) CHECK(seen[i][m] == last_sequence + 1 + m);
    CHECK(worst_delay_us[i] < 5'000'000);  // bounded: seconds at most, under sanitizers
  }
  // Renders: one per move for each of the two formats in use.
  CHECK(renders(port) - renders_before == 2 * kMoves);
  // The idle members: dropped once their writes stay blocked past the write timeout.
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  for (auto& c : idle) CHECK(c->closed_by_server(10));
  const std::uint64_t resident_after = f.server->resident_bytes();
  // Frames are shared by the members that want them, so even an unbounded backlog would hold
  // only the 60 distinct large frames (8.8 MB); bounded, each idle member holds two at most.
  // Not under the sanitizers, whose allocators keep freed memory aside (ASan's quarantine) or
  // add their own: there the server's own counter below is the check.
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  CHECK(resident_after < resident_before + (4u << 20));
#endif
  // The server's own count: what the idle members were not sent, replaced by newer updates.
  CHECK(sum_of(testing::http_get(f.server->http_port(), "/metrics").body(),
               "lfserver_room_updates_spoiled_total") >= kIdle * (kMoves / 2));
  MESSAGE("server resident " << resident_before / 1024 << " KiB before the moves, "
                             << resident_after / 1024 << " KiB after");
}

}  // namespace
}  // namespace lf
