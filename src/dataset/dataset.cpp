#include "dataset/dataset.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "common/crc32.h"
#include "dataset/manifest.h"
#include "dataset/pack_format.h"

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

namespace {

std::string camera_name(const SlabGeometry& g, int camera) {
  return "camera (" + std::to_string(camera % g.cameras_u) + "," +
         std::to_string(camera / g.cameras_u) + ")";
}

}  // namespace

Dataset Dataset::open(const fs::path& directory, Verify verify) {
  std::error_code ec;
  if (!fs::exists(directory, ec)) throw Error("dataset " + directory.string() + " does not exist");
  if (!fs::is_directory(directory, ec))
    throw Error("dataset " + directory.string() + " is not a directory");
  const fs::path manifest_path = directory / kManifestFile;
  const fs::path pack_path = directory / kPackFile;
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
  const SlabGeometry& g = d.spec_.geometry;

  if (!fs::exists(pack_path, ec)) throw Error(pack_path.string() + " is missing");
  d.pack_ = MappedFile(pack_path);
  const auto fail = [&](const std::string& what) -> Error {
    return Error(pack_path.string() + ": " + what);
  };
  const std::span<const std::uint8_t> pack = d.pack_.bytes();
  if (pack.size() != manifest.pack_bytes) {
    throw fail("is " + std::to_string(pack.size()) + " bytes, " + kManifestFile + " says " +
               std::to_string(manifest.pack_bytes) +
               (pack.size() < manifest.pack_bytes ? " (truncated)" : ""));
  }

  // Header.
  if (pack.size() < detail::kPackHeaderBytes) throw fail("is too short for its header (truncated)");
  if (!std::equal(pack.begin(), pack.begin() + 8, detail::kPackMagic))
    throw fail("has no LFPACK01 signature");
  const std::uint32_t version = detail::get_u32(&pack[8]);
  if (version != detail::kPackVersion)
    throw fail("version " + std::to_string(version) + " is not supported");
  const std::uint32_t images = detail::get_u32(&pack[12]);
  const std::uint32_t tiles = detail::get_u32(&pack[16]);
  if (images != static_cast<std::uint32_t>(g.camera_count())) {
    throw fail("holds " + std::to_string(images) + " images, the manifest's grid has " +
               std::to_string(g.camera_count()));
  }
  if (tiles != static_cast<std::uint32_t>(d.grid_.count())) {
    throw fail("has " + std::to_string(tiles) + " tiles per image, the manifest's tiling needs " +
               std::to_string(d.grid_.count()));
  }
  if (detail::get_u64(&pack[24]) != pack.size())
    throw fail("header's file size disagrees with the file (truncated?)");
  const std::uint64_t entry_count = static_cast<std::uint64_t>(images) * tiles;
  const std::uint64_t data_start = detail::pack_data_start(entry_count);
  if (detail::get_u32(&pack[20]) != data_start) throw fail("header's data offset is wrong");
  if (pack.size() < data_start) throw fail("is too short for its offset table (truncated)");

  // Offset table: every entry of a held camera inside the data area, sized as its tile needs,
  // none overlapping; every entry of a camera a part does not hold all zeros.
  d.entries_.resize(entry_count);
  for (std::uint64_t i = 0; i < entry_count; ++i) {
    const std::uint8_t* p = &pack[detail::kPackHeaderBytes + detail::kPackEntryBytes * i];
    d.entries_[i] = {detail::get_u64(p), detail::get_u32(p + 8), detail::get_u32(p + 12)};
  }
  JpegCodec codec;
  for (int camera = 0; camera < g.camera_count(); ++camera) {
    if (!d.holds(camera)) {
      for (int tile = 0; tile < d.grid_.count(); ++tile) {
        const Entry& e = d.entry(camera, tile);
        if (e.offset != 0 || e.size != 0 || e.crc != 0) {
          throw fail(camera_name(g, camera) + " tile " + std::to_string(tile) +
                     " has an entry (offset " + std::to_string(e.offset) + ", " +
                     std::to_string(e.size) + " bytes) but is outside the part's cameras [" +
                     std::to_string(d.part_.first) + ", " + std::to_string(d.part_.end) +
                     "), whose entries must be zero");
        }
      }
      continue;
    }
    std::uint64_t stored = 0;
    for (int tile = 0; tile < d.grid_.count(); ++tile) {
      const Entry& e = d.entry(camera, tile);
      const std::string where = camera_name(g, camera) + " tile " + std::to_string(tile);
      if (e.size == 0 || e.offset < data_start || e.offset > pack.size() ||
          e.size > pack.size() - e.offset) {
        throw fail(where + " lies outside the file (offset " + std::to_string(e.offset) + ", " +
                   std::to_string(e.size) + " bytes)");
      }
      const TileRect r = d.grid_.rect(tile);
      if (d.spec_.encoding == Encoding::kRaw) {
        if (e.size != static_cast<std::uint64_t>(r.width) * r.height * 3) {
          throw fail(where + " is " + std::to_string(e.size) + " bytes, a raw " +
                     std::to_string(r.width) + "x" + std::to_string(r.height) + " tile is " +
                     std::to_string(r.width * r.height * 3));
        }
      } else {
        try {
          const JpegHeader h = codec.header(pack.subspan(e.offset, e.size));
          if (h.width != r.width || h.height != r.height) {
            throw Error("is " + std::to_string(h.width) + "x" + std::to_string(h.height) +
                        ", expected " + std::to_string(r.width) + "x" + std::to_string(r.height));
          }
        } catch (const Error& err) {
          throw fail(where + ": " + err.what());
        }
      }
      stored += e.size;
    }
    if (stored != manifest.image_bytes[static_cast<std::size_t>(camera)]) {
      throw fail(camera_name(g, camera) + " has " + std::to_string(stored) + " stored bytes, " +
                 kManifestFile + " says " +
                 std::to_string(manifest.image_bytes[static_cast<std::size_t>(camera)]));
    }
  }
  std::vector<std::size_t> order(static_cast<std::size_t>(d.part_.count()) *
                                 static_cast<std::size_t>(d.grid_.count()));
  std::iota(order.begin(), order.end(),
            static_cast<std::size_t>(d.part_.first) * static_cast<std::size_t>(d.grid_.count()));
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return d.entries_[a].offset < d.entries_[b].offset;
  });
  for (std::size_t i = 1; i < order.size(); ++i) {
    const Entry& prev = d.entries_[order[i - 1]];
    if (prev.offset + prev.size > d.entries_[order[i]].offset)
      throw fail("has overlapping entries in its offset table");
  }

  if (verify == Verify::kFull) {
    for (int camera = d.part_.first; camera < d.part_.end; ++camera) {
      std::uint32_t image_crc = 0;
      for (int tile = 0; tile < d.grid_.count(); ++tile) {
        const Entry& e = d.entry(camera, tile);
        const std::uint32_t crc = crc32(pack.subspan(e.offset, e.size));
        if (crc != e.crc) {
          throw fail(camera_name(g, camera) + " tile " + std::to_string(tile) +
                     " is corrupt (checksum mismatch)");
        }
        image_crc = tile == 0 ? crc : crc32_combine(image_crc, crc, e.size);
      }
      if (image_crc != d.image_crcs_[static_cast<std::size_t>(camera)]) {
        throw fail(camera_name(g, camera) + " does not match its checksum in " + kManifestFile);
      }
    }
  }
  return d;
}

void Dataset::throw_not_held(int camera) const {
  throw Error("dataset " + name() + ": " + camera_name(spec_.geometry, camera) +
              " is not held here (this part holds cameras " + std::to_string(part_.first) + ".." +
              std::to_string(part_.end - 1) + ")");
}

std::span<const std::uint8_t> Dataset::tile_bytes(int camera, int tile) const {
  const Entry& e = held_entry(camera, tile);
  return pack_.bytes().subspan(e.offset, e.size);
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
    const std::string where =
        camera_name(spec_.geometry, camera) + " tile " + std::to_string(tile) + ": " + e.what();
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

}  // namespace lf
