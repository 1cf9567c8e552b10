#include "server/rooms.h"

#include <spdlog/spdlog.h>

#include <boost/asio/post.hpp>
#include <cstdio>

#include "convert/convert.h"
#include "server/connection.h"
#include "server/frame_render.h"

namespace lf::server {

namespace proto = protocol;

Room::Room(Settings settings, const proto::RoomView& view, std::uint64_t now_us)
    : settings_(std::move(settings)) {
  current_.view = view;
  new_update(0, now_us);
  view_version_ = current_.sequence;
}

std::size_t Room::member_count() const {
  const std::lock_guard lock(mutex_);
  return members_.size();
}

void Room::new_update(std::uint32_t author, std::uint64_t now_us) {
  ++current_.sequence;
  current_.author = author;
  current_.members = static_cast<std::uint32_t>(members_.size());
  current_.accepted_us = now_us;
}

std::uint32_t Room::next_controller() const {
  if (settings_.policy != proto::RoomPolicy::kSingleController) return 0;
  for (const Member& m : members_) {
    if (m.role == proto::RoomRole::kController) return m.id;
  }
  return 0;
}

Room::FormatFrames& Room::frames_for(const proto::WantedFrame& wanted) {
  for (FormatFrames& f : formats_) {
    if (f.wanted == wanted) return f;
  }
  return formats_.emplace_back(FormatFrames{.wanted = wanted});
}

void Room::plan_for(const Member& m, Plan& plan) {
  Plan::Send send{m.connection, m.loop, m.id, {current_, nullptr}};
  if (!m.wanted.frames()) {
    plan.sends.push_back(std::move(send));
    return;
  }
  FormatFrames& f = frames_for(m.wanted);
  if (f.frame && f.frame_version == view_version_) {
    send.delivery.frame = f.frame;
    plan.sends.push_back(std::move(send));
  } else if (f.pending_version != view_version_) {
    // Members of this format get the update with its frame when the render is done.
    f.pending_version = view_version_;
    plan.renders.push_back(m.wanted);
  }
}

void Room::plan_for_all(Plan& plan) {
  // Formats no member wants any more are forgotten first.
  std::erase_if(formats_, [&](const FormatFrames& f) {
    return std::none_of(members_.begin(), members_.end(),
                        [&](const Member& m) { return m.wanted == f.wanted; });
  });
  for (const Member& m : members_) plan_for(m, plan);
}

std::optional<proto::RoomJoined> Room::join(Connection& c, proto::RoomRole role,
                                            const proto::WantedFrame& wanted,
                                            std::uint64_t now_us) {
  Plan plan;
  proto::RoomJoined joined;
  proto::RoomView view;
  std::uint64_t version = 0;
  {
    const std::lock_guard lock(mutex_);
    if (ended_) return std::nullopt;
    const Member& m = members_.emplace_back(Member{
        .id = next_member_++,
        .connection = c.weak_from_this(),
        .loop = &c.loop(),
        .role = role,
        .wanted = wanted,
    });
    c.room->member = m.id;
    if (settings_.policy == proto::RoomPolicy::kSingleController && current_.controller == 0 &&
        role == proto::RoomRole::kController) {
      // Control taken: an update for everyone, with the same view.
      current_.controller = m.id;
      new_update(0, now_us);
      plan_for_all(plan);
    } else {
      current_.members = static_cast<std::uint32_t>(members_.size());
      plan_for(m, plan);
    }
    joined = proto::RoomJoined{
        .room = settings_.name,
        .dataset = settings_.dataset_name,
        .policy = settings_.policy,
        .role = role,
        .member = m.id,
        .controller = current_.controller,
        .members = static_cast<std::uint32_t>(members_.size()),
    };
    view = current_.view;
    version = view_version_;
  }
  // The ROOM_JOINED goes before the first update.
  c.reply(c.room->request_id, joined);
  carry_out(c.loop(), std::move(plan), version, view);
  return joined;
}

std::variant<proto::RoomViewUpdate, std::string> Room::move(Connection& c, std::uint32_t member,
                                                            const proto::RoomView& view,
                                                            std::uint64_t now_us) {
  Plan plan;
  proto::RoomViewUpdate accepted;
  {
    const std::lock_guard lock(mutex_);
    const auto it = std::find_if(members_.begin(), members_.end(),
                                 [&](const Member& m) { return m.id == member; });
    if (it == members_.end()) return std::string("not a member of room ") + settings_.name;
    if (it->role != proto::RoomRole::kController) {
      return "member " + std::to_string(member) + " joined room " + settings_.name +
             " as a viewer: only controllers move its view";
    }
    if (settings_.policy == proto::RoomPolicy::kSingleController && current_.controller != member) {
      return "room " + settings_.name + " has a single controller, member " +
             std::to_string(current_.controller) + ": member " + std::to_string(member) +
             " takes control when it leaves";
    }
    current_.view = view;
    new_update(member, now_us);
    view_version_ = current_.sequence;
    plan_for_all(plan);
    accepted = current_;
  }
  carry_out(c.loop(), std::move(plan), accepted.sequence, view);
  return accepted;
}

bool Room::leave(Loop& here, std::uint32_t member, std::uint64_t now_us) {
  Plan plan;
  proto::RoomView view;
  std::uint64_t version = 0;
  {
    const std::lock_guard lock(mutex_);
    std::erase_if(members_, [&](const Member& m) { return m.id == member; });
    if (members_.empty()) {
      ended_ = true;
      return true;
    }
    if (current_.controller == member) {
      // Control passes on by the policy: the earliest member that joined to control, or none.
      current_.controller = next_controller();
      new_update(0, now_us);
      plan_for_all(plan);
    } else {
      current_.members = static_cast<std::uint32_t>(members_.size());
    }
    view = current_.view;
    version = view_version_;
  }
  carry_out(here, std::move(plan), version, view);
  return false;
}

void Room::carry_out(Loop& here, Plan plan, std::uint64_t view_version,
                     const proto::RoomView& view) {
  for (Plan::Send& s : plan.sends) {
    if (s.loop == &here) {
      if (const auto member = s.connection.lock()) member->offer_room(s.member, s.delivery);
      continue;
    }
    boost::asio::post(s.loop->io(), [send = std::move(s)] {
      if (const auto member = send.connection.lock())
        member->offer_room(send.member, send.delivery);
    });
  }
  for (const proto::WantedFrame& wanted : plan.renders) {
    const FrameJob job{
        .dataset = settings_.dataset,
        .viewer = convert::viewer_of(view, wanted.width, wanted.height),
        .scheme = static_cast<Scheme>(wanted.scheme),
        .format = {.encoding = wanted.encoding,
                   .jpeg_quality = wanted.jpeg_quality,
                   .subsampling = wanted.subsampling},
        .checksum = false,
        .arrival = std::chrono::steady_clock::now(),
    };
    here.post_work([room = shared_from_this(), loop = &here, job, wanted, view_version] {
      {
        const std::lock_guard lock(room->mutex_);
        if (room->view_version_ != view_version) {
          // Moved again before this render started: the newer view's render replaces it.
          loop->stats().add(loop->stats().spoiled_frames);
          return;
        }
      }
      try {
        RenderedFrame rendered =
            render_frame_for(*loop, *room->settings_.light_field, job, room->settings_.dct);
        auto frame = std::make_shared<RoomFrame>();
        frame->body = std::move(rendered.body);
        frame->reply = rendered.reply;
        frame->reply.data = frame->body;
        room->frame_done(*loop, wanted, view_version, std::move(frame));
      } catch (const std::exception& e) {
        spdlog::error("room {}: rendering view {} failed: {}", room->name(), view_version,
                      e.what());
        room->render_failed(wanted, view_version);
      }
    });
  }
}

void Room::frame_done(Loop& here, const proto::WantedFrame& wanted, std::uint64_t version,
                      std::shared_ptr<const RoomFrame> frame) {
  Plan plan;
  {
    const std::lock_guard lock(mutex_);
    if (version != view_version_) return;  // moved meanwhile: its own render follows
    FormatFrames& f = frames_for(wanted);
    f.frame = frame;
    f.frame_version = version;
    for (const Member& m : members_) {
      if (m.wanted == wanted) plan.sends.push_back({m.connection, m.loop, m.id, {current_, frame}});
    }
  }
  carry_out(here, std::move(plan), version, {});
}

void Room::render_failed(const proto::WantedFrame& wanted, std::uint64_t version) {
  const std::lock_guard lock(mutex_);
  FormatFrames& f = frames_for(wanted);
  if (f.pending_version == version) f.pending_version = 0;  // the next join or move tries again
}

// ---- Rooms ------------------------------------------------------------------------------------

std::shared_ptr<Room> Rooms::create(Room::Settings settings, const proto::RoomView& view,
                                    std::uint64_t now_us) {
  const std::lock_guard lock(mutex_);
  while (true) {
    char name[33];
    std::snprintf(name, sizeof name, "%08x%08x%08x%08x", entropy_(), entropy_(), entropy_(),
                  entropy_());
    if (rooms_.count(name) != 0) continue;
    settings.name = name;
    auto room = std::make_shared<Room>(std::move(settings), view, now_us);
    rooms_.emplace(room->name(), room);
    return room;
  }
}

std::shared_ptr<Room> Rooms::find(const std::string& name) const {
  const std::lock_guard lock(mutex_);
  const auto it = rooms_.find(name);
  return it == rooms_.end() ? nullptr : it->second;
}

void Rooms::remove(const Room& room) {
  const std::lock_guard lock(mutex_);
  const auto it = rooms_.find(room.name());
  if (it != rooms_.end() && it->second.get() == &room) rooms_.erase(it);
}

std::size_t Rooms::size() const {
  const std::lock_guard lock(mutex_);
  return rooms_.size();
}

}  // namespace lf::server
