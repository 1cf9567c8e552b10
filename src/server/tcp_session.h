// Internal to src/server: a Connection carried by a TCP socket, the protocol's own transport. Its
// reader cuts frames out of the byte stream with a FrameReader; its writer gathers the queued
// replies into one write, stored bytes straight from the dataset mapping.
#pragma once

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <boost/asio/awaitable.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <memory>

#include "protocol/frame_reader.h"
#include "server/connection.h"

namespace lf::server {

class TcpSession final : public Connection {
 public:
  TcpSession(Loop& loop, Shared& shared, boost::asio::ip::tcp::socket socket);

  // Starts the reader, the writer and the watchdog, each holding the session until it ends.
  void start();

 private:
  boost::asio::awaitable<void> read_loop(std::shared_ptr<TcpSession>);
  boost::asio::awaitable<void> write_loop(std::shared_ptr<TcpSession>);

  void stop_reading() override;
  void close_transport() override;

  boost::asio::ip::tcp::socket socket_;
  protocol::FrameReader reader_;
};

// "address:port" of a socket's peer, for logs.
std::string peer_name(const boost::asio::ip::tcp::socket& socket);

}  // namespace lf::server
