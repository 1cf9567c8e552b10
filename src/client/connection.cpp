#include "client/connection.h"

#include <algorithm>
#include <random>

#include <boost/asio/co_spawn.hpp>
#include <boost/asio/connect.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/redirect_error.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>

#include "common/error.h"
#include "common/parse.h"
#include "protocol/frame_reader.h"

namespace lf::client {

namespace asio = boost::asio;
using asio::use_awaitable;
using asio::ip::tcp;
using boost::system::error_code;
namespace proto = protocol;

std::vector<Endpoint> parse_endpoints(const std::string& text) {
  std::vector<Endpoint> out;
  std::size_t begin = 0;
  while (begin <= text.size()) {
    const std::size_t comma = std::min(text.find(',', begin), text.size());
    const std::string entry = text.substr(begin, comma - begin);
    const std::size_t colon = entry.rfind(':');
    if (colon == std::string::npos || colon == 0)
      throw Error("a server must be host:port, not '" + entry + "'");
    try {
      out.push_back({entry.substr(0, colon),
                     static_cast<std::uint16_t>(parse_int(entry.substr(colon + 1), 1, 65535))});
    } catch (const Error& e) {
      throw Error("server '" + entry + "': port: " + e.what());
    }
    begin = comma + 1;
  }
  return out;
}

std::chrono::milliseconds ReconnectPolicy::delay(int attempt) const {
  auto d = initial_delay;
  for (int k = 1; k < attempt && d < max_delay; ++k) d *= 2;
  return std::min(d, max_delay);
}

Connection::Connection(asio::io_context& io)
    : io_(io), socket_(io), writer_wake_(io), reconnect_pause_(io) {}

Connection::~Connection() {
  close();
}

asio::awaitable<proto::Welcome> Connection::open(const std::string& host, std::uint16_t port,
                                                 std::string client_name, std::string token,
                                                 std::chrono::milliseconds timeout) {
  std::vector<Endpoint> servers(1);
  servers[0].host = host;
  servers[0].port = port;
  co_return co_await open(std::move(servers), std::move(client_name), std::move(token), timeout,
                          ReconnectPolicy{});
}

asio::awaitable<proto::Welcome> Connection::open(std::vector<Endpoint> servers,
                                                 std::string client_name, std::string token,
                                                 std::chrono::milliseconds timeout,
                                                 ReconnectPolicy policy) {
  if (servers.empty()) throw ClientError(ClientError::Kind::kConnect, "no server to connect to");
  servers_ = std::move(servers);
  client_name_ = std::move(client_name);
  token_ = std::move(token);
  timeout_ = timeout;
  policy_ = policy;
  std::string last;
  for (current_ = 0; current_ < servers_.size(); ++current_) {
    try {
      proto::Welcome welcome = co_await connect(servers_[current_], timeout);
      open_ = true;
      start_loops();
      co_return welcome;
    } catch (const ClientError& e) {
      if (servers_.size() == 1) throw;
      last = e.what();
    }
  }
  current_ = 0;
  throw ClientError(ClientError::Kind::kConnect, "no server answered; the last: " + last);
}

std::shared_ptr<asio::ssl::context> make_tls_context(const TlsOptions& options) {
  auto context = std::make_shared<asio::ssl::context>(asio::ssl::context::tls_client);
  SSL_CTX_set_min_proto_version(context->native_handle(), TLS1_2_VERSION);
  const auto load = [](const std::filesystem::path& file, const char* what, auto&& how) {
    error_code ec;
    how(ec);
    if (ec)
      throw Error("cannot load the TLS " + std::string(what) + " " + file.string() + ": " +
                  ec.message());
  };
  if (options.ca_file.empty()) {
    load("", "system CAs", [&](error_code& ec) { context->set_default_verify_paths(ec); });
  } else {
    load(options.ca_file, "CA file",
         [&](error_code& ec) { context->load_verify_file(options.ca_file.string(), ec); });
  }
  if (options.certificate_file.empty() != options.key_file.empty())
    throw Error("a TLS client certificate needs its key, and a key its certificate");
  if (!options.certificate_file.empty()) {
    load(options.certificate_file, "certificate", [&](error_code& ec) {
      context->use_certificate_chain_file(options.certificate_file.string(), ec);
    });
    load(options.key_file, "key", [&](error_code& ec) {
      context->use_private_key_file(options.key_file.string(), asio::ssl::context::pem, ec);
    });
  }
  return context;
}

asio::awaitable<proto::Welcome> Connection::connect(const Endpoint& server,
                                                    std::chrono::milliseconds timeout) {
  const std::string where = server.to_string();
  error_code ec;
  drop_socket();
  if (tls_context_) {
    tls_ = std::make_shared<TlsStream>(io_, *tls_context_);
  } else {
    socket_ = tcp::socket(io_);
  }
  tcp::resolver resolver(io_);
  const auto endpoints = co_await resolver.async_resolve(server.host, std::to_string(server.port),
                                                         asio::redirect_error(use_awaitable, ec));
  if (ec) {
    throw ClientError(ClientError::Kind::kConnect,
                      "cannot resolve " + server.host + ": " + ec.message());
  }
  // The connect and the handshake are bounded by the timeout: the guard closes the socket.
  auto done = std::make_shared<bool>(false);
  asio::steady_timer guard(io_);
  guard.expires_after(timeout);
  guard.async_wait([this, done](error_code e) {
    if (!e && !*done) {
      error_code ignored;
      socket().close(ignored);
    }
  });
  struct Disarm {
    std::shared_ptr<bool> done;
    asio::steady_timer& guard;
    ~Disarm() {
      *done = true;
      guard.cancel();
    }
  } disarm{done, guard};
  co_await asio::async_connect(socket(), endpoints, asio::redirect_error(use_awaitable, ec));
  if (ec) {
    throw ClientError(ClientError::Kind::kConnect,
                      "cannot connect to " + where + ": " +
                          (ec == asio::error::operation_aborted ? "timed out" : ec.message()));
  }
  socket().set_option(tcp::no_delay(true), ec);
  if (tls_) {
    // The server's certificate must name the host (SNI and verification alike).
    SSL* ssl = tls_->native_handle();
    error_code not_ip;
    asio::ip::make_address(server.host, not_ip);
    X509_VERIFY_PARAM* param = SSL_get0_param(ssl);
    if (not_ip) {
      // SSL_set_tlsext_host_name, without its macro's C cast.
      SSL_ctrl(ssl, SSL_CTRL_SET_TLSEXT_HOSTNAME, TLSEXT_NAMETYPE_host_name,
               const_cast<char*>(server.host.c_str()));
      X509_VERIFY_PARAM_set1_host(param, server.host.c_str(), 0);
    } else {
      X509_VERIFY_PARAM_set1_ip_asc(param, server.host.c_str());
    }
    tls_->set_verify_mode(asio::ssl::verify_peer);
    co_await tls_->async_handshake(asio::ssl::stream_base::client,
                                   asio::redirect_error(use_awaitable, ec));
    if (ec) {
      throw ClientError(ClientError::Kind::kConnect,
                        "TLS handshake with " + where + " failed: " +
                            (ec == asio::error::operation_aborted ? "timed out" : ec.message()));
    }
  }
  // HELLO and its WELCOME, before any request: nothing else is on the wire yet.
  const std::vector<std::uint8_t> hello = proto::encode_frame(
      next_id_++, proto::Hello{proto::kVersion, proto::kVersion, 0, client_name_, token_});
  if (tls_) {
    co_await asio::async_write(*tls_, asio::buffer(hello), asio::redirect_error(use_awaitable, ec));
  } else {
    co_await asio::async_write(socket_, asio::buffer(hello),
                               asio::redirect_error(use_awaitable, ec));
  }
  bytes_sent_ += hello.size();
  proto::FrameReader reader(1 << 20, 4096);
  proto::FrameHeader header;
  proto::HeaderStatus status = proto::HeaderStatus::kNeedMore;
  while (!ec && (status = reader.next(header)) == proto::HeaderStatus::kNeedMore) {
    const std::span<std::uint8_t> space = reader.space();
    const auto buffer = asio::buffer(space.data(), space.size());
    const std::size_t n =
        tls_ ? co_await tls_->async_read_some(buffer, asio::redirect_error(use_awaitable, ec))
             : co_await socket_.async_read_some(buffer, asio::redirect_error(use_awaitable, ec));
    reader.filled(n);
  }
  if (ec) {
    throw ClientError(ClientError::Kind::kConnect,
                      "no WELCOME from " + where + ": " +
                          (ec == asio::error::operation_aborted ? "timed out" : ec.message()));
  }
  if (status != proto::HeaderStatus::kOk)
    throw ClientError(ClientError::Kind::kProtocol, where + " sent a malformed frame header");
  const std::vector<std::uint8_t> payload(reader.payload().begin(), reader.payload().end());
  bytes_received_ += proto::kHeaderBytes + payload.size();
  if (reader.buffered() != 0)
    throw ClientError(ClientError::Kind::kProtocol, where + " sent more than WELCOME");
  proto::Decoded d = proto::decode_payload(header, payload);
  if (!d.ok)
    throw ClientError(ClientError::Kind::kProtocol, where + " sent a malformed reply: " + d.what);
  if (const auto* e = std::get_if<proto::ErrorReply>(&d.message)) {
    throw ClientError(
        ClientError::Kind::kConnect,
        "server refused the connection: " + proto::to_string(e->code) + ": " + e->message);
  }
  const auto* welcome = std::get_if<proto::Welcome>(&d.message);
  if (welcome == nullptr)
    throw ClientError(ClientError::Kind::kProtocol, "server did not answer HELLO with WELCOME");
  co_return *welcome;
}

void Connection::start_loops() {
  connected_ = true;
  ++generation_;
  asio::co_spawn(io_, read_loop(shared_from_this(), generation_), asio::detached);
  asio::co_spawn(io_, write_loop(shared_from_this(), generation_), asio::detached);
}

std::uint32_t Connection::send(const proto::Message& request, std::uint16_t flags) {
  const std::uint32_t id = next_id_++;
  std::vector<std::uint8_t> frame = proto::encode_frame(id, request, flags);
  Pending& p = pending_[id];
  // Answered by several replies: a dataset stream, and a room's views (until LEAVE_ROOM).
  p.stream = std::holds_alternative<proto::GetDataset>(request) ||
             std::holds_alternative<proto::CreateRoom>(request) ||
             std::holds_alternative<proto::JoinRoom>(request);
  if (policy_.max_attempts > 0 && !std::holds_alternative<proto::Bye>(request)) p.request = frame;
  if (connected_) {
    // While reconnecting, requests wait in pending_ and are sent after the handshake.
    bytes_sent_ += frame.size();
    out_.push_back(std::move(frame));
    writer_wake_.cancel();
  }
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
    if (it->second.cut) {
      throw ClientError(ClientError::Kind::kInterrupted,
                        "the connection was lost during the stream of request " +
                            std::to_string(id) + " and re-established: the stream was cut");
    }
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
  socket().shutdown(tcp::socket::shutdown_both, ignored);
  reconnect_pause_.cancel();
  drop_socket();
  fail("connection closed");
}

void Connection::drop_socket() {
  connected_ = false;
  ++generation_;  // the loops of this socket stop
  error_code ignored;
  socket().close(ignored);
  out_.clear();
  writer_wake_.cancel();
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

void Connection::lost(const std::string& why, std::uint64_t generation) {
  if (generation != generation_ || !open_ || failed_) return;  // an old socket's news
  drop_socket();
  if (policy_.max_attempts <= 0) {
    fail(why);
    return;
  }
  asio::co_spawn(io_, reconnect(shared_from_this(), why), asio::detached);
}

asio::awaitable<void> Connection::reconnect(std::shared_ptr<Connection>, std::string why) {
  std::minstd_rand random(static_cast<std::uint32_t>(Clock::now().time_since_epoch().count()) ^
                          static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(this)));
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::string last;
  for (int attempt = 1; attempt <= policy_.max_attempts; ++attempt) {
    const double d = static_cast<double>(policy_.delay(attempt).count()) *
                     (1.0 - std::clamp(policy_.jitter, 0.0, 1.0) * unit(random));
    reconnect_pause_.expires_after(std::chrono::microseconds(static_cast<long long>(d * 1000)));
    error_code ec;
    co_await reconnect_pause_.async_wait(asio::redirect_error(use_awaitable, ec));
    if (!open_ || failed_) co_return;             // closed meanwhile
    current_ = (current_ + 1) % servers_.size();  // fail over to the next server
    try {
      co_await connect(servers_[current_], timeout_);
    } catch (const ClientError& e) {
      last = e.what();
      if (!open_ || failed_) co_return;
      continue;
    }
    if (!open_ || failed_) co_return;
    ++reconnects_;
    start_loops();
    // Every request without a reply goes again, in the order first sent; a stream that was
    // part-way through is cut, for its receiver to resume.
    std::vector<std::uint32_t> ids;
    for (auto& [id, p] : pending_) {
      if (p.done) continue;
      if (p.received == 0 && !p.request.empty()) {
        ids.push_back(id);
      } else if (p.stream || p.request.empty()) {
        p.cut = true;
        if (p.waiter != nullptr) p.waiter->cancel();
      }
    }
    std::sort(ids.begin(), ids.end());
    for (const std::uint32_t id : ids) {
      const std::vector<std::uint8_t>& frame = pending_[id].request;
      bytes_sent_ += frame.size();
      out_.push_back(frame);
      ++retried_;
    }
    writer_wake_.cancel();
    co_return;
  }
  fail("connection lost (" + why + "); " + std::to_string(policy_.max_attempts) +
       " reconnect attempts failed, the last: " + last);
}

asio::awaitable<void> Connection::read_loop(std::shared_ptr<Connection>, std::uint64_t generation) {
  // Replies may be large (raw frames): the reader grows to the largest one.
  proto::FrameReader reader(proto::kMaxPayloadBytes, 256 * 1024);
  const std::shared_ptr<TlsStream> tls = tls_;  // this socket's, alive while the loop runs
  error_code ec;
  while (generation == generation_) {
    // Hand out every complete frame that has arrived.
    proto::FrameHeader header;
    proto::HeaderStatus status;
    while ((status = reader.next(header)) == proto::HeaderStatus::kOk) {
      if (!take_reply(header, reader.payload(), generation)) co_return;
    }
    if (status != proto::HeaderStatus::kNeedMore) {
      fail("the server sent a malformed frame header");
      co_return;
    }
    const std::span<std::uint8_t> space = reader.space();
    const auto buffer = asio::buffer(space.data(), space.size());
    const std::size_t n =
        tls ? co_await tls->async_read_some(buffer, asio::redirect_error(use_awaitable, ec))
            : co_await socket_.async_read_some(buffer, asio::redirect_error(use_awaitable, ec));
    if (generation != generation_) co_return;
    if (ec) {
      lost(ec == asio::error::eof ? "the server closed the connection"
                                  : "connection lost: " + ec.message(),
           generation);
      co_return;
    }
    reader.filled(n);
  }
}

bool Connection::take_reply(const proto::FrameHeader& header, std::span<const std::uint8_t> payload,
                            std::uint64_t generation) {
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
  // A connection-level error (id 0, e.g. a timeout or BUSY) concerns every request: the server
  // closes the connection after it.
  if (header.request_id == 0) {
    const auto* e = std::get_if<proto::ErrorReply>(&r.message);
    lost(e != nullptr
             ? "server closed the connection: " + proto::to_string(e->code) + ": " + e->message
             : "server sent a reply without a request id",
         generation);
    return false;
  }
  const auto it = pending_.find(header.request_id);
  if (it == pending_.end()) return true;  // a forgotten request's late reply
  Pending& p = it->second;
  ++p.received;
  p.done = !p.stream || std::holds_alternative<proto::DatasetEnd>(r.message) ||
           std::holds_alternative<proto::ErrorReply>(r.message);
  p.replies.push_back(std::move(r));
  if (p.waiter != nullptr) p.waiter->cancel();
  return true;
}

asio::awaitable<void> Connection::write_loop(std::shared_ptr<Connection>,
                                             std::uint64_t generation) {
  const std::shared_ptr<TlsStream> tls = tls_;  // this socket's, alive while the loop runs
  std::vector<asio::const_buffer> buffers;
  error_code ec;
  while (generation == generation_) {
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
    if (tls) {
      co_await asio::async_write(*tls, buffers, asio::redirect_error(use_awaitable, ec));
    } else {
      co_await asio::async_write(socket_, buffers, asio::redirect_error(use_awaitable, ec));
    }
    if (generation != generation_) co_return;  // out_ now belongs to another socket
    if (ec) {
      lost("connection lost while sending: " + ec.message(), generation);
      co_return;
    }
    for (std::size_t i = 0; i < count; ++i) out_.pop_front();
  }
}

}  // namespace lf::client
