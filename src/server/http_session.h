// Internal to src/server: one HTTP connection of the listener beside the protocol's TCP port:
// requests read with a bounded size and deadline, answered by http_routes.h, kept alive between
// requests; a WebSocket upgrade on /ws hands the socket to a WebSocketSession.
#pragma once

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <boost/asio/awaitable.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core/tcp_stream.hpp>
#include <memory>
#include <string>

#include "server/shared.h"

namespace lf::server {

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(Loop& loop, Shared& shared, boost::asio::ip::tcp::socket socket);
  ~HttpSession();
  HttpSession(const HttpSession&) = delete;
  HttpSession& operator=(const HttpSession&) = delete;

  void start();
  // Server shutdown: no further requests (a response being written finishes).
  void close();

 private:
  boost::asio::awaitable<void> run(std::shared_ptr<HttpSession>);

  Loop& loop_;
  Shared& shared_;
  boost::beast::tcp_stream stream_;
  std::string peer_;
  bool handed_over_ = false;  // the socket went to a WebSocketSession, which counts it now
};

}  // namespace lf::server
