#include "client/http_tiles.h"

#include <algorithm>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/connect.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/redirect_error.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http/read.hpp>
#include <boost/beast/http/vector_body.hpp>
#include <charconv>
#include <deque>
#include <optional>
#include <random>
#include <unordered_map>

#include "convert/convert.h"

namespace lf::client {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace proto = protocol;
using asio::use_awaitable;
using asio::ip::tcp;
using boost::system::error_code;
using Clock = std::chrono::steady_clock;
using Ticket = TileSource::Ticket;

namespace {

constexpr std::uint64_t kMaxBodyBytes = 64u << 20;  // a whole raw image of a large dataset
constexpr std::size_t kMaxBatch = 64;               // requests per write
constexpr std::size_t kReadBytes = 64 * 1024;       // per read, when that much has arrived

using Response = http::response<http::vector_body<std::uint8_t>>;

// An answer's body as text for an error message: its first line or so.
std::string body_text(const std::vector<std::uint8_t>& body) {
  std::string text(body.begin(), body.begin() + static_cast<std::ptrdiff_t>(
                                                    std::min<std::size_t>(body.size(), 300)));
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r' || text.back() == ' '))
    text.pop_back();
  return text;
}

std::string describe(const error_code& ec) {
  if (ec == asio::error::eof || ec == http::error::end_of_stream ||
      ec == http::error::partial_message)
    return "the server closed the connection";
  if (ec == asio::error::operation_aborted) return "timed out";
  return ec.message();
}

// Closes `socket` if `timeout` passes while the guard lives.
class Deadline {
 public:
  Deadline(asio::io_context& io, tcp::socket& socket, std::chrono::milliseconds timeout)
      : timer_(io), state_(std::make_shared<State>()) {
    timer_.expires_after(timeout);
    timer_.async_wait([&socket, state = state_](error_code e) {
      // A handler already queued when the guard went finds it disarmed.
      if (e || state->disarmed) return;
      state->fired = true;
      error_code ignored;
      socket.close(ignored);
    });
  }
  ~Deadline() {
    state_->disarmed = true;
    timer_.cancel();
  }
  bool fired() const { return state_->fired; }

 private:
  struct State {
    bool fired = false, disarmed = false;
  };
  asio::steady_timer timer_;
  std::shared_ptr<State> state_;
};

// Connects `socket` to `server` within `timeout`; throws ClientError kConnect.
asio::awaitable<void> connect_socket(asio::io_context& io, tcp::socket& socket,
                                     const Endpoint& server, std::chrono::milliseconds timeout) {
  error_code ec;
  socket.close(ec);
  socket = tcp::socket(io);
  tcp::resolver resolver(io);
  const auto endpoints = co_await resolver.async_resolve(server.host, std::to_string(server.port),
                                                         asio::redirect_error(use_awaitable, ec));
  if (ec) {
    throw ClientError(ClientError::Kind::kConnect,
                      "cannot resolve " + server.host + ": " + ec.message());
  }
  const Deadline deadline(io, socket, timeout);
  co_await asio::async_connect(socket, endpoints, asio::redirect_error(use_awaitable, ec));
  if (ec) {
    throw ClientError(ClientError::Kind::kConnect,
                      "cannot connect to " + server.to_string() + ": " +
                          (deadline.fired() ? "timed out" : ec.message()));
  }
  socket.set_option(tcp::no_delay(true), ec);
}

// The version of `dataset` in GET /datasets's JSON ({"datasets": [{"name": N, "version": V},
// ...]}), and the names served; nullopt version when it is not among them.
struct Listing {
  std::optional<std::string> version;
  std::vector<std::string> names;
};
Listing find_version(std::string_view json, const std::string& dataset) {
  Listing out;
  // The JSON string starting at json[at] (a '"'), unescaped; `at` moves past it.
  const auto string_at = [&](std::size_t& at) {
    std::string s;
    for (++at; at < json.size() && json[at] != '"'; ++at) {
      if (json[at] == '\\' && at + 1 < json.size()) ++at;
      s += json[at];
    }
    ++at;
    return s;
  };
  // The string value after "key": in the object [begin, end), or nullopt.
  const auto value = [&](std::size_t begin, std::size_t end,
                         std::string_view key) -> std::optional<std::string> {
    const std::string quoted = "\"" + std::string(key) + "\"";
    std::size_t at = json.find(quoted, begin);
    if (at == std::string_view::npos || at >= end) return std::nullopt;
    at = json.find('"', at + quoted.size());
    if (at == std::string_view::npos || at >= end) return std::nullopt;
    return string_at(at);
  };
  for (std::size_t open = json.find('{', 1); open != std::string_view::npos;
       open = json.find('{', open + 1)) {
    const std::size_t close = std::min(json.find('}', open), json.size());
    const auto name = value(open, close, "name");
    if (!name) continue;
    out.names.push_back(*name);
    if (*name == dataset) out.version = value(open, close, "version");
    open = close;
    if (open == json.size()) break;
  }
  return out;
}

}  // namespace

namespace detail {

struct HttpLink;

// Everything a source and its connections' loops share.
struct HttpCore {
  struct Pending {
    TileId tile;
    std::optional<StoredPart> part;
    std::optional<ClientError> error;
    asio::steady_timer* waiter = nullptr;
  };

  HttpCore(asio::io_context& context, HttpTileOptions o, const SlabGeometry& g, const TileGrid& t,
           proto::ImageEncoding e)
      : io(context), options(std::move(o)), geometry(g), grid(t), encoding(e) {}

  asio::io_context& io;
  HttpTileOptions options;
  SlabGeometry geometry;
  TileGrid grid;
  proto::ImageEncoding encoding;
  std::string version;
  std::string authorization;  // the header line, or ""
  std::unordered_map<Ticket, Pending> pending;
  std::deque<std::pair<Ticket, std::string>> backlog;  // with their targets
  std::vector<std::shared_ptr<HttpLink>> links;
  Ticket next_ticket = 1;
  bool closed = false;
  int reconnects = 0;
  std::uint64_t retried = 0, bytes_sent = 0, bytes_received = 0;

  // Hands backlog requests to the connections with room, fewest in flight first.
  void dispatch();
  // Files an answer (or failure) under its ticket and wakes its receiver.
  void settle(Ticket ticket, std::optional<StoredPart> part, std::optional<ClientError> error);
  // The answer `response` (`wire_bytes` on the wire) to `ticket`, as a part or an error.
  void answer(Ticket ticket, Response response, std::uint64_t wire_bytes);
  void fail_all(const std::string& why);
  std::string tile_name(TileId tile) const {
    return "tile (camera " + std::to_string(tile.camera) + ", tile " + std::to_string(tile.tile) +
           ")";
  }
};

// One keep-alive connection: the requests given to it, in the order sent (answers come in that
// order); a write loop sending those not yet written, a read loop matching answers to them.
struct HttpLink : std::enable_shared_from_this<HttpLink> {
  HttpLink(std::shared_ptr<HttpCore> c, asio::io_context& io)
      : keep(std::move(c)), core(*keep), socket(io), wake(io), pause(io) {}

  struct Sent {
    Ticket ticket;
    std::string target;
  };
  // The core, kept while the loops hold this (HttpTileSource::close() drops the core's links).
  std::shared_ptr<HttpCore> keep;
  HttpCore& core;
  tcp::socket socket;
  asio::steady_timer wake, pause;
  beast::flat_buffer buffer;
  std::deque<Sent> in_flight;  // forgotten ones too: their answers still come, in order
  std::size_t handed = 0;      // the first of in_flight, given to a write
  std::size_t current = 0;     // the server, of options.servers
  std::uint64_t generation = 0;
  bool connected = false;     // carries requests now
  bool reconnecting = false;  // a reconnect is under way
  bool dead = false;          // the policy gave up on it

  const Endpoint& server() const { return core.options.servers[current]; }
  void assign(Ticket ticket, std::string target) {
    in_flight.push_back({ticket, std::move(target)});
    if (connected) {
      wake.cancel();
    } else if (!reconnecting && !dead) {
      // Lost while idle: connected again now that there is something to send.
      start_reconnect("the connection was lost while idle", true);
    }
  }
  void start_loops();
  void drop_socket() {
    connected = false;
    ++generation;
    error_code ignored;
    socket.close(ignored);
    wake.cancel();
  }
  // The socket of `gen` is gone: its requests go again after a reconnect, or fail.
  void lost(const std::string& why, std::uint64_t gen);
  void start_reconnect(const std::string& why, bool idle);
  // `attempts` tries by the policy; `at_once`: the first without a pause.
  asio::awaitable<void> reconnect(std::shared_ptr<HttpLink>, std::string why, int attempts,
                                  bool at_once);
  asio::awaitable<void> read_loop(std::shared_ptr<HttpLink>, std::uint64_t gen);
  asio::awaitable<void> write_loop(std::shared_ptr<HttpLink>, std::uint64_t gen);
  // Connects to the server `current` names: within the timeout, or throws ClientError kConnect.
  asio::awaitable<void> connect() {
    co_await connect_socket(core.io, socket, server(), core.options.timeout);
    buffer.clear();
    // Beast reads as much as the buffer has room for (at least 512 bytes, at most 64 KiB): room
    // for many pipelined answers per read.
    buffer.reserve(kReadBytes);
  }
  // Fails what it had and leaves it for good.
  void give_up(const std::string& why);
};

void HttpCore::dispatch() {
  while (!backlog.empty()) {
    HttpLink* best = nullptr;
    for (const auto& link : links) {
      if (link->dead || link->in_flight.size() >= static_cast<std::size_t>(options.pipeline))
        continue;
      if (best == nullptr || (link->connected && !best->connected) ||
          (link->connected == best->connected && link->in_flight.size() < best->in_flight.size()))
        best = link.get();
    }
    if (best == nullptr) break;
    auto [ticket, target] = std::move(backlog.front());
    backlog.pop_front();
    const auto it = pending.find(ticket);
    if (it == pending.end()) continue;  // forgotten while it waited
    best->assign(ticket, std::move(target));
  }
  if (!backlog.empty() &&
      std::all_of(links.begin(), links.end(), [](const auto& l) { return l->dead; })) {
    fail_all("every connection is lost");
  }
}

void HttpCore::settle(Ticket ticket, std::optional<StoredPart> part,
                      std::optional<ClientError> error) {
  const auto it = pending.find(ticket);
  if (it == pending.end()) return;  // forgotten: the answer is dropped
  if (part) it->second.part = std::move(part);
  if (error) it->second.error = std::move(error);
  if (it->second.waiter != nullptr) it->second.waiter->cancel();
}

void HttpCore::answer(Ticket ticket, Response response, std::uint64_t wire_bytes) {
  const auto it = pending.find(ticket);
  if (it == pending.end()) return;
  const TileId tile = it->second.tile;
  const auto refuse = [&](const std::string& why) {
    settle(ticket, std::nullopt,
           ClientError(ClientError::Kind::kProtocol, tile_name(tile) + ": " + why));
  };
  if (response.result() != http::status::ok) {
    refuse("HTTP " + std::to_string(response.result_int()) + ": " + body_text(response.body()));
    return;
  }
  // The ETag is "CCCCCCCC-VERSION": the CRC-32 of the bytes, in hexadecimal, and the version.
  const auto field = response.find(http::field::etag);
  if (field == response.end()) {
    refuse("the answer has no ETag");
    return;
  }
  const std::string_view etag(field->value().data(), field->value().size());
  std::uint32_t crc = 0;
  const bool shaped =
      etag.size() >= 12 && etag.front() == '"' && etag.back() == '"' && etag[9] == '-' &&
      std::from_chars(etag.data() + 1, etag.data() + 9, crc, 16).ptr == etag.data() + 9;
  if (!shaped) {
    refuse("unparseable ETag " + std::string(etag) + " (not \"CCCCCCCC-VERSION\")");
    return;
  }
  if (etag.substr(10, etag.size() - 11) != version) {
    refuse("the ETag " + std::string(etag) + " is not of version " + version);
    return;
  }
  const TileRect rect = grid.rect(tile.tile);
  const std::size_t raw_bytes = static_cast<std::size_t>(rect.width) * rect.height * 3;
  if (encoding == proto::ImageEncoding::kRaw && response.body().size() != raw_bytes) {
    refuse("a raw tile of " + std::to_string(rect.width) + "x" + std::to_string(rect.height) +
           " pixels has " + std::to_string(raw_bytes) + " bytes, not " +
           std::to_string(response.body().size()));
    return;
  }
  StoredPart part;
  part.tile = tile;
  part.image.camera_j = static_cast<std::uint16_t>(tile.camera % geometry.cameras_u);
  part.image.camera_k = static_cast<std::uint16_t>(tile.camera / geometry.cameras_u);
  part.image.rect = convert::wire_rect(rect);
  part.image.encoding = encoding;
  part.image.crc32 = crc;
  part.bytes = std::move(response.body());
  part.image.data = part.bytes;
  part.wire_bytes = wire_bytes;
  settle(ticket, std::move(part), std::nullopt);
}

void HttpCore::fail_all(const std::string& why) {
  for (auto& [ticket, p] : pending) {
    if (p.part || p.error) continue;
    p.error = ClientError(ClientError::Kind::kClosed, why);
    if (p.waiter != nullptr) p.waiter->cancel();
  }
  backlog.clear();
}

void HttpLink::start_loops() {
  connected = true;
  ++generation;
  asio::co_spawn(core.io, read_loop(shared_from_this(), generation), asio::detached);
  asio::co_spawn(core.io, write_loop(shared_from_this(), generation), asio::detached);
}

void HttpLink::lost(const std::string& why, std::uint64_t gen) {
  if (gen != generation || core.closed || dead) return;  // an old socket's news
  drop_socket();
  if (in_flight.empty()) return;  // reconnected when there is something to send
  start_reconnect(why, false);
}

void HttpLink::start_reconnect(const std::string& why, bool idle) {
  const int attempts =
      idle ? std::max(1, core.options.reconnect.max_attempts) : core.options.reconnect.max_attempts;
  if (attempts <= 0) {
    give_up("connection to " + server().to_string() + " lost: " + why);
    return;
  }
  reconnecting = true;
  asio::co_spawn(core.io, reconnect(shared_from_this(), why, attempts, idle), asio::detached);
}

void HttpLink::give_up(const std::string& why) {
  dead = true;
  reconnecting = false;
  for (const Sent& s : in_flight)
    core.settle(s.ticket, std::nullopt, ClientError(ClientError::Kind::kClosed, why));
  in_flight.clear();
  handed = 0;
  // What waits goes to the connections left, or fails when there are none.
  core.dispatch();
}

asio::awaitable<void> HttpLink::reconnect(std::shared_ptr<HttpLink>, std::string why, int attempts,
                                          bool at_once) {
  const ReconnectPolicy& policy = core.options.reconnect;
  std::minstd_rand random(static_cast<std::uint32_t>(Clock::now().time_since_epoch().count()) ^
                          static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(this)));
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::string last;
  for (int attempt = 1; attempt <= attempts; ++attempt) {
    const double d = at_once && attempt == 1
                         ? 0.0
                         : static_cast<double>(policy.delay(attempt).count()) *
                               (1.0 - std::clamp(policy.jitter, 0.0, 1.0) * unit(random));
    pause.expires_after(std::chrono::microseconds(static_cast<long long>(d * 1000)));
    error_code ec;
    co_await pause.async_wait(asio::redirect_error(use_awaitable, ec));
    if (core.closed) co_return;
    // Fail over to the next server; an idle connection the server ended tries the same first.
    if (!(at_once && attempt == 1)) current = (current + 1) % core.options.servers.size();
    try {
      co_await connect();
    } catch (const ClientError& e) {
      last = e.what();
      if (core.closed) co_return;
      continue;
    }
    if (core.closed) co_return;
    reconnecting = false;
    ++core.reconnects;
    // Every request without an answer goes again, in the order first sent.
    core.retried += in_flight.size();
    handed = 0;
    start_loops();
    co_return;
  }
  give_up("connection lost (" + why + "); " + std::to_string(attempts) +
          " reconnect attempts failed, the last: " + last);
}

asio::awaitable<void> HttpLink::read_loop(std::shared_ptr<HttpLink>, std::uint64_t gen) {
  error_code ec;
  while (gen == generation) {
    http::response_parser<http::vector_body<std::uint8_t>> parser;
    parser.body_limit(kMaxBodyBytes);
    const std::size_t n =
        co_await http::async_read(socket, buffer, parser, asio::redirect_error(use_awaitable, ec));
    if (gen != generation) co_return;
    if (ec) {
      lost(describe(ec), gen);
      co_return;
    }
    core.bytes_received += n;
    if (handed == 0) {
      lost("an answer came to no request", gen);
      co_return;
    }
    const Ticket ticket = in_flight.front().ticket;
    in_flight.pop_front();
    --handed;
    Response response = parser.release();
    const bool keep_alive = response.keep_alive();
    core.answer(ticket, std::move(response), n);
    if (!keep_alive) {
      // The server's orderly end of the connection (nginx's keepalive_requests, say), not a
      // fault: connected again at once even when the policy makes no attempts.
      drop_socket();
      if (!in_flight.empty()) start_reconnect("the server closed the connection", true);
      core.dispatch();
      co_return;
    }
    core.dispatch();  // room on this connection
  }
}

asio::awaitable<void> HttpLink::write_loop(std::shared_ptr<HttpLink>, std::uint64_t gen) {
  std::string batch;
  error_code ec;
  while (gen == generation) {
    if (handed == in_flight.size()) {
      wake.expires_at(Clock::time_point::max());
      co_await wake.async_wait(asio::redirect_error(use_awaitable, ec));
      continue;
    }
    // The requests not written yet, one write for up to kMaxBatch of them.
    const std::size_t first = handed;
    const std::size_t count = std::min(in_flight.size() - first, kMaxBatch);
    const std::string host = server().to_string();
    batch.clear();
    for (std::size_t i = first; i < first + count; ++i) {
      batch += "GET ";
      batch += in_flight[i].target;
      batch += " HTTP/1.1\r\nHost: ";
      batch += host;
      batch += "\r\n";
      batch += core.authorization;
      batch += "\r\n";
    }
    handed += count;  // answers to them may come before the write completes
    co_await asio::async_write(socket, asio::buffer(batch),
                               asio::redirect_error(use_awaitable, ec));
    if (gen != generation) co_return;  // in_flight now belongs to another socket
    if (ec) {
      lost("connection lost while sending: " + ec.message(), gen);
      co_return;
    }
    core.bytes_sent += batch.size();
  }
}

}  // namespace detail

// ---- HttpTileSource --------------------------------------------------------------------------

namespace {

// GET /datasets/ (the slash: nginx redirects /datasets to it) on `link`'s fresh connection, before
// its loops start: the version of the dataset.
asio::awaitable<std::string> ask_version(detail::HttpCore& core, detail::HttpLink& link) {
  const std::string where = link.server().to_string();
  const std::string request =
      "GET /datasets/ HTTP/1.1\r\nHost: " + where + "\r\n" + core.authorization + "\r\n";
  const Deadline deadline(core.io, link.socket, core.options.timeout);
  error_code ec;
  co_await asio::async_write(link.socket, asio::buffer(request),
                             asio::redirect_error(use_awaitable, ec));
  http::response_parser<http::vector_body<std::uint8_t>> parser;
  parser.body_limit(kMaxBodyBytes);
  if (!ec) {
    co_await http::async_read(link.socket, link.buffer, parser,
                              asio::redirect_error(use_awaitable, ec));
  }
  if (ec) {
    throw ClientError(
        ClientError::Kind::kConnect,
        "GET /datasets/ from " + where + ": " + (deadline.fired() ? "timed out" : describe(ec)));
  }
  const Response response = parser.release();
  if (response.result() != http::status::ok) {
    throw ClientError(ClientError::Kind::kConnect, "GET /datasets/ from " + where + ": HTTP " +
                                                       std::to_string(response.result_int()) +
                                                       ": " + body_text(response.body()));
  }
  const std::string_view json(reinterpret_cast<const char*>(response.body().data()),
                              response.body().size());
  const Listing listing = find_version(json, core.options.dataset);
  if (!listing.version) {
    std::string names;
    for (const std::string& n : listing.names) names += (names.empty() ? "" : ", ") + n;
    throw ClientError(ClientError::Kind::kConnect,
                      where + " serves no dataset named " + core.options.dataset + " (it serves " +
                          (names.empty() ? std::string("none") : names) + ")");
  }
  if (!response.keep_alive()) co_await link.connect();
  co_return *listing.version;
}

}  // namespace

asio::awaitable<std::unique_ptr<HttpTileSource>> HttpTileSource::open(
    asio::io_context& io, HttpTileOptions options, const SlabGeometry& geometry,
    const TileGrid& grid, proto::ImageEncoding stored_encoding) {
  if (options.servers.empty())
    throw ClientError(ClientError::Kind::kConnect, "no HTTP server to fetch tiles from");
  if (options.connections < 1 || options.pipeline < 1) {
    throw ClientError(ClientError::Kind::kConnect,
                      "HTTP tiles need at least one connection and one request in flight");
  }
  auto core =
      std::make_shared<detail::HttpCore>(io, std::move(options), geometry, grid, stored_encoding);
  const HttpTileOptions& o = core->options;
  if (!o.token.empty()) core->authorization = "Authorization: Bearer " + o.token + "\r\n";
  // The source owns the links from here; until then a failure drops them (they hold the core).
  struct Drop {
    detail::HttpCore* core;
    ~Drop() {
      if (core != nullptr) core->links.clear();
    }
  } drop{core.get()};
  // Every connection to the first server that takes it, trying each once in order.
  for (int c = 0; c < o.connections; ++c) {
    auto link = std::make_shared<detail::HttpLink>(core, io);
    std::string last;
    for (link->current = 0; link->current < o.servers.size(); ++link->current) {
      try {
        co_await link->connect();
        break;
      } catch (const ClientError& e) {
        if (o.servers.size() == 1) throw;
        last = e.what();
      }
    }
    if (link->current == o.servers.size()) {
      throw ClientError(ClientError::Kind::kConnect, "no HTTP server answered; the last: " + last);
    }
    core->links.push_back(std::move(link));
  }
  // (Not a conditional expression around co_await: GCC 12 miscompiles its temporaries.)
  if (o.version.empty()) {
    std::string version = co_await ask_version(*core, *core->links.front());
    core->version = std::move(version);
  } else {
    core->version = o.version;
  }
  for (const auto& link : core->links) link->start_loops();
  drop.core = nullptr;
  co_return std::unique_ptr<HttpTileSource>(new HttpTileSource(std::move(core)));
}

HttpTileSource::~HttpTileSource() {
  close();
}

void HttpTileSource::close() {
  if (core_->closed) return;
  core_->closed = true;
  for (const auto& link : core_->links) {
    link->pause.cancel();
    link->drop_socket();
  }
  core_->links.clear();  // their loops end and let go of the core
  core_->fail_all("the HTTP tile source was closed");
}

TileSource::Ticket HttpTileSource::request(TileId tile) {
  detail::HttpCore& core = *core_;
  const Ticket ticket = core.next_ticket++;
  auto& p = core.pending[ticket];
  p.tile = tile;
  if (core.closed) {
    p.error = ClientError(ClientError::Kind::kClosed, "the HTTP tile source was closed");
    return ticket;
  }
  core.backlog.emplace_back(
      ticket, convert::tile_url_path(core.options.dataset, core.geometry, core.grid, tile) +
                  "?v=" + core.version);
  core.dispatch();
  return ticket;
}

asio::awaitable<StoredPart> HttpTileSource::receive(Ticket ticket,
                                                    std::chrono::milliseconds timeout) {
  const auto core = core_;  // the source may go while this waits
  const auto deadline = Clock::now() + timeout;
  while (true) {
    auto it = core->pending.find(ticket);
    if (it == core->pending.end()) {
      throw ClientError(ClientError::Kind::kProtocol,
                        "no request " + std::to_string(ticket) + " is pending");
    }
    if (it->second.part || it->second.error) co_return take(ticket);
    if (Clock::now() >= deadline) {
      throw ClientError(ClientError::Kind::kTimeout, core->tile_name(it->second.tile) +
                                                         ": no answer within " +
                                                         std::to_string(timeout.count()) + " ms");
    }
    asio::steady_timer waiter(core->io);
    waiter.expires_at(deadline);
    it->second.waiter = &waiter;
    error_code ec;
    co_await waiter.async_wait(asio::redirect_error(use_awaitable, ec));
    it = core->pending.find(ticket);
    if (it != core->pending.end()) it->second.waiter = nullptr;
  }
}

bool HttpTileSource::arrived(Ticket ticket) const {
  const auto it = core_->pending.find(ticket);
  return it != core_->pending.end() && (it->second.part || it->second.error);
}

StoredPart HttpTileSource::take(Ticket ticket) {
  const auto it = core_->pending.find(ticket);
  if (it == core_->pending.end() || !(it->second.part || it->second.error)) {
    throw ClientError(ClientError::Kind::kProtocol,
                      "no answer to request " + std::to_string(ticket) + " has arrived");
  }
  if (it->second.error) {
    const ClientError error = *it->second.error;
    core_->pending.erase(it);
    throw error;
  }
  StoredPart part = std::move(*it->second.part);
  core_->pending.erase(it);
  return part;
}

void HttpTileSource::forget(Ticket ticket) {
  // Its answer, if it is on a connection, is read and dropped; in the backlog it is skipped.
  core_->pending.erase(ticket);
}

int HttpTileSource::reconnects() const {
  return core_->reconnects;
}
std::uint64_t HttpTileSource::retried_requests() const {
  return core_->retried;
}
const std::string& HttpTileSource::version() const {
  return core_->version;
}
std::uint64_t HttpTileSource::bytes_sent() const {
  return core_->bytes_sent;
}
std::uint64_t HttpTileSource::bytes_received() const {
  return core_->bytes_received;
}

}  // namespace lf::client
