#include "client/tile_source.h"

#include "convert/convert.h"

namespace lf::client {

namespace proto = protocol;

TileSource::Ticket TileSource::request_depth(TileId) {
  throw ClientError(ClientError::Kind::kProtocol,
                    "this tile source serves images only, not depth maps (fetch them over the "
                    "protocol connection)");
}

TileSource::Ticket ConnectionTileSource::request_depth(TileId tile) {
  proto::GetImage request = convert::tile_request(dataset_, geometry_, grid_, tile);
  request.layer = proto::ImageLayer::kDepth;
  const std::uint32_t id = connection_.send(request);
  tiles_[id] = tile;
  return id;
}

TileSource::Ticket ConnectionTileSource::request(TileId tile) {
  const std::uint32_t id =
      connection_.send(convert::tile_request(dataset_, geometry_, grid_, tile));
  tiles_[id] = tile;
  return id;
}

boost::asio::awaitable<StoredPart> ConnectionTileSource::receive(
    Ticket ticket, std::chrono::milliseconds timeout) {
  Reply reply = co_await connection_.receive(static_cast<std::uint32_t>(ticket), timeout);
  co_return part_of(ticket, std::move(reply));
}

bool ConnectionTileSource::arrived(Ticket ticket) const {
  return connection_.has_reply(static_cast<std::uint32_t>(ticket));
}

StoredPart ConnectionTileSource::take(Ticket ticket) {
  return part_of(ticket, connection_.take(static_cast<std::uint32_t>(ticket)));
}

void ConnectionTileSource::forget(Ticket ticket) {
  connection_.forget(static_cast<std::uint32_t>(ticket));
  tiles_.erase(ticket);
}

StoredPart ConnectionTileSource::part_of(Ticket ticket, Reply reply) {
  const auto it = tiles_.find(ticket);
  const TileId tile = it == tiles_.end() ? TileId{} : it->second;
  forget(ticket);
  if (const auto* e = std::get_if<proto::ErrorReply>(&reply.message)) {
    throw ClientError(
        ClientError::Kind::kProtocol,
        "image fetch: server error: " + proto::to_string(e->code) + ": " + e->message);
  }
  const auto* image = std::get_if<proto::ImageData>(&reply.message);
  if (image == nullptr) {
    throw ClientError(
        ClientError::Kind::kProtocol,
        std::string("image fetch: unexpected ") + proto::name_of(proto::type_of(reply.message)));
  }
  StoredPart part;
  part.tile = tile;
  part.image = *image;
  part.wire_bytes = reply.wire_bytes();
  part.bytes = std::move(reply.payload);  // image.data points into it and moves along
  return part;
}

}  // namespace lf::client
