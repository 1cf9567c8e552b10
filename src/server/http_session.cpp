#include "server/http_session.h"

#include <spdlog/spdlog.h>

#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/redirect_error.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core/buffers_range.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http/error.hpp>
#include <boost/beast/http/parser.hpp>
#include <boost/beast/http/read.hpp>
#include <boost/beast/http/serializer.hpp>
#include <boost/beast/http/write.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket/rfc6455.hpp>

#include "server/http_routes.h"
#include "server/metrics.h"
#include "server/tcp_session.h"
#include "server/websocket_session.h"

namespace lf::server {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using asio::use_awaitable;
using boost::system::error_code;

namespace {

template <class Stream>
constexpr bool kTls = !std::is_same_v<Stream, beast::tcp_stream>;

}  // namespace

template <class Stream>
BasicHttpSession<Stream>::BasicHttpSession(Loop& loop, Shared& shared, Stream stream)
    : loop_(loop),
      shared_(shared),
      stream_(std::move(stream)),
      peer_(peer_name(beast::get_lowest_layer(stream_).socket())) {
  loop_.http_sessions().insert(this);
  // Without it, a response written while the previous one is unacknowledged waits for the
  // client's delayed ACK (tens of milliseconds): every pipelined batch that takes two reads.
  error_code ignored;
  beast::get_lowest_layer(stream_).socket().set_option(asio::ip::tcp::no_delay(true), ignored);
}

template <class Stream>
BasicHttpSession<Stream>::~BasicHttpSession() {
  loop_.http_sessions().erase(this);
  if (!handed_over_) shared_.open_connections.fetch_sub(1, std::memory_order_relaxed);
}

template <class Stream>
void BasicHttpSession<Stream>::start() {
  asio::co_spawn(loop_.io(), run(this->shared_from_this()), asio::detached);
}

template <class Stream>
void BasicHttpSession<Stream>::close() {
  error_code ignored;
  beast::get_lowest_layer(stream_).socket().shutdown(asio::ip::tcp::socket::shutdown_receive,
                                                     ignored);
}

namespace {

// Pipelined responses are gathered up to these bounds before they are written.
constexpr std::size_t kMaxGatheredResponses = 64;
constexpr std::size_t kMaxGatheredBytes = 4u << 20;

// Parses a request already in `buffer`, without reading: true when `parser` holds a whole one
// (or `ec` the error that ended it), false when the buffer holds no whole request yet (what it
// holds stays there for the next read).
bool parse_buffered(http::request_parser<http::string_body>& parser, beast::flat_buffer& buffer,
                    error_code& ec) {
  while (buffer.size() > 0 && !parser.is_done()) {
    const std::size_t used = parser.put(buffer.data(), ec);
    buffer.consume(used);
    if (ec == http::error::need_more) {
      ec = {};
      return false;
    }
    if (ec) return true;
    if (used == 0) return false;
  }
  return parser.is_done();
}

// `response` serialized onto the end of `out`.
void append_serialized(HttpResponse& response, std::string& out) {
  http::response_serializer<http::string_body> serializer(response);
  error_code ec;
  while (!ec && !serializer.is_done()) {
    serializer.next(ec, [&](error_code&, const auto& buffers) {
      std::size_t bytes = 0;
      for (const auto piece : beast::buffers_range_ref(buffers)) {
        out.append(static_cast<const char*>(piece.data()), piece.size());
        bytes += piece.size();
      }
      serializer.consume(bytes);
    });
  }
}

}  // namespace

template <class Stream>
asio::awaitable<void> BasicHttpSession<Stream>::run(std::shared_ptr<BasicHttpSession>) {
  const ServerConfig& config = shared_.config;
  auto& tcp = beast::get_lowest_layer(stream_);
  if constexpr (kTls<Stream>) {
    error_code handshake;
    tcp.expires_after(seconds(config.read_timeout_s));
    co_await stream_.async_handshake(asio::ssl::stream_base::server,
                                     asio::redirect_error(use_awaitable, handshake));
    if (handshake) {
      spdlog::info("{}: HTTP TLS handshake failed: {}", peer_, handshake.message());
      tcp.close();
      co_return;
    }
  }
  beast::flat_buffer buffer;
  // Responses not yet written: the answers to requests that arrived pipelined in one read go
  // out in one write, not one each.
  std::string gathered;
  std::size_t gathered_count = 0;
  error_code ec;
  const auto write_gathered = [&]() -> asio::awaitable<bool> {
    if (gathered.empty()) co_return true;
    tcp.expires_after(seconds(config.write_timeout_s));
    co_await asio::async_write(stream_, asio::buffer(gathered),
                               asio::redirect_error(use_awaitable, ec));
    gathered.clear();
    gathered_count = 0;
    co_return !ec;
  };
  while (true) {
    // A whole request, head and body, within the read timeout and the size limit: from what
    // the last read brought when it holds one, else after writing what is gathered.
    http::request_parser<http::string_body> parser;
    parser.header_limit(static_cast<std::uint32_t>(config.max_http_request_bytes));
    parser.body_limit(config.max_http_request_bytes);
    ec = {};
    if (!parse_buffered(parser, buffer, ec)) {
      if (!co_await write_gathered()) break;
      tcp.expires_after(seconds(config.read_timeout_s));
      co_await http::async_read(stream_, buffer, parser, asio::redirect_error(use_awaitable, ec));
    }
    if (ec == http::error::end_of_stream || ec == asio::error::eof) break;
    HttpRequest request = parser.release();
    HttpResponse response;
    if (ec == http::error::body_limit || ec == http::error::header_limit) {
      // The rest of an oversized request is not read: answer, then close.
      request.keep_alive(false);
      response = error_response(
          ec == http::error::body_limit ? http::status::payload_too_large
                                        : http::status::request_header_fields_too_large,
          "requests are limited to " + std::to_string(config.max_http_request_bytes) + " bytes",
          request, config.server_name);
    } else if (ec) {
      if (ec == beast::error::timeout || ec == asio::error::operation_aborted) break;
      request.keep_alive(false);
      response = error_response(http::status::bad_request, "malformed request: " + ec.message(),
                                request, config.server_name);
    } else if (beast::websocket::is_upgrade(request) &&
               request.target().substr(0, request.target().find('?')) == kWebSocketPath) {
      if (const std::string refusal = origin_refusal(request, config.allowed_origins, kTls<Stream>);
          !refusal.empty()) {
        spdlog::info("{}: WebSocket refused: {}", peer_, refusal);
        request.keep_alive(false);
        response = error_response(http::status::forbidden, refusal, request, config.server_name);
      } else {
        // The connection becomes a protocol connection; its count goes with it.
        if (!co_await write_gathered()) break;
        handed_over_ = true;
        tcp.expires_never();
        std::make_shared<BasicWebSocketSession<Stream>>(loop_, shared_, std::move(stream_), peer_)
            ->start(std::move(request));
        co_return;
      }
    } else {
      const std::shared_ptr<const AccessGate> gate = shared_.gate();
      const HttpSite site{shared_.web, shared_.catalog, config.server_name, *gate,
                          [this] { return prometheus_metrics(shared_); }};
      response = route(request, site);
    }
    loop_.stats().add(loop_.stats().http_requests);
    loop_.stats().add(loop_.stats().http_bytes_out, response.body().size());
    if (shared_.access_log) {
      shared_.access_log->info("{} http {} {} {}", peer_, std::string(request.method_string()),
                               std::string(request.target()), response.result_int());
    }
    const bool keep_alive = response.keep_alive();
    append_serialized(response, gathered);
    ++gathered_count;
    if (!keep_alive || buffer.size() == 0 || gathered_count == kMaxGatheredResponses ||
        gathered.size() >= kMaxGatheredBytes) {
      if (!co_await write_gathered() || !keep_alive) break;
    }
  }
  error_code ignored;
  tcp.socket().shutdown(asio::ip::tcp::socket::shutdown_send, ignored);
  tcp.close();
}

template class BasicHttpSession<beast::tcp_stream>;
template class BasicHttpSession<beast::ssl_stream<beast::tcp_stream>>;

}  // namespace lf::server
