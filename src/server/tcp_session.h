// Internal to src/server: a Connection carried by a TCP socket. Three coroutines on the
// connection's loop: a reader (frames in through a FrameReader, bounded by idle and frame
// deadlines, paused while the Connection applies back-pressure), a writer (replies out,
// gathered, stored bytes straight from the dataset mapping) and a watchdog (deadlines).
#pragma once

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <boost/asio/awaitable.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <memory>

#include "protocol/frame_reader.h"
#include "server/connection.h"

namespace lf::server {

class TcpSession final : public Connection {
 public:
  TcpSession(Loop& loop, Shared& shared, boost::asio::ip::tcp::socket socket);

  void start();

 private:
  // Each coroutine holds a reference to the session (its parameter) until it finishes.
  boost::asio::awaitable<void> read_loop(std::shared_ptr<TcpSession>);
  boost::asio::awaitable<void> write_loop(std::shared_ptr<TcpSession>);
  boost::asio::awaitable<void> watchdog(std::shared_ptr<TcpSession>);

  void wake_writer() override { writer_wake_.cancel(); }
  void wake_reader() override { reader_wake_.cancel(); }
  void stop_reading() override;
  void close_transport() override;

  void set_read_deadline(Clock::time_point t);
  void set_write_deadline(Clock::time_point t);
  std::shared_ptr<TcpSession> self() {
    return std::static_pointer_cast<TcpSession>(shared_from_this());
  }

  boost::asio::ip::tcp::socket socket_;
  boost::asio::steady_timer reader_wake_, writer_wake_, watchdog_;
  Clock::time_point read_deadline_ = Clock::time_point::max();
  Clock::time_point write_deadline_ = Clock::time_point::max();
  protocol::FrameReader reader_;
};

}  // namespace lf::server
