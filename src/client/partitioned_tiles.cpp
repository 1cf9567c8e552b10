#include "client/partitioned_tiles.h"

#include <algorithm>

namespace lf::client {

namespace proto = protocol;

boost::asio::awaitable<std::unique_ptr<PartitionedTileSource>> PartitionedTileSource::open(
    Connection& connection, const std::string& dataset, const SlabGeometry& geometry,
    const TileGrid& grid) {
  const std::uint32_t id = connection.send(proto::GetHolders{dataset});
  Reply reply = co_await connection.receive(id, connection.timeout());
  connection.forget(id);
  if (const auto* e = std::get_if<proto::ErrorReply>(&reply.message)) {
    if (e->code == proto::ErrorCode::kUnknownType) co_return nullptr;  // no partitions there
    throw ClientError(ClientError::Kind::kProtocol,
                      "holders of " + dataset + ": server error: " + proto::to_string(e->code) +
                          ": " + e->message);
  }
  const auto* holders = std::get_if<proto::Holders>(&reply.message);
  if (holders == nullptr) {
    throw ClientError(ClientError::Kind::kProtocol,
                      std::string("holders of ") + dataset + ": unexpected " +
                          proto::name_of(proto::type_of(reply.message)));
  }
  // The answer must cover every camera, in order, once.
  const int cameras = geometry.camera_count();
  std::uint32_t next = 0;
  bool all_here = true;
  for (const proto::HolderPart& part : holders->parts) {
    if (part.first_camera != next || part.end_camera <= part.first_camera ||
        part.end_camera > static_cast<std::uint32_t>(cameras) ||
        (part.here == 0 && part.servers.empty())) {
      throw ClientError(ClientError::Kind::kProtocol,
                        "holders of " + dataset + ": the ranges do not cover cameras 0.." +
                            std::to_string(cameras) + " in order, each with a holder");
    }
    next = part.end_camera;
    all_here = all_here && part.here != 0;
  }
  if (next != static_cast<std::uint32_t>(cameras)) {
    throw ClientError(ClientError::Kind::kProtocol,
                      "holders of " + dataset + ": the ranges end at camera " +
                          std::to_string(next) + " of " + std::to_string(cameras));
  }
  if (all_here) co_return nullptr;

  std::unique_ptr<PartitionedTileSource> source(new PartitionedTileSource);
  for (const proto::HolderPart& part : holders->parts) {
    Range range;
    range.first = static_cast<int>(part.first_camera);
    range.end = static_cast<int>(part.end_camera);
    Connection* through = &connection;
    if (part.here == 0) {
      std::vector<Endpoint> servers;
      for (const std::string& server : part.servers) {
        try {
          const std::vector<Endpoint> parsed = parse_endpoints(server);
          servers.insert(servers.end(), parsed.begin(), parsed.end());
        } catch (const std::exception& e) {
          throw ClientError(ClientError::Kind::kProtocol,
                            "holders of " + dataset + ": " + e.what());
        }
      }
      range.own = std::make_shared<Connection>(connection.io());
      range.own->use_tls(connection.tls_context());
      try {
        co_await range.own->open(servers, connection.client_name(), connection.token(),
                                 connection.timeout(), connection.policy());
      } catch (const ClientError& e) {
        throw ClientError(ClientError::Kind::kConnect, "cameras " + std::to_string(range.first) +
                                                           ".." + std::to_string(range.end - 1) +
                                                           " of " + dataset + ": " + e.what());
      }
      through = range.own.get();
    }
    range.source = std::make_unique<ConnectionTileSource>(*through, dataset, geometry, grid);
    source->ranges_.push_back(std::move(range));
  }
  co_return source;
}

PartitionedTileSource::~PartitionedTileSource() {
  close();
}

void PartitionedTileSource::close() {
  for (Range& range : ranges_) {
    if (range.own) range.own->close();
  }
}

std::size_t PartitionedTileSource::range_of(int camera) const {
  const auto it = std::upper_bound(ranges_.begin(), ranges_.end(), camera,
                                   [](int c, const Range& r) { return c < r.end; });
  return static_cast<std::size_t>(it - ranges_.begin());  // open() made the ranges cover all
}

TileSource::Ticket PartitionedTileSource::request(TileId tile) {
  const std::size_t range = range_of(tile.camera);
  return ticket_of(range, ranges_[range].source->request(tile));
}

TileSource::Ticket PartitionedTileSource::request_depth(TileId tile) {
  const std::size_t range = range_of(tile.camera);
  return ticket_of(range, ranges_[range].source->request_depth(tile));
}

boost::asio::awaitable<StoredPart> PartitionedTileSource::receive(
    Ticket ticket, std::chrono::milliseconds timeout) {
  co_return co_await ranges_[ticket >> 32].source->receive(ticket & 0xffffffffu, timeout);
}

bool PartitionedTileSource::arrived(Ticket ticket) const {
  return ranges_[ticket >> 32].source->arrived(ticket & 0xffffffffu);
}

StoredPart PartitionedTileSource::take(Ticket ticket) {
  return ranges_[ticket >> 32].source->take(ticket & 0xffffffffu);
}

void PartitionedTileSource::forget(Ticket ticket) {
  ranges_[ticket >> 32].source->forget(ticket & 0xffffffffu);
}

int PartitionedTileSource::reconnects() const {
  int n = 0;
  for (const Range& range : ranges_) n += range.own ? range.own->reconnects() : 0;
  return n;
}

std::uint64_t PartitionedTileSource::retried_requests() const {
  std::uint64_t n = 0;
  for (const Range& range : ranges_) n += range.own ? range.own->retried_requests() : 0;
  return n;
}

}  // namespace lf::client
