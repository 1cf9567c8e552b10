// The conversions that read a served Dataset: apart from convert.cpp so that a client, which
// never holds one, links none of the dataset reader.
#include "convert/convert.h"
#include "dataset/dataset.h"

namespace lf::convert {

namespace proto = protocol;

proto::ImageEncoding wire_encoding(Encoding e) {
  return e == Encoding::kRaw ? proto::ImageEncoding::kRaw : proto::ImageEncoding::kJpeg;
}

proto::Metadata metadata_of(const std::string& name, const Dataset& d) {
  const SlabGeometry& g = d.geometry();
  const DatasetSpec& s = d.spec();
  std::uint64_t stored = 0;
  for (int c = 0; c < g.camera_count(); ++c) stored += d.image_stored_bytes(c);
  return {
      .dataset = name,
      .cameras_u = static_cast<std::uint16_t>(g.cameras_u),
      .cameras_v = static_cast<std::uint16_t>(g.cameras_v),
      .camera_spacing_u = g.camera_spacing_u,
      .camera_spacing_v = g.camera_spacing_v,
      .focal_distance = g.focal_distance,
      .image_width = static_cast<std::uint16_t>(g.image_width),
      .image_height = static_cast<std::uint16_t>(g.image_height),
      .pixel_pitch_s = g.pixel_pitch_s,
      .pixel_pitch_t = g.pixel_pitch_t,
      .encoding = wire_encoding(s.encoding),
      .jpeg_quality = static_cast<std::uint8_t>(s.encoding == Encoding::kJpeg ? s.jpeg_quality : 0),
      .subsampling = wire_subsampling(s.subsampling),
      .tile_size = static_cast<std::uint16_t>(s.tile_size),
      .background = {s.background.r, s.background.g, s.background.b},
      .stored_bytes = stored,
      .recommended_focal_depth = s.focus ? s.focus->recommended_depth : 0.0,
      .depth_maps = static_cast<std::uint8_t>(d.has_depth() ? 1 : 0),
      .depth_disparity_low = d.has_depth() ? d.depth_disparity_range().low : 0.0,
      .depth_disparity_high = d.has_depth() ? d.depth_disparity_range().high : 0.0,
  };
}

proto::DatasetSummary summary_of(const std::string& name, const Dataset& d) {
  const SlabGeometry& g = d.geometry();
  return {
      .name = name,
      .cameras_u = static_cast<std::uint16_t>(g.cameras_u),
      .cameras_v = static_cast<std::uint16_t>(g.cameras_v),
      .image_width = static_cast<std::uint16_t>(g.image_width),
      .image_height = static_cast<std::uint16_t>(g.image_height),
      .encoding = wire_encoding(d.spec().encoding),
      .tile_size = static_cast<std::uint16_t>(d.spec().tile_size),
  };
}

}  // namespace lf::convert
