#include "server/connection.h"

#include <spdlog/spdlog.h>

#include "server/handlers.h"

namespace lf::server {

namespace proto = protocol;

Connection::Connection(Loop& loop, Shared& shared, std::string peer)
    : loop_(loop), shared_(shared), peer_(std::move(peer)) {
  loop_.connections().insert(this);
  loop_.stats().connections_open.fetch_add(1, std::memory_order_relaxed);
  loop_.stats().add(loop_.stats().connections_total);
}

Connection::~Connection() {
  loop_.connections().erase(this);
  loop_.stats().connections_open.fetch_sub(1, std::memory_order_relaxed);
  shared_.open_connections.fetch_sub(1, std::memory_order_relaxed);
}

void Connection::on_frame(const proto::FrameHeader& header, std::span<const std::uint8_t> payload,
                          Clock::time_point arrival) {
  loop_.stats().add(loop_.stats().bytes_in, proto::kHeaderBytes + payload.size());
  loop_.stats().add(loop_.stats().requests);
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
    case proto::HeaderStatus::kNeedMore: return;
  }
}

bool Connection::may_read() const {
  return in_flight_ < config().max_in_flight && queued_bytes_ <= config().max_queued_bytes;
}

Connection::WriterStep Connection::next_writer_step() {
  if (queue_.empty() && stream) pump_stream(*this);
  if (!queue_.empty()) return WriterStep::kWrite;
  const bool finished = reading_done_ && in_flight_ == 0 && !stream;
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
    if (queue_.front().body.capacity() > 0) loop_.give_buffer(std::move(queue_.front().body));
    queue_.pop_front();
  }
  queued_bytes_ -= bytes;
  loop_.stats().add(loop_.stats().bytes_out, bytes);
  if (may_read()) wake_reader();
  if (stream) pump_stream(*this);
}

void Connection::begin_shutdown() {
  if (closed_ || reading_done_) return;
  reading_done_ = true;
  stop_reading();
  wake_writer();
}

void Connection::close() {
  if (closed_) return;
  closed_ = true;
  reading_done_ = true;
  close_transport();
  log_access("close");
}

void Connection::reply(std::uint32_t id, const proto::Message& message) {
  Outgoing out;
  proto::append_frame(out.head, id, message);
  enqueue(std::move(out));
}

void Connection::reply_error(std::uint32_t id, proto::ErrorCode code, const std::string& what,
                             bool fatal) {
  loop_.stats().add(loop_.stats().errors);
  spdlog::debug("{}: request {}: {}: {}{}", peer_, id, proto::to_string(code), what,
                fatal ? " (closing)" : "");
  log_access("error {}: {}", proto::to_string(code), what);
  reply(id, proto::ErrorReply{code, what});
  if (fatal) {
    abort_ = true;
    begin_shutdown();
  }
}

void Connection::enqueue(Outgoing out) {
  if (closed_) {
    if (out.body.capacity() > 0) loop_.give_buffer(std::move(out.body));
    return;
  }
  queued_bytes_ += out.size();
  queue_.push_back(std::move(out));
  wake_writer();
}

void Connection::end_stream() {
  stream.reset();
  end_request();
}

void Connection::end_request() {
  --in_flight_;
  if (may_read()) wake_reader();
  wake_writer();
}

void Connection::report_failure(std::uint32_t id, const char* what, const std::exception& e) {
  spdlog::error("{}: {} failed: {}", peer_, what, e.what());
  reply_error(id, proto::ErrorCode::kInternal, e.what());
}

}  // namespace lf::server
