#include "server/room_handlers.h"

#include "convert/convert.h"
#include "dataset/dataset.h"
#include "render/geometry.h"
#include "server/connection.h"
#include "server/rooms.h"

namespace lf::server {
namespace {

namespace proto = protocol;
using Clock = std::chrono::steady_clock;

// What joining with `role` and `wanted` needs.
auth::Rights member_rights(proto::RoomRole role, const proto::WantedFrame& wanted) {
  auth::Rights rights = rights_of(wanted.frames() ? auth::Right::kRender : auth::Right::kRead);
  if (role == proto::RoomRole::kController) rights |= rights_of(auth::Right::kControl);
  return rights;
}

std::uint64_t now_us(const Connection& c) {
  return micros_between(c.shared().started, Clock::now());
}

// Whether the connection may join or create a room now: not while it is in one.
bool outside_rooms(Connection& c, const Request& r) {
  if (!c.room) return true;
  c.reply_error(
      r.id, proto::ErrorCode::kRoomMembership,
      "this connection is already a member of room " + c.room->room->name() + ": LEAVE_ROOM first");
  return false;
}

bool inside_a_room(Connection& c, const Request& r) {
  if (c.room) return true;
  c.reply_error(r.id, proto::ErrorCode::kRoomMembership,
                "this connection is not in a room: CREATE_ROOM or JOIN_ROOM first");
  return false;
}

// Whether a room's view is one the dataset can be seen from; answers INVALID_VIEWPOINT when
// not. Checked at a nominal frame size: what makes a view unusable does not depend on it.
bool view_valid(Connection& c, const Request& r, const Dataset& dataset,
                const proto::RoomView& view) {
  return viewer_valid(c, r, dataset.geometry(), convert::viewer_of(view, 256, 256));
}

// Whether the frames a member wants (if any) can be rendered from catalog dataset `index`.
bool frames_available(Connection& c, const Request& r, int index,
                      const proto::WantedFrame& wanted) {
  return !wanted.frames() || scheme_available(c, r, index, static_cast<Scheme>(wanted.scheme));
}

// Joins `room` as the request asks: false (answered UNKNOWN_ROOM) when it has just ended.
bool join(Connection& c, const Request& r, const std::shared_ptr<Room>& room, proto::RoomRole role,
          const proto::WantedFrame& wanted) {
  c.room = RoomMembership{.room = room, .request_id = r.id};
  const std::optional<proto::RoomJoined> joined = room->join(c, role, wanted, now_us(c));
  if (!joined) {
    c.room.reset();
    c.reply_error(r.id, proto::ErrorCode::kUnknownRoom,
                  "room " + room->name() + " has ended: its last member left");
    return false;
  }
  c.log_access("room {} joined as member {} ({}, {}x{})", room->name(), joined->member,
               role == proto::RoomRole::kController ? "controller" : "viewer", wanted.width,
               wanted.height);
  return true;
}

}  // namespace

Need need_of(const proto::CreateRoom& m) {
  return {member_rights(proto::RoomRole::kController, m.wanted), m.dataset};
}
Need need_of(const proto::JoinRoom& m) {
  return {member_rights(m.role, m.wanted), {}};
}
Need need_of(const proto::MoveRoom&) {
  return {rights_of(auth::Right::kControl), {}};
}
Need need_of(const proto::LeaveRoom&) {
  return {};
}

void handle(Connection& c, const Request& r, const proto::CreateRoom& m) {
  const int index = c.shared().catalog.find(m.dataset);
  if (index < 0) {
    c.reply_error(r.id, proto::ErrorCode::kUnknownDataset,
                  "no dataset named \"" + m.dataset + "\"");
    return;
  }
  const Dataset& dataset = *c.shared().catalog.at(index).dataset;
  if (dataset.is_part()) {
    c.reply_error(r.id, proto::ErrorCode::kNotHeld,
                  "this server holds part of \"" + m.dataset + "\": a room renders the whole");
    return;
  }
  if (!outside_rooms(c, r) || !frame_size_allowed(c, r, m.wanted.width, m.wanted.height) ||
      !frames_available(c, r, index, m.wanted) || !view_valid(c, r, dataset, m.view)) {
    return;
  }
  const std::shared_ptr<Room> room = c.shared().rooms.create({.dataset = index,
                                                              .light_field = &dataset,
                                                              .dataset_name = m.dataset,
                                                              .policy = m.policy,
                                                              .dct = c.config().jpeg_dct},
                                                             m.view, now_us(c));
  c.log_access("room {} created on {}", room->name(), m.dataset);
  join(c, r, room, m.role, m.wanted);
}

void handle(Connection& c, const Request& r, const proto::JoinRoom& m) {
  if (!outside_rooms(c, r)) return;
  const std::shared_ptr<Room> room = c.shared().rooms.find(m.room);
  if (!room) {
    c.reply_error(r.id, proto::ErrorCode::kUnknownRoom, "no room named \"" + m.room + "\"");
    return;
  }
  if (!permitted(c, r, {member_rights(m.role, m.wanted), room->dataset_name()}) ||
      !frame_size_allowed(c, r, m.wanted.width, m.wanted.height) ||
      !frames_available(c, r, room->dataset(), m.wanted)) {
    return;
  }
  join(c, r, room, m.role, m.wanted);
}

void handle(Connection& c, const Request& r, const proto::MoveRoom& m) {
  if (!inside_a_room(c, r)) return;
  const std::shared_ptr<Room> room = c.room->room;
  if (!permitted(c, r, {rights_of(auth::Right::kControl), room->dataset_name()})) return;
  if (!view_valid(c, r, room->light_field(), m.view)) return;
  // A move costs a render per format in use; counted as one for the mover.
  if (!c.render_allowed(r.id, r.arrival)) return;
  auto moved = room->move(c, c.room->member, m.view, now_us(c));
  if (const auto* refusal = std::get_if<std::string>(&moved)) {
    c.reply_error(r.id, proto::ErrorCode::kForbidden, *refusal);
    return;
  }
  c.reply(r.id, std::get<proto::RoomViewUpdate>(moved));
}

void handle(Connection& c, const Request& r, const proto::LeaveRoom&) {
  if (!inside_a_room(c, r)) return;
  const std::optional<RoomMembership> left = c.leave_room();
  c.log_access("room {} left: {} views, {} frames, {} spoiled", left->room->name(), left->views,
               left->frames, left->spoiled);
  c.reply(r.id, proto::RoomLeft{left->views, left->frames, left->spoiled});
}

}  // namespace lf::server
