// Internal to src/server: one client connection as the request handlers (handlers.h) see it,
// whatever transport carries it: its queue of replies, the requests in flight, the state the
// protocol keeps per connection (HELLO, a dataset stream, BYE), its deadlines, and its loop and
// server. A transport (TcpSession, WebSocketSession) derives from it: its reader hands over each
// whole frame (on_frame) while may_read() allows and otherwise pauses, its writer writes what
// next_writer_step() says, and it implements how its channel stops reading and closes.
#pragma once

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <spdlog/logger.h>

#include <boost/asio/awaitable.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "protocol/messages.h"
#include "server/fifo.h"
#include "server/shared.h"

namespace lf::server {

// A reply on its way out, written with one gather write of its parts.
struct Outgoing {
  std::vector<std::uint8_t> head{};        // header and fixed fields, or a whole small frame
  std::vector<std::uint8_t> body{};        // owned data (a pooled buffer), or empty
  std::span<const std::uint8_t> mapped{};  // data in a dataset mapping or in `keep`, or empty
  std::shared_ptr<const void> keep{};      // what mapped points into, when shared (a room's frame)
  std::size_t size() const { return head.size() + body.size() + mapped.size(); }
  // What it counts against the connection's queue limit: what it occupies, not only the bytes
  // it sends (a PONG's 32 bytes sit in a queue slot and an allocation several times their size).
  std::size_t footprint() const;
};

// The memory allocator's own bytes per block it hands out (glibc's malloc: a size word, and
// rounding to 16), counted in each reply's footprint.
inline constexpr std::size_t kAllocationOverhead = 16;

inline std::size_t Outgoing::footprint() const {
  const auto block = [](const std::vector<std::uint8_t>& v) {
    return v.capacity() == 0 ? 0 : v.capacity() + kAllocationOverhead;
  };
  // Its slot in the queue twice: the queue's ring doubles when full, so up to half of its slots
  // are spare.
  return 2 * sizeof(Outgoing) + block(head) + block(body) + mapped.size();
}

// The footprint of a reply of `data_bytes` of owned data (a frame, a cut image) before it is
// made, as a render or a cut reserves it (Connection::reserve).
inline std::size_t reply_footprint(std::size_t data_bytes) {
  return 2 * sizeof(Outgoing) + 2 * kAllocationOverhead + 64 + data_bytes;
}

class Room;
struct RoomDelivery;

// The room a connection is a member of (rooms.h), and what it was sent of it.
struct RoomMembership {
  std::shared_ptr<Room> room;
  std::uint32_t member = 0;
  std::uint32_t request_id = 0;  // its CREATE_ROOM's or JOIN_ROOM's: every update carries it
  std::uint64_t sequence = 0;    // of the newest update queued
  std::uint64_t views = 0, frames = 0, spoiled = 0;
};

// A dataset stream in progress (GET_DATASET): where it is, and what it has sent.
struct DatasetStream {
  std::uint32_t request_id = 0;
  int dataset = 0;         // catalog index
  bool transcode = false;  // a JPEG dataset sent as raw: each image is decoded by a job
  int camera = 0, tile = 0;
  std::uint32_t parts = 0;
  std::uint64_t bytes = 0;
  bool job_pending = false;
};

// A duration of seconds from the configuration, for deadlines.
inline std::chrono::steady_clock::duration seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(s));
}

class Connection : public std::enable_shared_from_this<Connection> {
 public:
  using Clock = std::chrono::steady_clock;

  Connection(Loop& loop, Shared& shared, std::string peer);
  virtual ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  Loop& loop() const { return loop_; }
  Shared& shared() const { return shared_; }
  const ServerConfig& config() const { return shared_.config; }
  const std::string& peer() const { return peer_; }

  // ---- What the transport calls ----

  // A whole frame arrived (`arrival`: when its last byte was read): its request is answered.
  void on_frame(const protocol::FrameHeader& header, std::span<const std::uint8_t> payload,
                Clock::time_point arrival);
  // A header the stream cannot go on from: the fatal ERROR that says why, then the close.
  void on_bad_header(protocol::HeaderStatus status, const protocol::FrameHeader& header);
  // Whether the transport may hand over more frames: not while too many requests are in flight
  // or too many reply bytes are queued or reserved (the client does not read), so that TCP
  // pushes back.
  bool may_read() const;

  // What the writer does next: write the queued replies (replies()), wait for more, or close
  // (all is answered, or the connection is being aborted).
  enum class WriterStep { kWrite, kWait, kClose };
  WriterStep next_writer_step();
  const Fifo<Outgoing>& replies() const { return queue_; }
  // The first `count` replies, `bytes` in all, were written.
  void sent(std::size_t count, std::size_t bytes);

  // Waits until the handlers queue replies or ease back-pressure (or the connection closes).
  boost::asio::awaitable<void> writer_pause();
  boost::asio::awaitable<void> reader_pause();

  // Between frames a client may stay quiet up to the idle timeout; a started frame must arrive
  // whole within the read timeout; a write must drain within the write timeout. The watchdog
  // (started by the transport) closes a connection whose write deadline passes, and answers a
  // read deadline with a fatal TIMEOUT.
  void set_read_deadline(Clock::time_point t);
  void set_write_deadline(Clock::time_point t);
  void clear_read_deadline() { read_deadline_ = Clock::time_point::max(); }
  void clear_write_deadline() { write_deadline_ = Clock::time_point::max(); }
  boost::asio::awaitable<void> watchdog(std::shared_ptr<Connection>);

  // Graceful: read no more requests, finish those in flight, then close.
  void begin_shutdown();
  // Now: pending replies are dropped.
  void close();
  bool closed() const { return closed_; }
  bool reading_done() const { return reading_done_; }

  // ---- What the handlers call ----

  void reply(std::uint32_t id, const protocol::Message& message);
  // An ERROR reply; a fatal one ends the connection once the replies queued before it are sent.
  // `retry_after_s` > 0: when the request may succeed if sent again (ERROR's optional field).
  void reply_error(std::uint32_t id, protocol::ErrorCode code, const std::string& what,
                   bool fatal = false, double retry_after_s = 0);
  // Whether the connection's subject may render now; answers request `id` with a BUSY that says
  // when to retry when not.
  bool render_allowed(std::uint32_t id, Clock::time_point now);
  void enqueue(Outgoing out);
  // A reply's parts go back to the loop's pools.
  void recycle(Outgoing& out);

  // Bytes a reply being made (a render's frame, a cut image) will occupy, counted against the
  // queue limit from when its request is accepted until release(), just before the reply is
  // queued: renders in progress are bound by the limit as queued replies are.
  void reserve(std::size_t bytes) { reserved_bytes_ += bytes; }
  void release(std::size_t bytes);

  // A request that needs work (a render, a cut image, a dataset stream) is in flight from
  // begin_request() to end_request(); a dataset stream ends with end_stream().
  void begin_request() { ++in_flight_; }
  void end_request();
  void end_stream();

  // Runs job(*this) on the loop's work queue, behind the work already queued there, keeping the
  // connection alive meanwhile and skipping the job if it has closed. The one failure policy: a
  // job that throws costs request `id` an INTERNAL error (logged) and ends it with `end` (the
  // request the job serves), and never costs the server or other clients anything.
  template <class Job>
  void run_job(std::uint32_t id, const char* what, Job job,
               void (Connection::*end)() = &Connection::end_request);
  // Logs an unexpected failure of request `id` and answers it with INTERNAL.
  void report_failure(std::uint32_t id, const char* what, const std::exception& e);

  // The access log's line, formatted only when the log is on (it is off on the hot path).
  template <class... Args>
  void log_access(fmt::format_string<Args...> format, Args&&... args) const {
    if (shared_.access_log) {
      shared_.access_log->info("{} {}", peer_, fmt::format(format, std::forward<Args>(args)...));
    }
  }

  // ---- What the protocol remembers per connection (handlers.cpp) ----
  bool hello_done = false;
  std::optional<auth::Claims> claims;  // a signed token's, from HELLO; none: every right
  // Whose connection it is for the per-subject limits (subject_limits.h), counted there from
  // HELLO until the connection ends.
  std::string subject;
  bool subject_counted = false;
  // Mutual TLS: the common name of the client's verified certificate; empty otherwise.
  std::string certificate_subject;
  std::optional<DatasetStream> dataset_stream;
  std::optional<std::uint32_t> bye;     // BYE received: its id, answered last
  std::uint64_t spoilable_renders = 0;  // RENDERs with kFlagSpoilable received: the newest's number
  std::optional<RoomMembership> room;
  // An update of the connection's room for member `member` (on this connection's loop): queued
  // to be written next, replacing one still waiting (spoiled, counted); dropped when the
  // connection has left the room, is closing, or has a newer one.
  void offer_room(std::uint32_t member, const RoomDelivery& delivery);
  // Leaves its room, if in one: what it was sent there.
  std::optional<RoomMembership> leave_room();
  // The footprints of the queued replies and the reservations of those being made.
  std::size_t queued_bytes() const { return queued_bytes_ + reserved_bytes_; }

 protected:
  // The transport's part: stop reading (no more requests will be handed over; a pending read
  // ends), and close its channel.
  virtual void stop_reading() = 0;
  virtual void close_transport() = 0;

 private:
  void wake_writer() { writer_wake_.cancel(); }
  void wake_reader() { reader_wake_.cancel(); }

  Loop& loop_;
  Shared& shared_;
  std::string peer_;
  boost::asio::steady_timer reader_wake_, writer_wake_, watchdog_;
  boost::system::error_code wake_error_;  // a pause ends when its timer is cancelled: ignored
  Clock::time_point read_deadline_ = Clock::time_point::max();
  Clock::time_point write_deadline_ = Clock::time_point::max();
  Fifo<Outgoing> queue_;
  std::optional<Outgoing> room_next_;  // a room's update waiting for the write in progress
  std::size_t queued_bytes_ = 0;       // footprints of the replies in queue_
  std::size_t reserved_bytes_ = 0;     // see reserve()
  int in_flight_ = 0;
  bool reading_done_ = false;  // no more requests will be read
  bool abort_ = false;         // close after the queued replies even if work is in flight
  bool closed_ = false;
};

// A reservation (Connection::reserve) released when it goes out of scope, so that a job that
// throws gives its bytes back too.
class Reserved {
 public:
  Reserved(Connection& c, std::size_t bytes) : c_(c), bytes_(bytes) {}
  ~Reserved() { release(); }
  Reserved(const Reserved&) = delete;
  Reserved& operator=(const Reserved&) = delete;
  void release() {
    c_.release(bytes_);
    bytes_ = 0;
  }

 private:
  Connection& c_;
  std::size_t bytes_;
};

template <class Job>
void Connection::run_job(std::uint32_t id, const char* what, Job job, void (Connection::*end)()) {
  loop_.post_work([self = shared_from_this(), id, what, end, job = std::move(job)]() mutable {
    if (self->closed_) return;
    try {
      job(*self);
    } catch (const std::exception& e) {
      self->report_failure(id, what, e);
      ((*self).*end)();
    }
  });
}

}  // namespace lf::server
