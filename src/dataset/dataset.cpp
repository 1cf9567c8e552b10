#include "dataset/dataset.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "codec/depth_tile.h"
#include "common/crc32.h"
#include "dataset/manifest.h"
#include "dataset/pack_file.h"

namespace lf {
namespace fs = std::filesystem;

std::string to_string(Encoding e) {
  return e == Encoding::kRaw ? "raw" : "jpeg";
}

Encoding parse_encoding(const std::string& text) {
  if (text == "raw") return Encoding::kRaw;
  if (text == "jpeg" || text == "jpg") return Encoding::kJpeg;
  throw Error("'" + text + "' is not an encoding (raw or jpeg)");
}

TileGrid DatasetSpec::tile_grid() const {
  const int whole = std::max(geometry.image_width, geometry.image_height);
  return {geometry.image_width, geometry.image_height, tile_size > 0 ? tile_size : whole};
}

void validate(const DatasetSpec& spec) {
  validate(spec.geometry);
  if (spec.tile_size < 0 || spec.tile_size > 16384)
    throw Error("tile size must be 0 (untiled) or 1..16384");
  if (spec.tile_size > 0 && spec.tile_size < 8) throw Error("tile size must be at least 8 pixels");
  if (spec.encoding == Encoding::kJpeg && (spec.jpeg_quality < 1 || spec.jpeg_quality > 100)) {
    throw Error("JPEG quality must be in [1, 100]");
  }
  if (spec.focus) {
    const SceneFocus& f = *spec.focus;
    const bool finite =
        std::isfinite(f.recommended_depth) && std::isfinite(f.nearest) && std::isfinite(f.farthest);
    if (!finite || !(f.recommended_depth > 0) || !(f.nearest > 0) || !(f.nearest <= f.farthest))
      throw Error("focus must have a positive recommended depth and 0 < nearest <= farthest");
  }
}

Dataset Dataset::open(const fs::path& directory, Verify verify) {
  std::error_code ec;
  if (!fs::exists(directory, ec)) throw Error("dataset " + directory.string() + " does not exist");
  if (!fs::is_directory(directory, ec))
    throw Error("dataset " + directory.string() + " is not a directory");
  const fs::path manifest_path = directory / kManifestFile;
  if (!fs::exists(manifest_path, ec)) {
    throw Error(manifest_path.string() +
                " is missing (not a dataset, or its generation did not finish)");
  }

  Dataset d;
  d.path_ = directory;
  d.manifest_text_ = read_text_file(manifest_path);
  char manifest_crc[9];
  std::snprintf(manifest_crc, sizeof manifest_crc, "%08x",
                crc32({reinterpret_cast<const std::uint8_t*>(d.manifest_text_.data()),
                       d.manifest_text_.size()}));
  d.manifest_version_ = manifest_crc;
  detail::Manifest manifest;
  try {
    manifest = detail::parse_manifest(d.manifest_text_);
  } catch (const Error& e) {
    throw Error(manifest_path.string() + ": " + e.what());
  }
  d.spec_ = manifest.spec;
  d.grid_ = d.spec_.tile_grid();
  d.image_crcs_ = manifest.image_crcs;
  d.is_part_ = manifest.is_part;
  d.part_ = manifest.part_cameras;
  d.version_ = manifest.is_part ? manifest.whole_version : d.manifest_version_;

  // images.pack: raw tiles exactly their RGB8 rows, JPEG tiles a JPEG of the tile's size.
  JpegCodec codec;
  const auto check_image_tile = [&](int tile, std::span<const std::uint8_t> bytes) {
    const TileRect r = d.grid_.rect(tile);
    if (d.spec_.encoding == Encoding::kRaw) {
      if (bytes.size() != static_cast<std::uint64_t>(r.width) * r.height * 3) {
        throw Error("is " + std::to_string(bytes.size()) + " bytes, a raw " +
                    std::to_string(r.width) + "x" + std::to_string(r.height) + " tile is " +
                    std::to_string(r.width * r.height * 3));
      }
      return;
    }
    const JpegHeader h = codec.header(bytes);
    if (h.width != r.width || h.height != r.height) {
      throw Error("is " + std::to_string(h.width) + "x" + std::to_string(h.height) + ", expected " +
                  std::to_string(r.width) + "x" + std::to_string(r.height));
    }
  };
  d.pack_ = detail::open_pack(directory / kPackFile,
                              {.geometry = &d.spec_.geometry,
                               .tiles_per_image = d.grid_.count(),
                               .held = d.part_,
                               .bytes = manifest.pack_bytes,
                               .image_bytes = manifest.image_bytes,
                               .image_crcs = manifest.image_crcs},
                              verify, check_image_tile);

  // depth.pack: tiles that are zlib streams; whether they inflate to their size is seen when
  // they are decoded (or, with Verify::kFull, any change to them by their checksums).
  if (d.spec_.depth) {
    d.depth_crcs_ = manifest.depth_crcs;
    d.depth_disparities_ = manifest.depth_disparities;
    d.depth_ = detail::open_pack(
        directory / kDepthPackFile,
        {.geometry = &d.spec_.geometry,
         .tiles_per_image = d.grid_.count(),
         .held = d.part_,
         .bytes = manifest.depth_pack_bytes,
         .image_bytes = manifest.depth_bytes,
         .image_crcs = manifest.depth_crcs},
        verify, [](int, std::span<const std::uint8_t> bytes) { check_depth_tile_header(bytes); });
  }
  return d;
}

void Dataset::throw_not_held(int camera) const {
  throw Error("dataset " + name() + ": " + detail::camera_name(spec_.geometry, camera) +
              " is not held here (this part holds cameras " + std::to_string(part_.first) + ".." +
              std::to_string(part_.end - 1) + ")");
}

std::span<const std::uint8_t> Dataset::tile_bytes(int camera, int tile) const {
  const Entry& e = held_entry(camera, tile);
  return pack_.file.bytes().subspan(e.offset, e.size);
}

std::uint32_t Dataset::tile_crc(int camera, int tile) const {
  return held_entry(camera, tile).crc;
}

std::uint64_t Dataset::image_stored_bytes(int camera) const {
  if (!holds(camera)) return 0;
  std::uint64_t sum = 0;
  for (int t = 0; t < grid_.count(); ++t) sum += entry(camera, t).size;
  return sum;
}

void Dataset::decode_tile_into(int camera, int tile, std::uint8_t* raster, JpegCodec& codec) const {
  const TileRect r = grid_.rect(tile);
  const std::size_t pitch = static_cast<std::size_t>(spec_.geometry.image_width) * 3;
  decode_tile_to(camera, tile, raster + r.y * pitch + static_cast<std::size_t>(r.x) * 3, pitch,
                 codec);
}

void Dataset::decode_tile_to(int camera, int tile, std::uint8_t* dst, std::size_t pitch,
                             JpegCodec& codec) const {
  const TileRect r = grid_.rect(tile);
  const std::span<const std::uint8_t> bytes = tile_bytes(camera, tile);
  if (spec_.encoding == Encoding::kRaw) {
    const std::size_t row = static_cast<std::size_t>(r.width) * 3;
    for (int y = 0; y < r.height; ++y) std::copy_n(bytes.data() + y * row, row, dst + y * pitch);
    return;
  }
  try {
    codec.decode_into(bytes, dst, r.width, r.height, pitch);
  } catch (const Error& e) {
    const std::string where = detail::camera_name(spec_.geometry, camera) + " tile " +
                              std::to_string(tile) + ": " + e.what();
    throw CorruptTile((path_ / kPackFile).string() + ": " + where,
                      "dataset " + name() + ": " + where);
  }
}

void Dataset::decode_image(int camera, Image& out, JpegCodec& codec) const {
  const SlabGeometry& g = spec_.geometry;
  if (out.width != g.image_width || out.height != g.image_height)
    out = Image(g.image_width, g.image_height);
  for (int tile = 0; tile < grid_.count(); ++tile)
    decode_tile_into(camera, tile, out.pixels.data(), codec);
}

const detail::PackEntry& Dataset::held_depth_entry(int camera, int tile) const {
  if (!has_depth()) throw Error("dataset " + name() + " has no depth maps");
  if (!holds(camera)) throw_not_held(camera);
  return depth_.entries[static_cast<std::size_t>(camera) * grid_.count() + tile];
}

std::span<const std::uint8_t> Dataset::depth_tile_bytes(int camera, int tile) const {
  const Entry& e = held_depth_entry(camera, tile);
  return depth_.file.bytes().subspan(e.offset, e.size);
}

std::uint32_t Dataset::depth_tile_crc(int camera, int tile) const {
  return held_depth_entry(camera, tile).crc;
}

DisparityRange Dataset::depth_disparity_range() const {
  if (!has_depth()) throw Error("dataset " + name() + " has no depth maps");
  return depth_disparities_;
}

std::uint32_t Dataset::depth_crc(int camera) const {
  if (!has_depth()) throw Error("dataset " + name() + " has no depth maps");
  return depth_crcs_[static_cast<std::size_t>(camera)];
}

std::uint64_t Dataset::depth_stored_bytes(int camera) const {
  if (!has_depth() || !holds(camera)) return 0;
  std::uint64_t sum = 0;
  for (int t = 0; t < grid_.count(); ++t)
    sum += depth_.entries[static_cast<std::size_t>(camera) * grid_.count() + t].size;
  return sum;
}

void Dataset::decode_depth_tile_to(int camera, int tile, float* out, std::size_t pitch) const {
  const TileRect r = grid_.rect(tile);
  const std::span<const std::uint8_t> bytes = depth_tile_bytes(camera, tile);
  try {
    decode_depth_tile(bytes, r.width, r.height, out, pitch);
  } catch (const Error& e) {
    const std::string where = detail::camera_name(spec_.geometry, camera) + " depth tile " +
                              std::to_string(tile) + ": " + e.what();
    throw CorruptTile((path_ / kDepthPackFile).string() + ": " + where,
                      "dataset " + name() + ": " + where);
  }
}

void Dataset::decode_depth(int camera, std::vector<float>& out) const {
  const SlabGeometry& g = spec_.geometry;
  const auto width = static_cast<std::size_t>(g.image_width);
  out.resize(width * static_cast<std::size_t>(g.image_height));
  for (int tile = 0; tile < grid_.count(); ++tile) {
    const TileRect r = grid_.rect(tile);
    decode_depth_tile_to(camera, tile, out.data() + static_cast<std::size_t>(r.y) * width + r.x,
                         width);
  }
}

std::string describe(const Dataset& d) {
  const SlabGeometry& g = d.geometry();
  const DatasetSpec& s = d.spec();
  std::string storage = to_string(s.encoding);
  if (s.encoding == Encoding::kJpeg)
    storage += " q" + std::to_string(s.jpeg_quality) + " " + to_string(s.subsampling);
  storage += d.tiled() ? " in " + std::to_string(s.tile_size) + " px tiles" : ", untiled";
  std::uint64_t images = 0, depth = 0;
  for (int c = 0; c < g.camera_count(); ++c) {
    images += d.image_stored_bytes(c);
    depth += d.depth_stored_bytes(c);
  }
  std::string line = std::to_string(g.cameras_u) + "x" + std::to_string(g.cameras_v) +
                     " cameras, " + std::to_string(g.image_width) + "x" +
                     std::to_string(g.image_height) + " px, " + storage;
  if (d.is_part()) {
    line += ", a part holding cameras " + std::to_string(d.part().first) + ".." +
            std::to_string(d.part().end - 1);
  }
  line += "; images " + std::to_string(images) + " bytes, ";
  line += d.has_depth() ? "depth maps " + std::to_string(depth) + " bytes" : "no depth maps";
  return line;
}

}  // namespace lf
