// Stored parts over HTTP: the tiles lfserver's HTTP listener serves at stable URLs
// (/datasets/NAME/cameras/J/K/tiles/R/C?v=VERSION, docs/operations.md), fetched directly or
// through any cache in front of it (configs/nginx-tile-cache.conf). Keep-alive HTTP/1.1
// connections with pipelined GETs, answers matched in order per connection; a lost connection is
// re-established by a ReconnectPolicy (the next server of the list) and its unanswered GETs sent
// again, as client::Connection does for the protocol. The dataset's metadata still comes over the
// protocol: this is a TileSource only. Runs on one io_context thread; many sources may share it.
#pragma once

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <boost/asio/awaitable.hpp>
#include <boost/asio/io_context.hpp>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "client/connection.h"
#include "client/tile_source.h"
#include "protocol/messages.h"
#include "render/geometry.h"
#include "render/tiles.h"

namespace lf::client {

struct HttpTileOptions {
  // HTTP listeners (lfserver --http-port) or caches in front of them; tried in order, failed over
  // on loss.
  std::vector<Endpoint> servers;
  std::string dataset;
  std::string version;        // "": asked once at open from GET /datasets/
  std::string token;          // sent as Authorization: Bearer when non-empty
  int connections = 1;        // keep-alive HTTP/1.1 connections
  int pipeline = 16;          // requests in flight per connection (HTTP/1.1 pipelining)
  ReconnectPolicy reconnect;  // on a lost connection; max_attempts 0: its requests fail (kClosed)
  std::chrono::milliseconds timeout{10000};  // of each connect, and of the version's request
};

namespace detail {
struct HttpCore;
}

class HttpTileSource final : public TileSource {
 public:
  // Connects every connection (and asks the version when not given); throws ClientError kConnect
  // naming the server and why (a refused token or an unknown dataset among the reasons).
  static boost::asio::awaitable<std::unique_ptr<HttpTileSource>> open(
      boost::asio::io_context& io, HttpTileOptions options, const SlabGeometry& geometry,
      const TileGrid& grid, protocol::ImageEncoding stored_encoding);
  ~HttpTileSource() override;
  HttpTileSource(const HttpTileSource&) = delete;
  HttpTileSource& operator=(const HttpTileSource&) = delete;

  // A non-200 answer, an answer without a parseable ETag (or of another version) and a raw tile
  // of the wrong size are kProtocol errors naming the tile, the status and the body's text.
  Ticket request(TileId tile) override;
  boost::asio::awaitable<StoredPart> receive(Ticket ticket,
                                             std::chrono::milliseconds timeout) override;
  bool arrived(Ticket ticket) const override;
  StoredPart take(Ticket ticket) override;
  void forget(Ticket ticket) override;
  int reconnects() const override;
  std::uint64_t retried_requests() const override;

  // The dataset version in every URL (given, or the server's at open).
  const std::string& version() const;
  // Requests written and answers read, over every connection.
  std::uint64_t bytes_sent() const;
  std::uint64_t bytes_received() const;
  void close() override;

 private:
  explicit HttpTileSource(std::shared_ptr<detail::HttpCore> core) : core_(std::move(core)) {}
  std::shared_ptr<detail::HttpCore> core_;  // shared with the connections' loops
};

}  // namespace lf::client
