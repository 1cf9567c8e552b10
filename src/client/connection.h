// An asynchronous protocol connection for clients (docs/protocol.md): connect and handshake,
// send requests with fresh ids, and await each request's replies by id while others are in
// flight (pipelining). Runs on one io_context thread; many connections can share one thread.
#pragma once

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <boost/asio/awaitable.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

#include "protocol/messages.h"

namespace lf::client {

// Connection failures, timeouts, protocol violations and parts that fail their CRC-32. Server
// ERROR replies are not exceptions: they arrive as replies.
class ClientError : public std::runtime_error {
 public:
  enum class Kind { kConnect, kClosed, kTimeout, kProtocol, kChecksum };
  ClientError(Kind kind, const std::string& what) : std::runtime_error(what), kind_(kind) {}
  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

struct Reply {
  protocol::FrameHeader header;
  std::vector<std::uint8_t> payload;
  protocol::Message message;  // spans point into payload, which moves with the Reply
  std::size_t wire_bytes() const { return protocol::kHeaderBytes + payload.size(); }
};

class Connection : public std::enable_shared_from_this<Connection> {
 public:
  using Clock = std::chrono::steady_clock;

  explicit Connection(boost::asio::io_context& io);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  // Connects, sends HELLO and waits for WELCOME; throws ClientError (an ERROR reply, e.g. a bad
  // token or a busy server, becomes a kConnect error with the server's message).
  boost::asio::awaitable<protocol::Welcome> open(const std::string& host, std::uint16_t port,
                                                 std::string client_name, std::string token,
                                                 std::chrono::milliseconds timeout);

  // Queues a request; returns its id. Replies are kept until receive() takes them.
  std::uint32_t send(const protocol::Message& request, std::uint16_t flags = 0);
  // The next reply to request `id`; throws ClientError on timeout or a lost connection.
  boost::asio::awaitable<Reply> receive(std::uint32_t id, std::chrono::milliseconds timeout);
  // Drops what is left for `id` (replies that arrive later are discarded).
  void forget(std::uint32_t id);
  bool has_reply(std::uint32_t id) const;
  // The next reply to `id` when has_reply(id); throws ClientError otherwise.
  Reply take(std::uint32_t id);

  void close();
  bool is_open() const { return open_ && !failed_; }

  std::uint64_t bytes_received() const { return bytes_received_; }
  std::uint64_t bytes_sent() const { return bytes_sent_; }

 private:
  struct Pending {
    std::deque<Reply> replies;
    boost::asio::steady_timer* waiter = nullptr;
  };
  boost::asio::awaitable<void> read_loop(std::shared_ptr<Connection>);
  boost::asio::awaitable<void> write_loop(std::shared_ptr<Connection>);
  // Files one received frame under its request; false when the connection failed on it.
  bool take_reply(const protocol::FrameHeader& header, std::span<const std::uint8_t> payload);
  void fail(const std::string& why);

  boost::asio::io_context& io_;
  boost::asio::ip::tcp::socket socket_;
  boost::asio::steady_timer writer_wake_;
  std::deque<std::vector<std::uint8_t>> out_;
  std::unordered_map<std::uint32_t, Pending> pending_;
  std::uint32_t next_id_ = 1;
  bool open_ = false;
  bool failed_ = false;
  std::string failure_;
  std::uint64_t bytes_received_ = 0, bytes_sent_ = 0;
};

}  // namespace lf::client
