// Conversions between the wire protocol's messages and the renderer's and datasets' types: the
// one place where a RENDER becomes a Viewer, a dataset becomes METADATA, a METADATA becomes a
// geometry, and tiles, rectangles and encodings cross between the two vocabularies. Used by the
// server's handlers and the client's models alike.
#pragma once

#include <string>
#include <string_view>

#include "protocol/messages.h"
#include "render/footprint.h"
#include "render/geometry.h"
#include "render/scheme.h"
#include "render/tiles.h"

namespace lf {
class Dataset;
enum class Encoding;
enum class ChromaSubsampling;
}  // namespace lf

namespace lf::convert {

// ---- Frames and viewpoints ----------------------------------------------------------------

// How a remote frame is sent back.
struct FrameFormat {
  protocol::ImageEncoding encoding = protocol::ImageEncoding::kRaw;
  int jpeg_quality = 90;  // 1..100, when JPEG
  protocol::Subsampling subsampling = protocol::Subsampling::k420;
};

// The RENDER request for one frame of `viewer`.
protocol::Render render_request(const std::string& dataset, const Viewer& viewer, Scheme scheme,
                                const FrameFormat& format);
// The viewer a RENDER asks for (not validated: the caller checks it against the geometry).
Viewer viewer_of(const protocol::Render& request);
Scheme scheme_of(const protocol::Render& request);
// A room's view seen at a frame size (not validated either), and the room view of a viewer.
Viewer viewer_of(const protocol::RoomView& view, int width, int height);
protocol::RoomView room_view_of(const Viewer& viewer);

// ---- Datasets -----------------------------------------------------------------------------

// What METADATA and DATASET_LIST say of a served dataset.
protocol::Metadata metadata_of(const std::string& name, const Dataset& dataset);
protocol::DatasetSummary summary_of(const std::string& name, const Dataset& dataset);

// The geometry METADATA describes (not validated), and its tiles as stored: one tile covering
// each image when untiled.
SlabGeometry geometry_of(const protocol::Metadata& metadata);
TileGrid tile_grid_of(const protocol::Metadata& metadata);

// ---- Images, tiles and encodings ----------------------------------------------------------

protocol::PixelRect wire_rect(const TileRect& rect);
TileRect tile_rect(const protocol::PixelRect& rect);

// GET_IMAGE of one stored tile, as stored.
protocol::GetImage tile_request(const std::string& dataset, const SlabGeometry& geometry,
                                const TileGrid& grid, TileId tile);
// The path of one stored tile on lfserver's HTTP listener (docs/operations.md):
// /datasets/NAME/cameras/J/K/tiles/R/C, the name percent-encoded where it needs to be.
std::string tile_url_path(std::string_view dataset, int camera_j, int camera_k, int tile_row,
                          int tile_column);
std::string tile_url_path(std::string_view dataset, const SlabGeometry& geometry,
                          const TileGrid& grid, TileId tile);
// The camera index an IMAGE belongs to.
int camera_of(const SlabGeometry& geometry, const protocol::ImageData& image);

protocol::ImageEncoding wire_encoding(Encoding encoding);
protocol::Subsampling wire_subsampling(ChromaSubsampling subsampling);
ChromaSubsampling chroma_subsampling(protocol::Subsampling subsampling);

}  // namespace lf::convert
