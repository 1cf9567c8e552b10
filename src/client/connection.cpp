#include "client/connection.h"

#include <boost/asio/co_spawn.hpp>
#include <boost/asio/connect.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/redirect_error.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>

#include "protocol/frame_reader.h"

namespace lf::client {

namespace asio = boost::asio;
using asio::use_awaitable;
using asio::ip::tcp;
using boost::system::error_code;
namespace proto = protocol;

Connection::Connection(asio::io_context& io) : io_(io), socket_(io), writer_wake_(io) {}

Connection::~Connection() {
  close();
}

asio::awaitable<proto::Welcome> Connection::open(const std::string& host, std::uint16_t port,
                                                 std::string client_name, std::string token,
                                                 std::chrono::milliseconds timeout) {
  error_code ec;
  tcp::resolver resolver(io_);
  const auto endpoints = co_await resolver.async_resolve(host, std::to_string(port),
                                                         asio::redirect_error(use_awaitable, ec));
  if (ec)
    throw ClientError(ClientError::Kind::kConnect, "cannot resolve " + host + ": " + ec.message());
  // Bound the connect by the timeout too.
  asio::steady_timer guard(io_);
  guard.expires_after(timeout);
  guard.async_wait([this](error_code e) {
    if (!e && !open_) {
      error_code ignored;
      socket_.close(ignored);
    }
  });
  co_await asio::async_connect(socket_, endpoints, asio::redirect_error(use_awaitable, ec));
  guard.cancel();
  if (ec) {
    throw ClientError(ClientError::Kind::kConnect,
                      "cannot connect to " + host + ":" + std::to_string(port) + ": " +
                          (ec == asio::error::operation_aborted ? "timed out" : ec.message()));
  }
  socket_.set_option(tcp::no_delay(true), ec);
  open_ = true;
  asio::co_spawn(io_, read_loop(shared_from_this()), asio::detached);
  asio::co_spawn(io_, write_loop(shared_from_this()), asio::detached);
  const std::uint32_t id = send(
      proto::Hello{proto::kVersion, proto::kVersion, 0, std::move(client_name), std::move(token)});
  Reply r = co_await receive(id, timeout);
  forget(id);
  if (const auto* e = std::get_if<proto::ErrorReply>(&r.message)) {
    throw ClientError(
        ClientError::Kind::kConnect,
        "server refused the connection: " + proto::to_string(e->code) + ": " + e->message);
  }
  const auto* welcome = std::get_if<proto::Welcome>(&r.message);
  if (welcome == nullptr)
    throw ClientError(ClientError::Kind::kProtocol, "server did not answer HELLO with WELCOME");
  co_return *welcome;
}

std::uint32_t Connection::send(const proto::Message& request, std::uint16_t flags) {
  const std::uint32_t id = next_id_++;
  std::vector<std::uint8_t> frame = proto::encode_frame(id, request, flags);
  bytes_sent_ += frame.size();
  out_.push_back(std::move(frame));
  pending_.try_emplace(id);
  writer_wake_.cancel();
  return id;
}

asio::awaitable<Reply> Connection::receive(std::uint32_t id, std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (true) {
    auto it = pending_.find(id);
    if (it == pending_.end())
      throw ClientError(ClientError::Kind::kProtocol,
                        "no request " + std::to_string(id) + " is pending");
    if (!it->second.replies.empty()) {
      Reply r = std::move(it->second.replies.front());
      it->second.replies.pop_front();
      co_return r;
    }
    if (failed_) throw ClientError(ClientError::Kind::kClosed, failure_);
    if (Clock::now() >= deadline) {
      throw ClientError(ClientError::Kind::kTimeout, "no reply to request " + std::to_string(id) +
                                                         " within " +
                                                         std::to_string(timeout.count()) + " ms");
    }
    asio::steady_timer waiter(io_);
    waiter.expires_at(deadline);
    it->second.waiter = &waiter;
    error_code ec;
    co_await waiter.async_wait(asio::redirect_error(use_awaitable, ec));
    it = pending_.find(id);
    if (it != pending_.end()) it->second.waiter = nullptr;
  }
}

void Connection::forget(std::uint32_t id) {
  pending_.erase(id);
}

bool Connection::has_reply(std::uint32_t id) const {
  const auto it = pending_.find(id);
  return it != pending_.end() && !it->second.replies.empty();
}

Reply Connection::take(std::uint32_t id) {
  const auto it = pending_.find(id);
  if (it == pending_.end() || it->second.replies.empty()) {
    throw ClientError(ClientError::Kind::kProtocol,
                      "no reply to request " + std::to_string(id) + " has arrived");
  }
  Reply r = std::move(it->second.replies.front());
  it->second.replies.pop_front();
  return r;
}

void Connection::close() {
  if (!open_) return;
  open_ = false;
  error_code ignored;
  socket_.shutdown(tcp::socket::shutdown_both, ignored);
  socket_.close(ignored);
  writer_wake_.cancel();
  fail("connection closed");
}

void Connection::fail(const std::string& why) {
  if (!failed_) {
    failed_ = true;
    failure_ = why;
  }
  for (auto& [id, p] : pending_) {
    if (p.waiter != nullptr) p.waiter->cancel();
  }
}

asio::awaitable<void> Connection::read_loop(std::shared_ptr<Connection>) {
  // Replies may be large (raw frames): the reader grows to the largest one.
  proto::FrameReader reader(proto::kMaxPayloadBytes, 256 * 1024);
  error_code ec;
  while (open_) {
    // Hand out every complete frame that has arrived.
    proto::FrameHeader header;
    proto::HeaderStatus status;
    while ((status = reader.next(header)) == proto::HeaderStatus::kOk) {
      if (!take_reply(header, reader.payload())) co_return;
    }
    if (status != proto::HeaderStatus::kNeedMore) {
      fail("the server sent a malformed frame header");
      co_return;
    }
    const std::span<std::uint8_t> space = reader.space();
    const std::size_t n = co_await socket_.async_read_some(asio::buffer(space.data(), space.size()),
                                                           asio::redirect_error(use_awaitable, ec));
    if (ec) {
      fail(ec == asio::error::eof ? "the server closed the connection"
                                  : "connection lost: " + ec.message());
      co_return;
    }
    reader.filled(n);
  }
}

bool Connection::take_reply(const proto::FrameHeader& header,
                            std::span<const std::uint8_t> payload) {
  Reply r;
  r.header = header;
  r.payload.assign(payload.begin(), payload.end());
  bytes_received_ += r.wire_bytes();
  proto::Decoded d = proto::decode_payload(header, r.payload);
  if (!d.ok) {
    fail("the server sent a malformed " + std::string(proto::name_of(header.type)) + ": " + d.what);
    return false;
  }
  r.message = std::move(d.message);
  // A connection-level error (id 0, e.g. a timeout or BUSY) concerns every request.
  if (header.request_id == 0) {
    const auto* e = std::get_if<proto::ErrorReply>(&r.message);
    fail(e != nullptr
             ? "server closed the connection: " + proto::to_string(e->code) + ": " + e->message
             : "server sent a reply without a request id");
    return true;
  }
  const auto it = pending_.find(header.request_id);
  if (it == pending_.end()) return true;  // a forgotten request's late reply
  it->second.replies.push_back(std::move(r));
  if (it->second.waiter != nullptr) it->second.waiter->cancel();
  return true;
}

asio::awaitable<void> Connection::write_loop(std::shared_ptr<Connection>) {
  std::vector<asio::const_buffer> buffers;
  error_code ec;
  while (open_) {
    if (out_.empty()) {
      writer_wake_.expires_at(Clock::time_point::max());
      co_await writer_wake_.async_wait(asio::redirect_error(use_awaitable, ec));
      continue;
    }
    buffers.clear();
    std::size_t count = 0;
    for (const auto& frame : out_) {
      if (count == 64) break;
      buffers.emplace_back(asio::buffer(frame));
      ++count;
    }
    co_await asio::async_write(socket_, buffers, asio::redirect_error(use_awaitable, ec));
    if (ec) {
      fail("connection lost while sending: " + ec.message());
      co_return;
    }
    for (std::size_t i = 0; i < count; ++i) out_.pop_front();
  }
}

}  // namespace lf::client
