#include "server/websocket_session.h"

#include <spdlog/spdlog.h>

#include <array>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/redirect_error.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket/error.hpp>
#include <boost/beast/websocket/ssl.hpp>

namespace lf::server {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
namespace proto = protocol;
using asio::use_awaitable;
using boost::system::error_code;

namespace {

// A message is read in parts of at most this, so that a started one is bound by the read
// timeout (as a started frame is on TCP) and its header is checked before its payload is in.
constexpr std::size_t kReadPart = 64 * 1024;

}  // namespace

template <class Stream>
BasicWebSocketSession<Stream>::BasicWebSocketSession(Loop& loop, Shared& shared, Stream stream,
                                                     std::string peer)
    : Connection(loop, shared, std::move(peer)), ws_(std::move(stream)) {
  ws_.binary(true);
  // The frame checks below refuse anything larger first; this is the last line.
  ws_.read_message_max(proto::kHeaderBytes + shared.config.max_request_bytes + kReadPart);
  ws_.auto_fragment(false);
  error_code ignored;
  beast::get_lowest_layer(ws_).socket().set_option(asio::ip::tcp::no_delay(true), ignored);
}

template <class Stream>
void BasicWebSocketSession<Stream>::start(HttpRequest request) {
  const auto self = std::static_pointer_cast<BasicWebSocketSession>(shared_from_this());
  asio::co_spawn(loop().io(), run(self, std::move(request)), asio::detached);
}

template <class Stream>
void BasicWebSocketSession<Stream>::stop_reading() {
  error_code ignored;
  beast::get_lowest_layer(ws_).socket().shutdown(asio::ip::tcp::socket::shutdown_receive, ignored);
}

template <class Stream>
void BasicWebSocketSession<Stream>::close_transport() {
  error_code ignored;
  beast::get_lowest_layer(ws_).socket().shutdown(asio::ip::tcp::socket::shutdown_both, ignored);
  beast::get_lowest_layer(ws_).socket().close(ignored);
}

template <class Stream>
asio::awaitable<void> BasicWebSocketSession<Stream>::run(
    std::shared_ptr<BasicWebSocketSession> self, HttpRequest request) {
  error_code ec;
  set_write_deadline(Clock::now() + seconds(config().write_timeout_s));
  co_spawn(loop().io(), watchdog(self), asio::detached);
  co_await ws_.async_accept(request, asio::redirect_error(use_awaitable, ec));
  clear_write_deadline();
  if (ec) {
    spdlog::debug("{}: WebSocket handshake failed: {}", peer(), ec.message());
    close();
    co_return;
  }
  log_access("connect websocket");
  co_spawn(loop().io(), write_loop(self), asio::detached);
  co_await read_loop();
}

template <class Stream>
asio::awaitable<bool> BasicWebSocketSession<Stream>::read_message(proto::FrameHeader& header) {
  in_.clear();
  bool started = false;
  error_code ec;
  do {
    co_await ws_.async_read_some(in_, kReadPart, asio::redirect_error(use_awaitable, ec));
    if (ec) co_return false;
    if (!started) {
      started = true;
      set_read_deadline(Clock::now() + seconds(config().read_timeout_s));
    }
    const std::span<const std::uint8_t> bytes(static_cast<const std::uint8_t*>(in_.data().data()),
                                              in_.size());
    const proto::HeaderStatus status =
        proto::parse_header(bytes, header, config().max_request_bytes);
    if (status != proto::HeaderStatus::kOk && status != proto::HeaderStatus::kNeedMore) {
      // The rest of the message is read and dropped before the refusal: a socket closed with
      // bytes unread sends a reset, which makes the client's write fail and can destroy the
      // ERROR before the client reads it. read_message_max bounds what is read.
      while (!ec && !ws_.is_message_done()) {
        in_.clear();
        co_await ws_.async_read_some(in_, kReadPart, asio::redirect_error(use_awaitable, ec));
      }
      on_bad_header(status, header);
      co_return false;
    }
    if (status == proto::HeaderStatus::kOk &&
        bytes.size() > proto::kHeaderBytes + header.payload_length) {
      break;  // more than one frame: refused below
    }
  } while (!ws_.is_message_done());
  if (!ws_.got_binary()) {
    reply_error(0, proto::ErrorCode::kMalformed,
                "WebSocket messages must be binary, one protocol frame each", true);
    co_return false;
  }
  if (in_.size() < proto::kHeaderBytes ||
      in_.size() != proto::kHeaderBytes + header.payload_length) {
    reply_error(header.request_id, proto::ErrorCode::kMalformed,
                "a WebSocket message of " + std::to_string(in_.size()) +
                    " bytes is not exactly one protocol frame",
                true);
    co_return false;
  }
  co_return true;
}

template <class Stream>
asio::awaitable<void> BasicWebSocketSession<Stream>::read_loop() {
  while (!reading_done()) {
    if (!may_read()) {
      co_await reader_pause();
      continue;
    }
    set_read_deadline(Clock::now() + seconds(config().idle_timeout_s));
    proto::FrameHeader header;
    if (!co_await read_message(header)) break;
    const auto* data = static_cast<const std::uint8_t*>(in_.data().data());
    on_frame(header, std::span(data + proto::kHeaderBytes, header.payload_length), Clock::now());
  }
  clear_read_deadline();
  begin_shutdown();
}

template <class Stream>
asio::awaitable<void> BasicWebSocketSession<Stream>::write_loop(
    std::shared_ptr<BasicWebSocketSession>) {
  error_code ec;
  while (!closed()) {
    const WriterStep step = next_writer_step();
    if (step == WriterStep::kClose) break;
    if (step == WriterStep::kWait) {
      co_await writer_pause();
      continue;
    }
    // One reply, one message.
    const Outgoing& o = replies().front();
    const std::array<asio::const_buffer, 3> parts = {
        asio::buffer(o.head), asio::buffer(o.body), asio::buffer(o.mapped.data(), o.mapped.size())};
    const std::size_t bytes = o.size();
    set_write_deadline(Clock::now() + seconds(config().write_timeout_s));
    co_await ws_.async_write(parts, asio::redirect_error(use_awaitable, ec));
    clear_write_deadline();
    if (ec) break;
    sent(1, bytes);
  }
  if (!ec && !closed()) {
    // A clean close, so the browser sees the connection end after the last reply.
    set_write_deadline(Clock::now() + seconds(config().write_timeout_s));
    co_await ws_.async_close(websocket::close_code::normal,
                             asio::redirect_error(use_awaitable, ec));
  }
  close();
}

template class BasicWebSocketSession<beast::tcp_stream>;
template class BasicWebSocketSession<beast::ssl_stream<beast::tcp_stream>>;

}  // namespace lf::server
