// Internal to src/server: one HTTP connection of the listener beside the protocol's TCP port:
// requests read with a bounded size and deadline, answered by http_routes.h, kept alive between
// requests; a WebSocket upgrade on /ws hands the socket to a WebSocketSession.
#pragma once

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <boost/asio/awaitable.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core/tcp_stream.hpp>
#include <boost/beast/ssl/ssl_stream.hpp>
#include <memory>
#include <string>

#include "server/shared.h"

namespace lf::server {

// What the server's shutdown needs of an HTTP session, whatever its stream.
class HttpSessionBase {
 public:
  virtual ~HttpSessionBase() = default;
  // Server shutdown: no further requests (a response being written finishes).
  virtual void close() = 0;
};

// Over plain TCP (HttpSession) or TLS (HttpsSession: the handshake first, within the read
// timeout); a WebSocket upgrade hands the stream, TLS and all, to a WebSocketSession.
template <class Stream>
class BasicHttpSession final : public HttpSessionBase,
                               public std::enable_shared_from_this<BasicHttpSession<Stream>> {
 public:
  BasicHttpSession(Loop& loop, Shared& shared, Stream stream);
  ~BasicHttpSession() override;
  BasicHttpSession(const BasicHttpSession&) = delete;
  BasicHttpSession& operator=(const BasicHttpSession&) = delete;

  void start();
  void close() override;

 private:
  boost::asio::awaitable<void> run(std::shared_ptr<BasicHttpSession>);

  Loop& loop_;
  Shared& shared_;
  Stream stream_;
  std::string peer_;
  bool handed_over_ = false;  // the socket went to a WebSocketSession, which counts it now
};

using HttpSession = BasicHttpSession<boost::beast::tcp_stream>;
using HttpsSession = BasicHttpSession<boost::beast::ssl_stream<boost::beast::tcp_stream>>;

}  // namespace lf::server
