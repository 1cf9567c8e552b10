// Light field datasets on disk (docs/dataset-format.md): a directory holding manifest.json
// (geometry, encoding, tiling, per-image checksums, provenance) and images.pack (a header, an
// offset table and the stored images or tiles, mapped read-only and shared by all readers), and
// optionally depth.pack (one depth map per camera, render/depth_map.h, in the same layout).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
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
#include "render/depth_map.h"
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
  bool depth = false;               // the dataset carries a depth map per camera (depth.pack)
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
inline constexpr const char* kDepthPackFile = "depth.pack";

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

namespace detail {
// One entry of a pack file's offset table, and a pack file as mapped (dataset/pack_format.h).
struct PackEntry {
  std::uint64_t offset = 0;
  std::uint32_t size = 0;
  std::uint32_t crc = 0;
};
struct MappedPack {
  MappedFile file;
  std::vector<PackEntry> entries;  // by camera index * tiles per image + tile
};
class PackWriter;
}  // namespace detail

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
  std::uint64_t pack_bytes() const { return pack_.file.size(); }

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

  // Depth maps (render/depth_map.h; docs/dataset-format.md, "Depth maps"): one per camera,
  // stored losslessly in tiles of tile_grid(). The calls below throw lf::Error for a dataset
  // without them, and for a camera the dataset does not hold.
  bool has_depth() const { return spec_.depth; }
  // A depth tile's stored (deflated) bytes, straight from the mapping of depth.pack.
  std::span<const std::uint8_t> depth_tile_bytes(int camera, int tile) const;
  std::uint32_t depth_tile_crc(int camera, int tile) const;
  // The CRC-32 of a camera's depth tiles' stored bytes, as the manifest lists it.
  std::uint32_t depth_crc(int camera) const;
  // The stored bytes of a held camera's depth tiles; 0 for one a part does not hold, or without
  // depth. depth_pack_bytes(): the size of depth.pack, 0 without depth.
  std::uint64_t depth_stored_bytes(int camera) const;
  std::uint64_t depth_pack_bytes() const { return depth_.file.size(); }
  // Decodes a camera's depth map into `out` (resized to S x T values, rows top to bottom).
  // Throws CorruptTile naming the dataset, camera and tile when a tile does not inflate to its
  // size.
  void decode_depth(int camera, std::vector<float>& out) const;
  // Decodes one depth tile on its own: tile_grid().rect(tile) values at `out`, rows `pitch`
  // floats apart.
  void decode_depth_tile_to(int camera, int tile, float* out, std::size_t pitch) const;
  // The disparities the maps hold (render/depth_map.h, as decode_all converts them): every value
  // of every camera's map lies within it, a part's too. What an on-demand client needs to know
  // which tiles a depth-corrected frame can read before it has the maps (compute_depth_footprint).
  DisparityRange depth_disparity_range() const;

 private:
  using Entry = detail::PackEntry;
  Dataset() = default;
  const Entry& entry(int camera, int tile) const {
    return pack_.entries[static_cast<std::size_t>(camera) * grid_.count() + tile];
  }
  // entry(), after checking that the camera is held.
  const Entry& held_entry(int camera, int tile) const {
    if (!holds(camera)) [[unlikely]]
      throw_not_held(camera);
    return entry(camera, tile);
  }
  // The same in depth.pack, after checking that there is depth and the camera is held.
  const Entry& held_depth_entry(int camera, int tile) const;
  [[noreturn]] void throw_not_held(int camera) const;

  std::filesystem::path path_;
  DatasetSpec spec_;
  TileGrid grid_;
  std::string manifest_text_;
  std::string version_;
  std::string manifest_version_;
  CameraRange part_;
  bool is_part_ = false;
  detail::MappedPack pack_;
  std::vector<std::uint32_t> image_crcs_;
  detail::MappedPack depth_;  // empty without depth
  std::vector<std::uint32_t> depth_crcs_;
  DisparityRange depth_disparities_;
};

// One line for logs: "16x16 cameras, 256x256 px, jpeg q90 420 in 64 px tiles; images 9298612
// bytes, depth maps 27947359 bytes" (or "no depth maps"; a part says which cameras it holds).
std::string describe(const Dataset& dataset);

// Writes a dataset atomically: images (and depth maps) are encoded by the calling threads and
// appended to staging pack files; commit() writes their offset tables and the manifest and
// renames the directory into place. Destroyed without commit(), nothing appears at the destination.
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
  // `source` must store images as this dataset does (geometry, encoding, tiling; it may differ
  // in depth). Thread-safe.
  void add_stored_image(const Dataset& source, int camera);
  // With spec.depth: the camera's depth map (render/depth_map.h), S x T values, rows top to
  // bottom; each camera exactly once. Every value must be a depth in front of the cameras or
  // +infinity: NaN, zero or negative is an lf::Error naming the camera and pixel. Encoded (and
  // deflated) on the calling thread; thread-safe. Without spec.depth, an lf::Error at once (so
  // that a dataset with depth maps its spec does not name never reaches commit()).
  void add_depth(int camera, std::span<const float> depth);
  // Copies a camera's stored depth tiles from `source` (which has depth, and this dataset's
  // camera grid, image size and tiling) byte for byte. Thread-safe.
  void add_stored_depth(const Dataset& source, int camera);
  // Refuses (lf::Error naming the camera) a dataset missing an image, or with spec.depth a
  // depth map, of a camera it holds.
  void commit();

 private:
  // The stores of images.pack or depth.pack: entries of cameras added, each camera's CRC-32.
  struct Store {
    std::unique_ptr<detail::PackWriter> pack;
    std::vector<std::uint8_t> present;
    std::vector<std::uint32_t> crcs;
  };
  // `disparities`: a depth map's range, merged into depth_disparities_.
  void append(Store& store, const char* what, int camera,
              const std::vector<std::vector<std::uint8_t>>& tiles,
              std::optional<DisparityRange> disparities = std::nullopt);

  DatasetSpec spec_;
  TileGrid grid_;
  AtomicDirectory directory_;
  std::mutex mutex_;
  Store images_;
  Store depth_;  // no pack without spec.depth
  // A part's: the cameras it holds, the whole's version and its images' (and depth maps') sizes
  // and checksums.
  bool is_part_ = false;
  CameraRange part_;
  std::string whole_version_;
  std::vector<std::uint64_t> whole_image_bytes_;
  std::vector<std::uint32_t> whole_image_crcs_;
  std::vector<std::uint64_t> whole_depth_bytes_;
  std::vector<std::uint32_t> whole_depth_crcs_;
  // The disparities of the depth maps added (or of the stored ones' sources); none yet before the
  // first.
  std::optional<DisparityRange> depth_disparities_;
};

// Writes the part of `whole` holding `cameras` to `directory` atomically, copying the stored
// tiles (and depth tiles) byte for byte (DatasetWriter::make_part_of). `on_camera` is called
// after each camera.
void write_dataset_part(const Dataset& whole, CameraRange cameras,
                        const std::filesystem::path& directory, bool replace,
                        const std::function<void()>& on_camera = {});

// The cameras of part `index` (1-based) of `parts`: [floor((I-1)*C/N), floor(I*C/N)) of the C
// cameras, each bound rounded down to a whole row of U cameras when parts <= V (so that every
// part holds whole rows and at least one). Throws lf::Error unless 2 <= parts <= C and
// 1 <= index <= parts.
CameraRange split_range(const SlabGeometry& geometry, int parts, int index);

}  // namespace lf
