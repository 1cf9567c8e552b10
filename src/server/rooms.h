// Internal to src/server: rooms, a viewpoint shared by several clients (docs/protocol.md,
// "Rooms"). Rooms are reachable from every loop (Shared::rooms): a room's state is behind its
// mutex, and what it sends a member is handed to the member's own loop, where its Connection
// queues it (Connection::offer_room: at most one update waits behind the one being written, and
// a newer one replaces it). A new view is rendered once per wanted frame format in use, on the
// loop of the request that moved it, and the same bytes go to every member that wants them.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <unordered_map>
#include <variant>
#include <vector>

#include "codec/jpeg.h"
#include "protocol/messages.h"

namespace lf {
class Dataset;
}

namespace lf::server {

class Connection;
class Loop;

// A frame a room rendered: the same bytes for every member that wants its format.
struct RoomFrame {
  std::vector<std::uint8_t> body;
  protocol::Frame reply;  // its data is body
};

// What a member is sent for one view: the update, and the frame in its format (or none).
struct RoomDelivery {
  protocol::RoomViewUpdate update;
  std::shared_ptr<const RoomFrame> frame;
};

class Room : public std::enable_shared_from_this<Room> {
 public:
  struct Settings {
    std::string name{};  // given by Rooms::create
    int dataset = 0;     // catalog index
    const Dataset* light_field = nullptr;
    std::string dataset_name{};
    protocol::RoomPolicy policy = protocol::RoomPolicy::kSingleController;
    JpegDct dct = JpegDct::kAccurate;
  };
  Room(Settings settings, const protocol::RoomView& view, std::uint64_t now_us);

  const std::string& name() const { return settings_.name; }
  const std::string& dataset_name() const { return settings_.dataset_name; }
  int dataset() const { return settings_.dataset; }
  const Dataset& light_field() const { return *settings_.light_field; }

  // Adds connection `c` (the caller, on its loop) as a member: its ROOM_JOINED. The member is
  // sent the current view at once (and its frame as soon as it is rendered); none when the room
  // has ended (its last member left before this one came).
  std::optional<protocol::RoomJoined> join(Connection& c, protocol::RoomRole role,
                                           const protocol::WantedFrame& wanted,
                                           std::uint64_t now_us);
  // Member `member` (of connection `c`) moves the view: the update it became, or why the member
  // may not move it.
  std::variant<protocol::RoomViewUpdate, std::string> move(Connection& c, std::uint32_t member,
                                                           const protocol::RoomView& view,
                                                           std::uint64_t now_us);
  // Member `member` leaves (called on its connection's loop `here`); true when the room has
  // ended (it was the last).
  bool leave(Loop& here, std::uint32_t member, std::uint64_t now_us);

  std::size_t member_count() const;

 private:
  struct Member {
    std::uint32_t id = 0;
    std::weak_ptr<Connection> connection{};
    Loop* loop = nullptr;  // the connection's: deliveries are posted to it
    protocol::RoomRole role = protocol::RoomRole::kViewer;
    protocol::WantedFrame wanted{};
  };
  // The newest frame of one format, and the view version a render of it is pending for.
  struct FormatFrames {
    protocol::WantedFrame wanted{};
    std::shared_ptr<const RoomFrame> frame{};
    std::uint64_t frame_version = 0, pending_version = 0;
  };
  // What to do once the mutex is released: updates to send, and frames of the current view to
  // render.
  struct Plan {
    struct Send {
      std::weak_ptr<Connection> connection;
      Loop* loop;
      std::uint32_t member;
      RoomDelivery delivery;
    };
    std::vector<Send> sends;
    std::vector<protocol::WantedFrame> renders;
  };

  // Adds what member `m` must be sent of the current update to `plan`: the update (with the
  // frame of its format when one of the current view exists, or a render of it).
  void plan_for(const Member& m, Plan& plan);
  void plan_for_all(Plan& plan);
  // A new update of the current view (its sequence number, its author).
  void new_update(std::uint32_t author, std::uint64_t now_us);
  // Who takes control when there is no controller: the earliest member that joined to control.
  std::uint32_t next_controller() const;
  // Sends what `plan` says and starts its renders on loop `here`.
  void carry_out(Loop& here, Plan plan, std::uint64_t view_version, const protocol::RoomView& view);
  // A render of `version` for `wanted` finished (on loop `here`).
  void frame_done(Loop& here, const protocol::WantedFrame& wanted, std::uint64_t version,
                  std::shared_ptr<const RoomFrame> frame);
  void render_failed(const protocol::WantedFrame& wanted, std::uint64_t version);
  FormatFrames& frames_for(const protocol::WantedFrame& wanted);

  const Settings settings_;
  mutable std::mutex mutex_;
  std::vector<Member> members_;  // in joining order
  std::vector<FormatFrames> formats_;
  protocol::RoomViewUpdate current_;
  std::uint64_t view_version_ = 0;  // the sequence number of the update that last moved the view
  std::uint32_t next_member_ = 1;
  bool ended_ = false;
};

// The server's rooms, by name.
class Rooms {
 public:
  // A new room with an unguessable name (128 random bits: whoever knows the name may ask to
  // join, within its token's rights).
  std::shared_ptr<Room> create(Room::Settings settings, const protocol::RoomView& view,
                               std::uint64_t now_us);
  std::shared_ptr<Room> find(const std::string& name) const;
  // Forgets a room that has ended.
  void remove(const Room& room);
  std::size_t size() const;

 private:
  mutable std::mutex mutex_;
  std::unordered_map<std::string, std::shared_ptr<Room>> rooms_;
  std::random_device entropy_;
};

}  // namespace lf::server
