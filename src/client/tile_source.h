// Where on-demand and local clients get stored parts (tiles, or the whole images of an untiled
// dataset) from, behind one interface: the protocol connection the client opened (GET_IMAGE,
// below), lfserver's HTTP listener or any cache in front of it (http_tiles.h), or the holders of
// a partitioned dataset (partitioned_tiles.h). Requests are pipelined and each is answered once;
// every answer is checked by the model against the CRC-32 that came with it.
#pragma once

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <boost/asio/awaitable.hpp>
#include <chrono>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "client/connection.h"
#include "protocol/messages.h"
#include "render/footprint.h"

namespace lf::client {

// One received stored part. `image.data` points into `bytes` (moving a vector keeps its buffer,
// so the span stays valid when the StoredPart moves).
struct StoredPart {
  TileId tile;
  protocol::ImageData image;
  std::vector<std::uint8_t> bytes;
  std::uint64_t wire_bytes = 0;  // received for it, headers included
};

class TileSource {
 public:
  using Ticket = std::uint64_t;
  virtual ~TileSource() = default;

  // Asks for one stored part; its answer is kept until receive() or take() takes it.
  virtual Ticket request(TileId tile) = 0;
  // The same for a tile of the camera's depth map (GET_IMAGE's depth layer), answered as stored
  // (ImageEncoding::kDepthDeflate). Throws ClientError (kProtocol) from a source that serves
  // images only.
  virtual Ticket request_depth(TileId tile);
  // The part asked for by `ticket`. Throws ClientError: kProtocol when the server refused it
  // (its reason in the text) or answered something else, kTimeout, kClosed when the source is
  // lost for good.
  virtual boost::asio::awaitable<StoredPart> receive(Ticket ticket,
                                                     std::chrono::milliseconds timeout) = 0;
  // Whether the answer to `ticket` is here, so that take() returns at once.
  virtual bool arrived(Ticket ticket) const = 0;
  // The answer when arrived(ticket); throws as receive() does.
  virtual StoredPart take(Ticket ticket) = 0;
  // Drops a request: its answer is discarded when it comes.
  virtual void forget(Ticket ticket) = 0;
  // Connections of its own (not the protocol connection it was given) lost and re-established,
  // and requests sent again after them.
  virtual int reconnects() const = 0;
  virtual std::uint64_t retried_requests() const = 0;
  // Closes the connections of its own; requests after it fail.
  virtual void close() {}
};

// Stored parts by GET_IMAGE over an open protocol connection (docs/protocol.md), which it does
// not own.
class ConnectionTileSource final : public TileSource {
 public:
  ConnectionTileSource(Connection& connection, std::string dataset, const SlabGeometry& geometry,
                       const TileGrid& grid)
      : connection_(connection), dataset_(std::move(dataset)), geometry_(geometry), grid_(grid) {}

  Ticket request(TileId tile) override;
  Ticket request_depth(TileId tile) override;
  boost::asio::awaitable<StoredPart> receive(Ticket ticket,
                                             std::chrono::milliseconds timeout) override;
  bool arrived(Ticket ticket) const override;
  StoredPart take(Ticket ticket) override;
  void forget(Ticket ticket) override;
  int reconnects() const override { return 0; }  // the connection's are its owner's
  std::uint64_t retried_requests() const override { return 0; }

 private:
  StoredPart part_of(Ticket ticket, Reply reply);

  Connection& connection_;
  std::string dataset_;
  SlabGeometry geometry_;
  TileGrid grid_;
  std::unordered_map<Ticket, TileId> tiles_;  // by request id
};

}  // namespace lf::client
