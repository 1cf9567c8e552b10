// Internal to src/server: a Connection carried by a TCP socket, the protocol's own transport, in
// the clear (TcpSession) or in TLS (TlsSession: the handshake first, within the read timeout).
// Its reader cuts frames out of the byte stream with a FrameReader; its writer gathers the
// queued replies into one write, stored bytes straight from the dataset mapping.
#pragma once

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <boost/asio/awaitable.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl/stream.hpp>
#include <memory>

#include "protocol/frame_reader.h"
#include "server/connection.h"

namespace lf::server {

template <class Stream>
class StreamSession final : public Connection {
 public:
  StreamSession(Loop& loop, Shared& shared, Stream stream);

  // Starts the reader, the writer and the watchdog, each holding the session until it ends
  // (after the TLS handshake, for TLS).
  void start();

 private:
  boost::asio::awaitable<void> handshake(std::shared_ptr<StreamSession>);
  void start_loops();
  boost::asio::awaitable<void> read_loop(std::shared_ptr<StreamSession>);
  boost::asio::awaitable<void> write_loop(std::shared_ptr<StreamSession>);
  boost::asio::ip::tcp::socket& socket();

  void stop_reading() override;
  void close_transport() override;

  Stream stream_;
  protocol::FrameReader reader_;
};

using TcpSession = StreamSession<boost::asio::ip::tcp::socket>;
using TlsSession = StreamSession<boost::asio::ssl::stream<boost::asio::ip::tcp::socket>>;

// "address:port" of a socket's peer, for logs.
std::string peer_name(const boost::asio::ip::tcp::socket& socket);

}  // namespace lf::server
