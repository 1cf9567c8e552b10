// A client's membership of a room (docs/protocol.md, "Rooms"): create or join one over an open
// Connection, receive its views in the server's order (with their frames, for a member that
// wants them), move the view as a controller, leave.
#pragma once

#include <chrono>
#include <optional>
#include <stdexcept>

#include "client/connection.h"
#include "protocol/messages.h"

namespace lf::client {

// A room request the server refused (its ERROR): UNKNOWN_ROOM, FORBIDDEN, INVALID_VIEWPOINT...
class RoomRefused : public std::runtime_error {
 public:
  explicit RoomRefused(const protocol::ErrorReply& e)
      : std::runtime_error(protocol::to_string(e.code) + ": " + e.message), code_(e.code) {}
  protocol::ErrorCode code() const { return code_; }

 private:
  protocol::ErrorCode code_;
};

// One view of the room as this member received it.
struct RoomUpdate {
  protocol::RoomViewUpdate view;
  std::optional<Reply> frame;  // its FRAME (Reply::message holds it), when the member wants frames
  std::chrono::steady_clock::time_point received;  // when its last part arrived
  std::size_t wire_bytes = 0;                      // the update's and its frame's frames
};

class RoomMember {
 public:
  explicit RoomMember(Connection& connection) : connection_(connection) {}
  RoomMember(const RoomMember&) = delete;
  RoomMember& operator=(const RoomMember&) = delete;

  // Creates a room and joins it, or joins one: the ROOM_JOINED. Throws RoomRefused when the
  // server refuses, ClientError when the connection fails or times out.
  boost::asio::awaitable<protocol::RoomJoined> create(const protocol::CreateRoom& request,
                                                      std::chrono::milliseconds timeout);
  boost::asio::awaitable<protocol::RoomJoined> join(const protocol::JoinRoom& request,
                                                    std::chrono::milliseconds timeout);
  const protocol::RoomJoined& joined() const { return joined_; }
  bool in_room() const { return stream_ != 0; }

  // The next view of the room (kept in order of arrival until taken).
  boost::asio::awaitable<RoomUpdate> next(std::chrono::milliseconds timeout);
  // Moves the room's view: the update it became. RoomRefused for a viewer, say.
  boost::asio::awaitable<protocol::RoomViewUpdate> move(const protocol::RoomView& view,
                                                        std::chrono::milliseconds timeout);
  // Leaves the room: what this member was sent there. Updates not yet taken are dropped.
  boost::asio::awaitable<protocol::RoomLeft> leave(std::chrono::milliseconds timeout);

 private:
  boost::asio::awaitable<protocol::RoomJoined> enter(protocol::Message request, bool frames,
                                                     std::chrono::milliseconds timeout);

  Connection& connection_;
  std::uint32_t stream_ = 0;  // the CREATE_ROOM's or JOIN_ROOM's request id, while in the room
  bool frames_ = false;
  protocol::RoomJoined joined_;
};

}  // namespace lf::client
