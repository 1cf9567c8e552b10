#include "dataset/pack_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <numeric>

#include "common/crc32.h"
#include "dataset/pack_format.h"

namespace lf::detail {
namespace fs = std::filesystem;

namespace {

void pwrite_all(int fd, const std::uint8_t* data, std::size_t size, std::uint64_t offset,
                const fs::path& path) {
  while (size > 0) {
    const ssize_t n = ::pwrite(fd, data, size, static_cast<off_t>(offset));
    if (n < 0) {
      if (errno == EINTR) continue;
      throw Error("cannot write " + path.string() + ": " + std::strerror(errno));
    }
    data += n;
    size -= static_cast<std::size_t>(n);
    offset += static_cast<std::uint64_t>(n);
  }
}

}  // namespace

std::string camera_name(const SlabGeometry& g, int camera) {
  return "camera (" + std::to_string(camera % g.cameras_u) + "," +
         std::to_string(camera / g.cameras_u) + ")";
}

MappedPack open_pack(const fs::path& path, const PackExpectation& expected, Verify verify,
                     const TileCheck& check_tile) {
  const SlabGeometry& g = *expected.geometry;
  const int tiles_per_image = expected.tiles_per_image;
  const CameraRange held = expected.held;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(path.string() + " is missing");
  MappedPack p;
  p.file = MappedFile(path);
  const auto fail = [&](const std::string& what) -> Error {
    return Error(path.string() + ": " + what);
  };
  const std::span<const std::uint8_t> pack = p.file.bytes();
  if (pack.size() != expected.bytes) {
    throw fail("is " + std::to_string(pack.size()) + " bytes, " + kManifestFile + " says " +
               std::to_string(expected.bytes) +
               (pack.size() < expected.bytes ? " (truncated)" : ""));
  }

  // Header.
  if (pack.size() < kPackHeaderBytes) throw fail("is too short for its header (truncated)");
  if (!std::equal(pack.begin(), pack.begin() + 8, kPackMagic))
    throw fail("has no LFPACK01 signature");
  const std::uint32_t version = get_u32(&pack[8]);
  if (version != kPackVersion)
    throw fail("version " + std::to_string(version) + " is not supported");
  const std::uint32_t images = get_u32(&pack[12]);
  const std::uint32_t tiles = get_u32(&pack[16]);
  if (images != static_cast<std::uint32_t>(g.camera_count())) {
    throw fail("holds " + std::to_string(images) + " images, the manifest's grid has " +
               std::to_string(g.camera_count()));
  }
  if (tiles != static_cast<std::uint32_t>(tiles_per_image)) {
    throw fail("has " + std::to_string(tiles) + " tiles per image, the manifest's tiling needs " +
               std::to_string(tiles_per_image));
  }
  if (get_u64(&pack[24]) != pack.size())
    throw fail("header's file size disagrees with the file (truncated?)");
  const std::uint64_t entry_count = static_cast<std::uint64_t>(images) * tiles;
  const std::uint64_t data_start = pack_data_start(entry_count);
  if (get_u32(&pack[20]) != data_start) throw fail("header's data offset is wrong");
  if (pack.size() < data_start) throw fail("is too short for its offset table (truncated)");

  // Offset table: every entry of a held camera inside the data area, its bytes what its kind
  // needs, none overlapping; every entry of a camera a part does not hold all zeros.
  p.entries.resize(entry_count);
  for (std::uint64_t i = 0; i < entry_count; ++i) {
    const std::uint8_t* e = &pack[kPackHeaderBytes + kPackEntryBytes * i];
    p.entries[i] = {get_u64(e), get_u32(e + 8), get_u32(e + 12)};
  }
  const auto entry = [&](int camera, int tile) -> const PackEntry& {
    return p.entries[static_cast<std::size_t>(camera) * tiles_per_image + tile];
  };
  for (int camera = 0; camera < g.camera_count(); ++camera) {
    if (!held.contains(camera)) {
      for (int tile = 0; tile < tiles_per_image; ++tile) {
        const PackEntry& e = entry(camera, tile);
        if (e.offset != 0 || e.size != 0 || e.crc != 0) {
          throw fail(camera_name(g, camera) + " tile " + std::to_string(tile) +
                     " has an entry (offset " + std::to_string(e.offset) + ", " +
                     std::to_string(e.size) + " bytes) but is outside the part's cameras [" +
                     std::to_string(held.first) + ", " + std::to_string(held.end) +
                     "), whose entries must be zero");
        }
      }
      continue;
    }
    std::uint64_t stored = 0;
    for (int tile = 0; tile < tiles_per_image; ++tile) {
      const PackEntry& e = entry(camera, tile);
      const std::string where = camera_name(g, camera) + " tile " + std::to_string(tile);
      if (e.size == 0 || e.offset < data_start || e.offset > pack.size() ||
          e.size > pack.size() - e.offset) {
        throw fail(where + " lies outside the file (offset " + std::to_string(e.offset) + ", " +
                   std::to_string(e.size) + " bytes)");
      }
      try {
        check_tile(tile, pack.subspan(e.offset, e.size));
      } catch (const Error& err) {
        throw fail(where + ": " + err.what());
      }
      stored += e.size;
    }
    const std::uint64_t listed = expected.image_bytes[static_cast<std::size_t>(camera)];
    if (stored != listed) {
      throw fail(camera_name(g, camera) + " has " + std::to_string(stored) + " stored bytes, " +
                 kManifestFile + " says " + std::to_string(listed));
    }
  }
  std::vector<std::size_t> order(static_cast<std::size_t>(held.count()) *
                                 static_cast<std::size_t>(tiles_per_image));
  std::iota(order.begin(), order.end(),
            static_cast<std::size_t>(held.first) * static_cast<std::size_t>(tiles_per_image));
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return p.entries[a].offset < p.entries[b].offset;
  });
  for (std::size_t i = 1; i < order.size(); ++i) {
    const PackEntry& prev = p.entries[order[i - 1]];
    if (prev.offset + prev.size > p.entries[order[i]].offset)
      throw fail("has overlapping entries in its offset table");
  }

  if (verify == Verify::kFull) {
    for (int camera = held.first; camera < held.end; ++camera) {
      std::uint32_t image_crc = 0;
      for (int tile = 0; tile < tiles_per_image; ++tile) {
        const PackEntry& e = entry(camera, tile);
        const std::uint32_t crc = crc32(pack.subspan(e.offset, e.size));
        if (crc != e.crc) {
          throw fail(camera_name(g, camera) + " tile " + std::to_string(tile) +
                     " is corrupt (checksum mismatch)");
        }
        image_crc = tile == 0 ? crc : crc32_combine(image_crc, crc, e.size);
      }
      if (image_crc != expected.image_crcs[static_cast<std::size_t>(camera)]) {
        throw fail(camera_name(g, camera) + " does not match its checksum in " + kManifestFile);
      }
    }
  }
  return p;
}

PackWriter::PackWriter(fs::path path, int images, int tiles_per_image)
    : path_(std::move(path)), images_(images), tiles_per_image_(tiles_per_image) {
  entries_.resize(static_cast<std::size_t>(images) * static_cast<std::size_t>(tiles_per_image));
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw Error("cannot create " + path_.string() + ": " + std::strerror(errno));
  data_end_ = pack_data_start(entries_.size());
}

PackWriter::~PackWriter() {
  if (fd_ >= 0) ::close(fd_);
}

std::uint32_t PackWriter::append(int image, const std::vector<std::vector<std::uint8_t>>& tiles) {
  std::uint32_t image_crc = 0;
  for (std::size_t t = 0; t < tiles.size(); ++t) {
    const auto& bytes = tiles[t];
    PackEntry& e = entries_[static_cast<std::size_t>(image) * tiles_per_image_ + t];
    e.offset = data_end_;
    e.size = static_cast<std::uint32_t>(bytes.size());
    e.crc = crc32(bytes);
    pwrite_all(fd_, bytes.data(), bytes.size(), data_end_, path_);
    data_end_ += bytes.size();
    image_crc = t == 0 ? e.crc : crc32_combine(image_crc, e.crc, bytes.size());
  }
  return image_crc;
}

std::uint64_t PackWriter::image_bytes(int image) const {
  std::uint64_t sum = 0;
  for (int t = 0; t < tiles_per_image_; ++t)
    sum += entries_[static_cast<std::size_t>(image) * tiles_per_image_ + t].size;
  return sum;
}

std::uint64_t PackWriter::finish() {
  const std::uint64_t data_start = pack_data_start(entries_.size());
  std::vector<std::uint8_t> header(data_start, 0);
  std::copy(std::begin(kPackMagic), std::end(kPackMagic), header.begin());
  put_u32(&header[8], kPackVersion);
  put_u32(&header[12], static_cast<std::uint32_t>(images_));
  put_u32(&header[16], static_cast<std::uint32_t>(tiles_per_image_));
  put_u32(&header[20], static_cast<std::uint32_t>(data_start));
  put_u64(&header[24], data_end_);
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    std::uint8_t* p = &header[kPackHeaderBytes + kPackEntryBytes * i];
    put_u64(p, entries_[i].offset);
    put_u32(p + 8, entries_[i].size);
    put_u32(p + 12, entries_[i].crc);
  }
  pwrite_all(fd_, header.data(), header.size(), 0, path_);
  if (::fsync(fd_) != 0) throw Error("cannot sync " + path_.string() + ": " + std::strerror(errno));
  ::close(fd_);
  fd_ = -1;
  return data_end_;
}

}  // namespace lf::detail
