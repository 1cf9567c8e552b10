#include "server/connection.h"

#include <spdlog/spdlog.h>

#include <boost/asio/redirect_error.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <cmath>

#include "server/handlers.h"
#include "server/rooms.h"

namespace lf::server {

namespace proto = protocol;

namespace asio = boost::asio;
using boost::system::error_code;

Connection::Connection(Loop& loop, Shared& shared, std::string peer)
    : loop_(loop),
      shared_(shared),
      peer_(std::move(peer)),
      reader_wake_(loop.io()),
      writer_wake_(loop.io()),
      watchdog_(loop.io()) {
  loop_.connections().insert(this);
  loop_.stats().connections_open.fetch_add(1, std::memory_order_relaxed);
  loop_.stats().add(loop_.stats().connections_total);
}

Connection::~Connection() {
  leave_room();
  if (subject_counted) shared_.limits.close(subject);
  loop_.connections().erase(this);
  loop_.stats().connections_open.fetch_sub(1, std::memory_order_relaxed);
  shared_.open_connections.fetch_sub(1, std::memory_order_relaxed);
}

void Connection::on_frame(const proto::FrameHeader& header, std::span<const std::uint8_t> payload,
                          Clock::time_point arrival) {
  loop_.stats().add(loop_.stats().bytes_in, proto::kHeaderBytes + payload.size());
  loop_.stats().add(loop_.stats().requests);
  loop_.stats().add(loop_.stats().requests_by_type[static_cast<std::uint8_t>(header.type) % 32]);
  handle_frame(*this, header, payload, arrival);
}

void Connection::on_bad_header(proto::HeaderStatus status, const proto::FrameHeader& header) {
  switch (status) {
    case proto::HeaderStatus::kBadMagic:
      reply_error(0, proto::ErrorCode::kBadMagic, "frames must start with \"LFSV\"", true);
      return;
    case proto::HeaderStatus::kBadVersion:
      reply_error(header.request_id, proto::ErrorCode::kUnsupportedVersion,
                  "frame version " + std::to_string(header.version) +
                      " is not supported (this server speaks 1)",
                  true);
      return;
    case proto::HeaderStatus::kTooLarge:
      reply_error(header.request_id, proto::ErrorCode::kFrameTooLarge,
                  "payload of " + std::to_string(header.payload_length) +
                      " bytes exceeds the limit of " + std::to_string(config().max_request_bytes),
                  true);
      return;
    case proto::HeaderStatus::kOk:
    case proto::HeaderStatus::kNeedMore:
      return;
  }
}

bool Connection::may_read() const {
  return in_flight_ < config().max_in_flight && queued_bytes() <= config().max_queued_bytes;
}

Connection::WriterStep Connection::next_writer_step() {
  if (room_next_) {
    // A room's newest update goes with the next write; while that write is in progress, a newer
    // one replaces the next in line.
    if (!reading_done_) {
      if (room) {
        ++room->views;
        if (room_next_->keep) ++room->frames;
      }
      queued_bytes_ += room_next_->footprint();
      queue_.push_back(std::move(*room_next_));
    } else {
      recycle(*room_next_);
    }
    room_next_.reset();
  }
  if (queue_.empty() && dataset_stream) pump_stream(*this);
  if (!queue_.empty()) return WriterStep::kWrite;
  const bool finished = reading_done_ && in_flight_ == 0 && !dataset_stream;
  if (finished && bye && !abort_) {
    // BYE's answer is the last frame on the connection.
    reply(*bye, proto::Bye{});
    bye.reset();
    return WriterStep::kWrite;
  }
  return abort_ || finished ? WriterStep::kClose : WriterStep::kWait;
}

void Connection::sent(std::size_t count, std::size_t bytes) {
  for (std::size_t i = 0; i < count; ++i) {
    queued_bytes_ -= queue_.front().footprint();
    recycle(queue_.front());
    queue_.pop_front();
  }
  loop_.stats().add(loop_.stats().bytes_out, bytes);
  if (may_read()) wake_reader();
  if (dataset_stream) pump_stream(*this);
}

// The pauses are not coroutines themselves but hand over the timer's wait, so that a pause costs
// no coroutine frame of its own (Asio's per-thread cache keeps only one spare frame, and the
// writer pauses once per reply).
asio::awaitable<void> Connection::writer_pause() {
  writer_wake_.expires_at(Clock::time_point::max());
  return writer_wake_.async_wait(asio::redirect_error(asio::use_awaitable, wake_error_));
}

asio::awaitable<void> Connection::reader_pause() {
  // Not reading: no read deadline meanwhile.
  clear_read_deadline();
  reader_wake_.expires_at(Clock::time_point::max());
  return reader_wake_.async_wait(asio::redirect_error(asio::use_awaitable, wake_error_));
}

void Connection::set_read_deadline(Clock::time_point t) {
  read_deadline_ = t;
  if (t < watchdog_.expiry()) watchdog_.cancel();
}

void Connection::set_write_deadline(Clock::time_point t) {
  write_deadline_ = t;
  if (t < watchdog_.expiry()) watchdog_.cancel();
}

asio::awaitable<void> Connection::watchdog(std::shared_ptr<Connection>) {
  error_code ec;
  while (!closed_) {
    watchdog_.expires_at(std::min(read_deadline_, write_deadline_));
    co_await watchdog_.async_wait(asio::redirect_error(asio::use_awaitable, ec));
    if (closed_) break;
    const auto now = Clock::now();
    if (now >= write_deadline_) {
      spdlog::debug("{}: replies not read within {} s, closing", peer_, config().write_timeout_s);
      close();
      break;
    }
    if (now >= read_deadline_) {
      clear_read_deadline();
      reply_error(0, proto::ErrorCode::kTimeout,
                  "timed out waiting for a request or for the rest of a frame", true);
      begin_shutdown();
    }
  }
}

void Connection::begin_shutdown() {
  if (closed_ || reading_done_) return;
  reading_done_ = true;
  stop_reading();
  wake_reader();
  wake_writer();
}

void Connection::close() {
  if (closed_) return;
  leave_room();
  closed_ = true;
  reading_done_ = true;
  close_transport();
  reader_wake_.cancel();
  writer_wake_.cancel();
  watchdog_.cancel();
  log_access("close");
}

void Connection::reply(std::uint32_t id, const proto::Message& message) {
  Outgoing out;
  out.head = loop_.take_head();
  proto::append_frame(out.head, id, message);
  enqueue(std::move(out));
}

void Connection::reply_error(std::uint32_t id, proto::ErrorCode code, const std::string& what,
                             bool fatal, double retry_after_s) {
  loop_.stats().add(loop_.stats().errors);
  loop_.stats().add(loop_.stats().errors_by_code[static_cast<std::uint16_t>(code) % 32]);
  spdlog::debug("{}: request {}: {}: {}{}", peer_, id, proto::to_string(code), what,
                fatal ? " (closing)" : "");
  log_access("error {}: {}", proto::to_string(code), what);
  // Valid UTF-8 whatever the request held (an error may echo its dataset name).
  reply(id,
        proto::ErrorReply{code, proto::valid_utf8(what, proto::kMaxMessageBytes), retry_after_s});
  if (fatal) {
    abort_ = true;
    begin_shutdown();
  }
}

bool Connection::render_allowed(std::uint32_t id, Clock::time_point now) {
  const double wait_s = shared_.limits.take_render(subject, now);
  if (wait_s <= 0) return true;
  const std::string what =
      fmt::format("{} may render {} frames per second (burst {}): retry in {:.0f} ms", subject,
                  shared_.limits.settings().renders_per_second,
                  shared_.limits.settings().render_burst, std::ceil(wait_s * 1000));
  reply_error(id, proto::ErrorCode::kBusy, what, false, wait_s);
  return false;
}

void Connection::enqueue(Outgoing out) {
  if (closed_) {
    recycle(out);
    return;
  }
  queued_bytes_ += out.footprint();
  queue_.push_back(std::move(out));
  wake_writer();
}

void Connection::recycle(Outgoing& out) {
  out.keep.reset();
  if (out.head.capacity() > 0) loop_.give_head(std::move(out.head));
  if (out.body.capacity() > 0) loop_.give_buffer(std::move(out.body));
}

void Connection::offer_room(std::uint32_t member, const RoomDelivery& delivery) {
  if (closed_ || reading_done_ || !room || room->member != member ||
      delivery.update.sequence <= room->sequence) {
    return;
  }
  room->sequence = delivery.update.sequence;
  Outgoing out;
  out.head = loop_.take_head();
  proto::append_frame(out.head, room->request_id, delivery.update);
  if (delivery.frame) {
    proto::append_prefix(out.head, room->request_id, delivery.frame->reply);
    out.mapped = delivery.frame->body;
    out.keep = delivery.frame;
  }
  if (room_next_) {
    ++room->spoiled;
    loop_.stats().add(loop_.stats().room_spoiled);
    recycle(*room_next_);
  }
  room_next_ = std::move(out);
  wake_writer();
}

std::optional<RoomMembership> Connection::leave_room() {
  if (!room) return std::nullopt;
  RoomMembership left = std::move(*room);
  room.reset();
  if (room_next_) {
    recycle(*room_next_);
    room_next_.reset();
  }
  if (left.room->leave(loop_, left.member, micros_between(shared_.started, Clock::now()))) {
    shared_.rooms.remove(*left.room);
  }
  return left;
}

void Connection::release(std::size_t bytes) {
  reserved_bytes_ -= bytes;
  if (bytes > 0 && may_read()) wake_reader();
}

void Connection::end_stream() {
  dataset_stream.reset();
  end_request();
}

void Connection::end_request() {
  --in_flight_;
  if (may_read()) wake_reader();
  wake_writer();
}

void Connection::report_failure(std::uint32_t id, const char* what, const std::exception& e) {
  spdlog::error("{}: {} failed: {}", peer_, what, e.what());
  // The log has the file; the client learns the dataset, camera and tile, not the server's paths.
  const auto* corrupt = dynamic_cast<const CorruptTile*>(&e);
  reply_error(id, proto::ErrorCode::kInternal, corrupt ? corrupt->client_message() : e.what());
}

}  // namespace lf::server
