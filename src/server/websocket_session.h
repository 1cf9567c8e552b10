// Internal to src/server: a Connection carried by a WebSocket (the browser viewer's transport):
// the protocol unchanged, one protocol frame per binary message each way. Same handlers, limits,
// deadlines and counters as TcpSession; a message that is not exactly one frame is a fatal
// MALFORMED, a frame over the request limit a fatal FRAME_TOO_LARGE, as on TCP.
#pragma once

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <boost/asio/awaitable.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/core/tcp_stream.hpp>
#include <boost/beast/ssl/ssl_stream.hpp>
#include <boost/beast/websocket/stream.hpp>
#include <memory>
#include <string>

#include "server/connection.h"
#include "server/http_routes.h"

namespace lf::server {

// Over the HTTP session's stream: plain TCP, or TLS.
template <class Stream>
class BasicWebSocketSession final : public Connection {
 public:
  BasicWebSocketSession(Loop& loop, Shared& shared, Stream stream, std::string peer);

  // Completes the upgrade `request` asked for, then serves the connection.
  void start(HttpRequest request);

 private:
  boost::asio::awaitable<void> run(std::shared_ptr<BasicWebSocketSession>, HttpRequest request);
  boost::asio::awaitable<void> read_loop();
  // One whole message into in_; false when the connection ended or the message was refused.
  boost::asio::awaitable<bool> read_message(protocol::FrameHeader& header);
  boost::asio::awaitable<void> write_loop(std::shared_ptr<BasicWebSocketSession>);

  void stop_reading() override;
  void close_transport() override;

  boost::beast::websocket::stream<Stream> ws_;
  boost::beast::flat_buffer in_;
};

using WebSocketSession = BasicWebSocketSession<boost::beast::tcp_stream>;
using SecureWebSocketSession =
    BasicWebSocketSession<boost::beast::ssl_stream<boost::beast::tcp_stream>>;

}  // namespace lf::server
