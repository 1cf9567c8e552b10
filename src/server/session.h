// Internal to src/server: one client connection. Three coroutines on the connection's loop: a
// reader (frames in, bounded by idle and frame deadlines, paused while too much is in flight or
// queued), a writer (replies out, gathered, stored bytes straight from the dataset mapping) and
// a watchdog (deadlines). Replies carry the request id and leave in the order they are ready.
#pragma once

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <boost/asio/awaitable.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <deque>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <spdlog/logger.h>

#include "protocol/messages.h"
#include "server/shared.h"

namespace lf::server {

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(Loop& loop, Shared& shared, boost::asio::ip::tcp::socket socket);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  void start();
  // Graceful: read no more requests, finish the ones in flight, then close.
  void begin_shutdown();
  // Now: pending replies are dropped.
  void close();

 private:
  using Clock = std::chrono::steady_clock;
  struct Outgoing {
    std::vector<std::uint8_t> head;       // header and fixed fields, or a whole small frame
    std::vector<std::uint8_t> body;       // owned data (a pooled buffer), or empty
    std::span<const std::uint8_t> mapped;  // data in a dataset mapping, or empty
    std::size_t size() const { return head.size() + body.size() + mapped.size(); }
  };
  struct Stream {
    std::uint32_t request_id = 0;
    int dataset = 0;
    bool transcode = false;  // JPEG dataset sent as raw
    int camera = 0, tile = 0;
    std::uint32_t parts = 0;
    std::uint64_t bytes = 0;
    bool job_pending = false;
  };

  // Each coroutine holds a reference to the session (its parameter) until it finishes.
  boost::asio::awaitable<void> read_loop(std::shared_ptr<Session>);
  boost::asio::awaitable<void> write_loop(std::shared_ptr<Session>);
  boost::asio::awaitable<void> watchdog(std::shared_ptr<Session>);

  void dispatch(const protocol::FrameHeader& header, std::span<const std::uint8_t> payload, Clock::time_point arrival);
  // The catalog index of a dataset, or -1 after answering UNKNOWN_DATASET.
  int find_dataset(std::uint32_t id, const std::string& name);
  void on_hello(std::uint32_t id, const protocol::Hello& m);
  void on_metadata(std::uint32_t id, const protocol::GetMetadata& m);
  void on_get_image(std::uint32_t id, const protocol::GetImage& m);
  void on_get_dataset(std::uint32_t id, const protocol::GetDataset& m);
  void on_render(std::uint32_t id, const protocol::Render& m, bool checksum, Clock::time_point arrival);
  void cut_image(std::uint32_t id, int dataset, int camera, protocol::PixelRect rect, protocol::ImageEncoding encoding);
  void pump_stream();

  void reply(std::uint32_t id, const protocol::Message& message);
  void reply_error(std::uint32_t id, protocol::ErrorCode code, const std::string& what, bool fatal = false);
  void enqueue(Outgoing out);
  void finish_request();
  bool may_read() const;
  void set_read_deadline(Clock::time_point t);
  void set_write_deadline(Clock::time_point t);
  // The access log's line, formatted only when the log is on (it is off on the hot path).
  template <class... Args>
  void log_access(fmt::format_string<Args...> format, Args&&... args) const {
    if (shared_.access_log) shared_.access_log->info("{} {}", peer_, fmt::format(format, std::forward<Args>(args)...));
  }

  Loop& loop_;
  Shared& shared_;
  boost::asio::ip::tcp::socket socket_;
  std::string peer_;
  boost::asio::steady_timer reader_wake_, writer_wake_, watchdog_;
  Clock::time_point read_deadline_ = Clock::time_point::max();
  Clock::time_point write_deadline_ = Clock::time_point::max();
  std::vector<std::uint8_t> read_buffer_;
  std::deque<Outgoing> queue_;
  std::size_t queued_bytes_ = 0;
  int in_flight_ = 0;
  std::optional<Stream> stream_;
  bool hello_done_ = false;
  std::optional<std::uint32_t> bye_;  // BYE received: its id, answered last
  bool reading_done_ = false;  // no more requests will be read
  bool abort_ = false;         // close after the queued replies even if work is in flight
  bool closed_ = false;
};

}  // namespace lf::server
