#include "server/tcp_session.h"

#include <spdlog/spdlog.h>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>

#include <boost/asio/redirect_error.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>
#include <span>

#include "server/draining_read.h"

namespace lf::server {

namespace asio = boost::asio;
using asio::use_awaitable;
using asio::ip::tcp;
using boost::system::error_code;
namespace proto = protocol;

namespace {

// Room for any request the server accepts, so a whole one always fits.
std::size_t read_buffer_bytes(const ServerConfig& config) {
  return std::max<std::size_t>(64 * 1024, proto::kHeaderBytes + config.max_request_bytes);
}

}  // namespace

std::string peer_name(const tcp::socket& socket) {
  error_code ec;
  const auto endpoint = socket.remote_endpoint(ec);
  return ec ? std::string("?")
            : endpoint.address().to_string() + ":" + std::to_string(endpoint.port());
}

namespace {

template <class Stream>
constexpr bool kTls = std::is_same_v<Stream, asio::ssl::stream<tcp::socket>>;

tcp::socket& socket_of(tcp::socket& s) {
  return s;
}
tcp::socket& socket_of(asio::ssl::stream<tcp::socket>& s) {
  return s.next_layer();
}

}  // namespace

template <class Stream>
StreamSession<Stream>::StreamSession(Loop& loop, Shared& shared, Stream stream)
    : Connection(loop, shared, peer_name(socket_of(stream))),
      stream_(std::move(stream)),
      reader_(shared.config.max_request_bytes, read_buffer_bytes(shared.config)) {
  error_code ignored;
  socket().set_option(tcp::no_delay(true), ignored);
}

template <class Stream>
tcp::socket& StreamSession<Stream>::socket() {
  return socket_of(stream_);
}

template <class Stream>
void StreamSession<Stream>::start() {
  log_access("connect");
  const auto self = std::static_pointer_cast<StreamSession>(shared_from_this());
  if constexpr (kTls<Stream>) {
    asio::co_spawn(loop().io(), handshake(self), asio::detached);
  } else {
    start_loops();
  }
}

template <class Stream>
void StreamSession<Stream>::start_loops() {
  const auto self = std::static_pointer_cast<StreamSession>(shared_from_this());
  asio::co_spawn(loop().io(), read_loop(self), asio::detached);
  asio::co_spawn(loop().io(), write_loop(self), asio::detached);
  asio::co_spawn(loop().io(), watchdog(self), asio::detached);
}

template <class Stream>
asio::awaitable<void> StreamSession<Stream>::handshake(std::shared_ptr<StreamSession> self) {
  if constexpr (kTls<Stream>) {
    // A client that does not complete the handshake within the read timeout is dropped: the
    // socket's close ends the handshake.
    asio::steady_timer deadline(loop().io());
    deadline.expires_after(seconds(config().read_timeout_s));
    deadline.async_wait([weak = std::weak_ptr<StreamSession>(self)](error_code ec) {
      if (ec) return;
      if (const auto s = weak.lock()) {
        error_code ignored;
        s->socket().close(ignored);
      }
    });
    error_code ec;
    co_await stream_.async_handshake(asio::ssl::stream_base::server,
                                     asio::redirect_error(use_awaitable, ec));
    deadline.cancel();
    if (!ec) {
      // A verified client certificate (mutual TLS) names its holder.
      if (X509* certificate = SSL_get1_peer_certificate(stream_.native_handle())) {
        char name[256] = {};
        if (X509_NAME_get_text_by_NID(X509_get_subject_name(certificate), NID_commonName, name,
                                      sizeof name) > 0) {
          certificate_subject = name;
        }
        X509_free(certificate);
      }
    }
    if (ec) {
      // No ERROR frame: without TLS there is no channel to send one in.
      spdlog::info("{}: TLS handshake failed: {}", peer(), ec.message());
      log_access("TLS handshake failed: {}", ec.message());
      close();
      co_return;
    }
    start_loops();
  }
}

template <class Stream>
void StreamSession<Stream>::stop_reading() {
  error_code ignored;
  socket().shutdown(tcp::socket::shutdown_receive, ignored);  // ends a pending read
}

template <class Stream>
void StreamSession<Stream>::close_transport() {
  error_code ignored;
  socket().shutdown(tcp::socket::shutdown_both, ignored);
  socket().close(ignored);
}

template <class Stream>
asio::awaitable<void> StreamSession<Stream>::read_loop(std::shared_ptr<StreamSession>) {
  const ServerConfig& c = config();
  bool frame_started = false;
  error_code ec;
  while (!reading_done()) {
    // Every complete frame of a read is handed over before the next read, as long as
    // back-pressure allows: a burst of pipelined requests is seen at once, so quick replies (a
    // pong) are not held behind queued work (renders) that arrived in the same burst.
    while (may_read() && !reading_done()) {
      proto::FrameHeader header;
      const proto::HeaderStatus status = reader_.next(header);
      if (status == proto::HeaderStatus::kNeedMore) break;
      if (status != proto::HeaderStatus::kOk) {
        on_bad_header(status, header);
        co_return;
      }
      on_frame(header, reader_.payload(), Clock::now());
      frame_started = false;
    }
    if (reading_done()) break;
    if (!may_read()) {
      // A client that does not read its replies, or has too much outstanding, is not read
      // from until that drains: TCP pushes back.
      co_await reader_pause();
      continue;
    }
    if (reader_.buffered() == 0) {
      set_read_deadline(Clock::now() + seconds(c.idle_timeout_s));
      frame_started = false;
    } else if (!frame_started) {
      set_read_deadline(Clock::now() + seconds(c.read_timeout_s));
      frame_started = true;
    }
    // One read per wake-up: the buffer holds any request whole, and in the clear a read that
    // comes back short waits for the next readiness instead of reading again (draining_read.h).
    const std::span<std::uint8_t> space = reader_.space();
    const asio::mutable_buffer buffer(space.data(), space.size());
    std::size_t n = 0;
    if constexpr (kTls<Stream>) {
      n = co_await stream_.async_read_some(buffer, asio::redirect_error(use_awaitable, ec));
    } else {
      n = co_await stream_.async_read_some(DrainingBuffer{buffer},
                                           asio::redirect_error(use_awaitable, ec));
    }
    if (ec) break;
    reader_.filled(n);
  }
  // The client closed its side, vanished, or we stopped reading: the writer finishes what is
  // in flight and closes.
  clear_read_deadline();
  begin_shutdown();
}

template <class Stream>
asio::awaitable<void> StreamSession<Stream>::write_loop(std::shared_ptr<StreamSession>) {
  const ServerConfig& c = config();
  std::vector<asio::const_buffer> buffers;
  error_code ec;
  while (!closed()) {
    const WriterStep step = next_writer_step();
    if (step == WriterStep::kClose) break;
    if (step == WriterStep::kWait) {
      co_await writer_pause();
      continue;
    }
    // Gather what is queued, up to a bound, into one write.
    buffers.clear();
    std::size_t count = 0, bytes = 0;
    for (const Outgoing& o : replies()) {
      if (count == 64 || (count > 0 && bytes > (4u << 20))) break;
      buffers.emplace_back(asio::buffer(o.head));
      if (!o.body.empty()) buffers.emplace_back(asio::buffer(o.body));
      if (!o.mapped.empty()) buffers.emplace_back(asio::buffer(o.mapped.data(), o.mapped.size()));
      bytes += o.size();
      ++count;
    }
    set_write_deadline(Clock::now() + seconds(c.write_timeout_s));
    // A span, not the vector: the write's operation keeps a copy of its buffer sequence, and a
    // copied vector would cost two allocations per write.
    co_await asio::async_write(stream_, std::span<const asio::const_buffer>(buffers),
                               asio::redirect_error(use_awaitable, ec));
    clear_write_deadline();
    if (ec) break;  // the client vanished mid-transfer
    sent(count, bytes);
  }
  close();
}

template class StreamSession<tcp::socket>;
template class StreamSession<asio::ssl::stream<tcp::socket>>;

}  // namespace lf::server
