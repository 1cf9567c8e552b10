#include "convert/convert.h"

#include <cctype>

#include "codec/jpeg.h"

namespace lf::convert {

namespace proto = protocol;

proto::Render render_request(const std::string& dataset, const Viewer& viewer, Scheme scheme,
                             const FrameFormat& format) {
  return {
      .dataset = dataset,
      .eye = viewer.eye,
      .look_at = viewer.look_at,
      .up = viewer.up,
      .fov_y_degrees = viewer.fov_y_degrees,
      .width = static_cast<std::uint16_t>(viewer.width),
      .height = static_cast<std::uint16_t>(viewer.height),
      .scheme = static_cast<std::uint8_t>(scheme),
      .encoding = format.encoding,
      .jpeg_quality = static_cast<std::uint8_t>(format.jpeg_quality),
      .subsampling = format.subsampling,
      .focal_disparity = viewer.focal_disparity,
  };
}

Viewer viewer_of(const proto::Render& request) {
  Viewer viewer;
  viewer.eye = request.eye;
  viewer.look_at = request.look_at;
  viewer.up = request.up;
  viewer.fov_y_degrees = request.fov_y_degrees;
  viewer.width = request.width;
  viewer.height = request.height;
  viewer.focal_disparity = request.focal_disparity;
  return viewer;
}

Viewer viewer_of(const proto::RoomView& view, int width, int height) {
  Viewer viewer;
  viewer.eye = view.eye;
  viewer.look_at = view.look_at;
  viewer.up = view.up;
  viewer.fov_y_degrees = view.fov_y_degrees;
  viewer.width = width;
  viewer.height = height;
  viewer.focal_disparity = view.focal_disparity;
  return viewer;
}

proto::RoomView room_view_of(const Viewer& viewer) {
  return {.eye = viewer.eye,
          .look_at = viewer.look_at,
          .up = viewer.up,
          .fov_y_degrees = viewer.fov_y_degrees,
          .focal_disparity = viewer.focal_disparity};
}

Scheme scheme_of(const proto::Render& request) {
  return static_cast<Scheme>(request.scheme);
}

SlabGeometry geometry_of(const proto::Metadata& m) {
  SlabGeometry g;
  g.cameras_u = m.cameras_u;
  g.cameras_v = m.cameras_v;
  g.camera_spacing_u = m.camera_spacing_u;
  g.camera_spacing_v = m.camera_spacing_v;
  g.focal_distance = m.focal_distance;
  g.image_width = m.image_width;
  g.image_height = m.image_height;
  g.pixel_pitch_s = m.pixel_pitch_s;
  g.pixel_pitch_t = m.pixel_pitch_t;
  return g;
}

TileGrid tile_grid_of(const proto::Metadata& m) {
  const int whole = std::max(m.image_width, m.image_height);
  return TileGrid(m.image_width, m.image_height, m.tile_size > 0 ? m.tile_size : whole);
}

proto::PixelRect wire_rect(const TileRect& r) {
  return {static_cast<std::uint16_t>(r.x), static_cast<std::uint16_t>(r.y),
          static_cast<std::uint16_t>(r.width), static_cast<std::uint16_t>(r.height)};
}

TileRect tile_rect(const proto::PixelRect& r) {
  return {r.x, r.y, r.width, r.height};
}

proto::GetImage tile_request(const std::string& dataset, const SlabGeometry& geometry,
                             const TileGrid& grid, TileId tile) {
  return {
      .dataset = dataset,
      .camera_j = static_cast<std::uint16_t>(tile.camera % geometry.cameras_u),
      .camera_k = static_cast<std::uint16_t>(tile.camera / geometry.cameras_u),
      .rect = wire_rect(grid.rect(tile.tile)),
      .encoding = proto::WantedEncoding::kStored,
  };
}

std::string tile_url_path(std::string_view dataset, int camera_j, int camera_k, int tile_row,
                          int tile_column) {
  std::string path = "/datasets/";
  static constexpr char kHex[] = "0123456789ABCDEF";
  for (const char ch : dataset) {
    const auto u = static_cast<unsigned char>(ch);
    if (std::isalnum(u) || ch == '-' || ch == '_' || ch == '.' || ch == '~') {
      path += ch;
    } else {
      path += '%';
      path += kHex[u >> 4];
      path += kHex[u & 15];
    }
  }
  return path + "/cameras/" + std::to_string(camera_j) + "/" + std::to_string(camera_k) +
         "/tiles/" + std::to_string(tile_row) + "/" + std::to_string(tile_column);
}

std::string tile_url_path(std::string_view dataset, const SlabGeometry& geometry,
                          const TileGrid& grid, TileId tile) {
  return tile_url_path(dataset, tile.camera % geometry.cameras_u, tile.camera / geometry.cameras_u,
                       tile.tile / grid.tiles_x(), tile.tile % grid.tiles_x());
}

int camera_of(const SlabGeometry& geometry, const proto::ImageData& image) {
  return geometry.camera_index(image.camera_j, image.camera_k);
}

proto::Subsampling wire_subsampling(ChromaSubsampling s) {
  return s == ChromaSubsampling::k444 ? proto::Subsampling::k444 : proto::Subsampling::k420;
}

ChromaSubsampling chroma_subsampling(proto::Subsampling s) {
  return s == proto::Subsampling::k444 ? ChromaSubsampling::k444 : ChromaSubsampling::k420;
}

}  // namespace lf::convert
