// Internal to src/dataset: pack files (images.pack, depth.pack; docs/dataset-format.md) read and
// written. Both share one layout and one set of checks; what a tile's bytes must be (raw RGB8
// rows, a JPEG, a deflated depth tile) is the caller's.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "dataset/dataset.h"

namespace lf::detail {

// "camera (j,k)", as every message about a camera names it.
std::string camera_name(const SlabGeometry& geometry, int camera);

// What a pack file must agree with: its manifest's description of it.
struct PackExpectation {
  const SlabGeometry* geometry = nullptr;
  int tiles_per_image = 1;
  CameraRange held;                            // the cameras whose tiles it holds
  std::uint64_t bytes = 0;                     // its exact size
  std::span<const std::uint64_t> image_bytes;  // by camera: the stored bytes of its tiles
  std::span<const std::uint32_t> image_crcs;   // by camera: its tiles' bytes' CRC-32
};

// Checks one held tile's bytes for what its kind needs; throws lf::Error saying what is wrong
// ("is 10 bytes, ..."), which the caller's message gets prefixed with the file, camera and tile.
using TileCheck = std::function<void(int tile, std::span<const std::uint8_t> bytes)>;

// Maps the pack file at `path` and checks its header and offset table (and with Verify::kFull
// every held tile's CRC-32 and every held image's combined CRC-32) against `expected`. Throws
// lf::Error naming the file and the problem.
MappedPack open_pack(const std::filesystem::path& path, const PackExpectation& expected,
                     Verify verify, const TileCheck& check_tile);

// A pack file built in place: tiles appended as they come, the header and offset table written
// by finish(). Not thread-safe (DatasetWriter holds its lock).
class PackWriter {
 public:
  PackWriter(std::filesystem::path path, int images, int tiles_per_image);
  ~PackWriter();
  PackWriter(const PackWriter&) = delete;
  PackWriter& operator=(const PackWriter&) = delete;

  // Appends one image's tiles (tiles_per_image of them); returns their bytes' CRC-32.
  std::uint32_t append(int image, const std::vector<std::vector<std::uint8_t>>& tiles);
  // The stored bytes of an image's tiles; 0 before it is appended.
  std::uint64_t image_bytes(int image) const;
  // Writes the header and offset table and flushes the file to disk; returns its size.
  std::uint64_t finish();

 private:
  std::filesystem::path path_;
  int images_;
  int tiles_per_image_;
  int fd_ = -1;
  std::uint64_t data_end_ = 0;
  std::vector<PackEntry> entries_;
};

}  // namespace lf::detail
