// Light field datasets on disk (docs/dataset-format.md): a directory holding manifest.json
// (geometry, encoding, tiling, per-image checksums, provenance) and images.pack (a header, an
// offset table and the stored images or tiles, mapped read-only and shared by all readers).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "codec/jpeg.h"
#include "common/error.h"
#include "common/file_io.h"
#include "common/image.h"
#include "common/mapped_file.h"
#include "render/focus.h"
#include "render/geometry.h"
#include "render/tiles.h"

namespace lf {

enum class Encoding { kRaw, kJpeg };
std::string to_string(Encoding e);
Encoding parse_encoding(const std::string& text);  // "raw" or "jpeg"

// What a dataset is, apart from its pixels.
struct DatasetSpec {
  SlabGeometry geometry;
  Encoding encoding = Encoding::kJpeg;
  int jpeg_quality = 90;
  ChromaSubsampling subsampling = ChromaSubsampling::k420;
  int tile_size = 0;  // 0: each image stored whole; otherwise square tiles of this many pixels
  Rgb8 background{0, 0, 0};
  nlohmann::json provenance = nlohmann::json::object();
  std::optional<SceneFocus> focus;  // where the scene lies, when known (render/focus.h)
  std::optional<double> recommended_focal_depth() const {
    return focus ? std::optional(focus->recommended_depth) : std::nullopt;
  }

  // Tiles as stored: one tile covering the image when untiled.
  TileGrid tile_grid() const;
};

// Throws lf::Error naming the unusable field.
void validate(const DatasetSpec& spec);

// The cameras of a dataset with index in [first, end) (SlabGeometry::camera_index: k * U + j).
struct CameraRange {
  int first = 0;
  int end = 0;
  bool contains(int camera) const { return camera >= first && camera < end; }
  int count() const { return end - first; }
  friend bool operator==(CameraRange, CameraRange) = default;
};

inline constexpr const char* kManifestFile = "manifest.json";
inline constexpr const char* kPackFile = "images.pack";

enum class Verify {
  kFull,       // structure and every checksum (reads all data once)
  kStructure,  // manifest, header, offset table, sizes and JPEG headers; no checksums
};

// A stored tile that does not decode. what() names the pack file, for logs; client_message()
// names only the dataset, camera and tile, for a server's clients, which must not learn its paths.
class CorruptTile : public Error {
 public:
  CorruptTile(const std::string& what, std::string client_message)
      : Error(what), client_message_(std::move(client_message)) {}
  const std::string& client_message() const { return client_message_; }

 private:
  std::string client_message_;
};

class Dataset {
 public:
  // Opens and validates a dataset directory. Throws lf::Error naming the file and what is wrong
  // (missing, truncated, corrupt, inconsistent); never returns a half-usable dataset.
  static Dataset open(const std::filesystem::path& directory, Verify verify = Verify::kFull);

  const std::filesystem::path& path() const { return path_; }
  std::string name() const { return path_.filename().string(); }
  const DatasetSpec& spec() const { return spec_; }
  const SlabGeometry& geometry() const { return spec_.geometry; }
  const TileGrid& tile_grid() const { return grid_; }
  bool tiled() const { return spec_.tile_size > 0; }
  const std::string& manifest_text() const { return manifest_text_; }
  // The CRC-32 of the manifest (which holds every image's CRC-32), 8 hex digits: names this
  // content, so that a dataset replaced under the same name has another version. A part's is
  // its whole's (the manifest's part.whole_version), so that a tile has the same version, ETag
  // and URL on every part and on the whole.
  const std::string& version() const { return version_; }
  // The CRC-32 of this directory's own manifest.json (a part's differs from its whole's).
  const std::string& manifest_version() const { return manifest_version_; }
  std::uint64_t pack_bytes() const { return pack_.size(); }

  // The cameras whose images this directory's pack holds: {0, U*V} for a whole dataset, the
  // manifest's part.cameras for a part of one (docs/dataset-format.md, "Parts").
  CameraRange part() const { return part_; }
  bool is_part() const { return is_part_; }
  bool holds(int camera) const { return part_.contains(camera); }

  // The stored bytes of one tile (raw RGB8 rows or a JPEG), straight from the mapping. This and
  // the decoders below throw lf::Error for a camera the dataset does not hold.
  std::span<const std::uint8_t> tile_bytes(int camera, int tile) const;
  std::uint32_t tile_crc(int camera, int tile) const;
  std::uint32_t image_crc(int camera) const {
    return image_crcs_[static_cast<std::size_t>(camera)];
  }
  // The bytes of a held camera's tiles; 0 for a camera a part does not hold.
  std::uint64_t image_stored_bytes(int camera) const;

  // Decodes a whole image into `out` (resized to S x T).
  void decode_image(int camera, Image& out, JpegCodec& codec) const;
  // Decodes one tile into its place in a full S x T raster. Throws CorruptTile if it does not.
  void decode_tile_into(int camera, int tile, std::uint8_t* raster, JpegCodec& codec) const;
  // Decodes one tile on its own: tile_grid().rect(tile) pixels at `out`, rows `pitch` bytes apart.
  void decode_tile_to(int camera, int tile, std::uint8_t* out, std::size_t pitch,
                      JpegCodec& codec) const;

 private:
  struct Entry {
    std::uint64_t offset;
    std::uint32_t size;
    std::uint32_t crc;
  };
  Dataset() = default;
  const Entry& entry(int camera, int tile) const {
    return entries_[static_cast<std::size_t>(camera) * grid_.count() + tile];
  }
  // entry(), after checking that the camera is held.
  const Entry& held_entry(int camera, int tile) const {
    if (!holds(camera)) [[unlikely]]
      throw_not_held(camera);
    return entry(camera, tile);
  }
  [[noreturn]] void throw_not_held(int camera) const;

  std::filesystem::path path_;
  DatasetSpec spec_;
  TileGrid grid_;
  std::string manifest_text_;
  std::string version_;
  std::string manifest_version_;
  CameraRange part_;
  bool is_part_ = false;
  MappedFile pack_;
  std::vector<Entry> entries_;
  std::vector<std::uint32_t> image_crcs_;
};

// Writes a dataset atomically: images are encoded by the calling threads and appended to a
// staging pack file; commit() writes the offset table and manifest and renames the directory
// into place. Destroyed without commit(), nothing appears at the destination.
class DatasetWriter {
 public:
  DatasetWriter(std::filesystem::path directory, DatasetSpec spec, bool replace);
  ~DatasetWriter();
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  // Thread-safe. `image` must be S x T; each camera exactly once.
  void add_image(int camera, const Image& image);
  // Stores an already encoded S x T JPEG as the camera's image, byte for byte, so that a real
  // camera's file loses nothing to a second encoding. Untiled JPEG datasets only; thread-safe.
  void add_encoded_image(int camera, std::span<const std::uint8_t> jpeg);
  // Makes the dataset a part of `whole` holding `cameras` (docs/dataset-format.md, "Parts"):
  // only those are added, and the manifest lists every camera with the whole's sizes and
  // checksums. Before adding any image; the spec must be the whole's.
  void make_part_of(const Dataset& whole, CameraRange cameras);
  // Copies a camera's stored tiles from `source` byte for byte (no decoding or re-encoding);
  // `source` must have this dataset's spec. Thread-safe.
  void add_stored_image(const Dataset& source, int camera);
  void commit();

 private:
  struct Entry {
    std::uint64_t offset = 0;
    std::uint32_t size = 0;
    std::uint32_t crc = 0;
  };
  void append(int camera, std::vector<std::vector<std::uint8_t>> tiles);

  DatasetSpec spec_;
  TileGrid grid_;
  AtomicDirectory directory_;
  int fd_ = -1;
  std::uint64_t data_end_ = 0;
  std::mutex mutex_;
  std::vector<Entry> entries_;
  std::vector<std::uint8_t> present_;
  std::vector<std::uint32_t> image_crcs_;
  // A part's: the cameras it holds, the whole's version and its images' sizes and checksums.
  bool is_part_ = false;
  CameraRange part_;
  std::string whole_version_;
  std::vector<std::uint64_t> whole_image_bytes_;
  std::vector<std::uint32_t> whole_image_crcs_;
};

// Writes the part of `whole` holding `cameras` to `directory` atomically, copying the stored
// tiles byte for byte (DatasetWriter::make_part_of). `on_camera` is called after each camera.
void write_dataset_part(const Dataset& whole, CameraRange cameras,
                        const std::filesystem::path& directory, bool replace,
                        const std::function<void()>& on_camera = {});

// The cameras of part `index` (1-based) of `parts`: [floor((I-1)*C/N), floor(I*C/N)) of the C
// cameras, each bound rounded down to a whole row of U cameras when parts <= V (so that every
// part holds whole rows and at least one). Throws lf::Error unless 2 <= parts <= C and
// 1 <= index <= parts.
CameraRange split_range(const SlabGeometry& geometry, int parts, int index);

}  // namespace lf
