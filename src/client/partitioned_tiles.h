// The stored parts of a partitioned dataset (docs/operations.md, "Partitioning a dataset over
// servers"): its cameras are split in ranges over servers, and each server's HOLDERS reply says
// which range it holds and which servers hold the others. A request goes to a holder of its
// camera: over the model's own connection for the range that server holds, over one connection
// per other range (to the first of its holders that answers, failing over among them).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "client/tile_source.h"

namespace lf::client {

class PartitionedTileSource final : public TileSource {
 public:
  // Asks `connection`'s server who holds the cameras of `dataset` and connects to the holders of
  // the ranges it does not hold itself. Null when that server holds every camera (or predates
  // partitions and answers UNKNOWN_TYPE): the caller then uses the connection alone. Throws
  // ClientError when a range's holders cannot be reached or the answer does not cover the
  // cameras.
  static boost::asio::awaitable<std::unique_ptr<PartitionedTileSource>> open(
      Connection& connection, const std::string& dataset, const SlabGeometry& geometry,
      const TileGrid& grid);
  ~PartitionedTileSource() override;

  Ticket request(TileId tile) override;
  Ticket request_depth(TileId tile) override;
  boost::asio::awaitable<StoredPart> receive(Ticket ticket,
                                             std::chrono::milliseconds timeout) override;
  bool arrived(Ticket ticket) const override;
  StoredPart take(Ticket ticket) override;
  void forget(Ticket ticket) override;
  int reconnects() const override;
  std::uint64_t retried_requests() const override;
  void close() override;

  // The camera ranges [first, end) in order, and the server each is fetched from now.
  struct Range {
    int first = 0, end = 0;
    std::shared_ptr<Connection> own;  // null: the model's connection
    std::unique_ptr<ConnectionTileSource> source;
  };
  const std::vector<Range>& ranges() const { return ranges_; }

 private:
  PartitionedTileSource() = default;
  std::size_t range_of(int camera) const;
  // A ticket is its range's index in the high 32 bits and that range's ticket below.
  static Ticket ticket_of(std::size_t range, Ticket inner) { return (Ticket{range} << 32) | inner; }

  std::vector<Range> ranges_;
};

}  // namespace lf::client
