#include "client/room.h"

namespace lf::client {

namespace asio = boost::asio;
namespace proto = protocol;
using Clock = std::chrono::steady_clock;

namespace {

// The message of a reply expected to be an M: throws RoomRefused for an ERROR, ClientError for
// anything else.
template <class M>
const M& expect(const Reply& r) {
  if (const auto* m = std::get_if<M>(&r.message)) return *m;
  if (const auto* e = std::get_if<proto::ErrorReply>(&r.message)) throw RoomRefused(*e);
  throw ClientError(ClientError::Kind::kProtocol, std::string("expected ") + M::kName +
                                                      ", the server sent " +
                                                      proto::name_of(proto::type_of(r.message)));
}

}  // namespace

asio::awaitable<proto::RoomJoined> RoomMember::enter(proto::Message request, bool frames,
                                                     std::chrono::milliseconds timeout) {
  if (stream_ != 0) {
    throw ClientError(ClientError::Kind::kProtocol,
                      "already a member of room " + joined_.room + ": leave it first");
  }
  const std::uint32_t id = connection_.send(request);
  Reply r = co_await connection_.receive(id, timeout);
  try {
    joined_ = expect<proto::RoomJoined>(r);
  } catch (...) {
    connection_.forget(id);
    throw;
  }
  stream_ = id;
  frames_ = frames;
  co_return joined_;
}

asio::awaitable<proto::RoomJoined> RoomMember::create(const proto::CreateRoom& request,
                                                      std::chrono::milliseconds timeout) {
  return enter(request, request.wanted.frames(), timeout);
}

asio::awaitable<proto::RoomJoined> RoomMember::join(const proto::JoinRoom& request,
                                                    std::chrono::milliseconds timeout) {
  return enter(request, request.wanted.frames(), timeout);
}

asio::awaitable<RoomUpdate> RoomMember::next(std::chrono::milliseconds timeout) {
  if (stream_ == 0) throw ClientError(ClientError::Kind::kProtocol, "not in a room");
  const auto deadline = Clock::now() + timeout;
  const auto left = [&] {
    return std::max(std::chrono::milliseconds(0),
                    std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()));
  };
  RoomUpdate update;
  Reply r = co_await connection_.receive(stream_, timeout);
  update.view = expect<proto::RoomViewUpdate>(r);
  update.wire_bytes = r.wire_bytes();
  if (frames_) {
    Reply frame = co_await connection_.receive(stream_, left());
    expect<proto::Frame>(frame);
    update.wire_bytes += frame.wire_bytes();
    update.frame = std::move(frame);
  }
  update.received = Clock::now();
  co_return update;
}

asio::awaitable<proto::RoomViewUpdate> RoomMember::move(const proto::RoomView& view,
                                                        std::chrono::milliseconds timeout) {
  const std::uint32_t id = connection_.send(proto::MoveRoom{view});
  const Reply r = co_await connection_.receive(id, timeout);
  connection_.forget(id);
  co_return expect<proto::RoomViewUpdate>(r);
}

asio::awaitable<proto::RoomLeft> RoomMember::leave(std::chrono::milliseconds timeout) {
  const std::uint32_t id = connection_.send(proto::LeaveRoom{});
  const Reply r = co_await connection_.receive(id, timeout);
  connection_.forget(id);
  // The server sends nothing more on the join's id after its answer.
  connection_.forget(stream_);
  stream_ = 0;
  co_return expect<proto::RoomLeft>(r);
}

}  // namespace lf::client
