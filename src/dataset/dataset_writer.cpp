#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "common/crc32.h"
#include "dataset/dataset.h"
#include "dataset/manifest.h"
#include "dataset/pack_format.h"

namespace lf {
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

DatasetWriter::DatasetWriter(fs::path directory, DatasetSpec spec, bool replace)
    : spec_(std::move(spec)),
      grid_((validate(spec_), spec_.tile_grid())),
      directory_(std::move(directory), replace) {
  const auto count = static_cast<std::size_t>(spec_.geometry.camera_count());
  entries_.resize(count * grid_.count());
  present_.assign(count, 0);
  image_crcs_.assign(count, 0);
  const fs::path pack = directory_.staging() / kPackFile;
  fd_ = ::open(pack.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw Error("cannot create " + pack.string() + ": " + std::strerror(errno));
  data_end_ = detail::pack_data_start(entries_.size());
}

DatasetWriter::~DatasetWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void DatasetWriter::add_image(int camera, const Image& image) {
  const SlabGeometry& g = spec_.geometry;
  if (camera < 0 || camera >= g.camera_count())
    throw Error("camera index " + std::to_string(camera) + " out of range");
  if (image.width != g.image_width || image.height != g.image_height) {
    throw Error("image for camera " + std::to_string(camera) + " is " +
                std::to_string(image.width) + "x" + std::to_string(image.height) +
                ", the dataset's images are " + std::to_string(g.image_width) + "x" +
                std::to_string(g.image_height));
  }
  // Encode outside the lock: this is the expensive part and runs on the caller's thread.
  std::vector<std::vector<std::uint8_t>> tiles(static_cast<std::size_t>(grid_.count()));
  JpegCodec codec;
  for (int t = 0; t < grid_.count(); ++t) {
    const TileRect r = grid_.rect(t);
    const Image tile = (r.width == image.width && r.height == image.height)
                           ? image
                           : crop(image, r.x, r.y, r.width, r.height);
    if (spec_.encoding == Encoding::kRaw) {
      tiles[static_cast<std::size_t>(t)] = tile.pixels;
    } else {
      const auto bytes = codec.encode(tile, spec_.jpeg_quality, spec_.subsampling);
      tiles[static_cast<std::size_t>(t)].assign(bytes.begin(), bytes.end());
    }
  }
  append(camera, std::move(tiles));
}

void DatasetWriter::add_encoded_image(int camera, std::span<const std::uint8_t> jpeg) {
  const SlabGeometry& g = spec_.geometry;
  if (spec_.encoding != Encoding::kJpeg || spec_.tile_size != 0) {
    throw Error("stored JPEG files need an untiled JPEG dataset");
  }
  if (camera < 0 || camera >= g.camera_count())
    throw Error("camera index " + std::to_string(camera) + " out of range");
  JpegCodec codec;
  const JpegHeader h = codec.header(jpeg);
  if (h.width != g.image_width || h.height != g.image_height) {
    throw Error("JPEG for camera " + std::to_string(camera) + " is " + std::to_string(h.width) +
                "x" + std::to_string(h.height) + ", the dataset's images are " +
                std::to_string(g.image_width) + "x" + std::to_string(g.image_height));
  }
  std::vector<std::vector<std::uint8_t>> tiles(1);
  tiles[0].assign(jpeg.begin(), jpeg.end());
  append(camera, std::move(tiles));
}

void DatasetWriter::append(int camera, std::vector<std::vector<std::uint8_t>> tiles) {
  std::lock_guard lock(mutex_);
  if (present_[static_cast<std::size_t>(camera)])
    throw Error("camera " + std::to_string(camera) + " added twice");
  const fs::path pack = directory_.staging() / kPackFile;
  std::uint32_t image_crc = 0;
  for (std::size_t t = 0; t < tiles.size(); ++t) {
    const auto& bytes = tiles[t];
    Entry& e = entries_[static_cast<std::size_t>(camera) * grid_.count() + t];
    e.offset = data_end_;
    e.size = static_cast<std::uint32_t>(bytes.size());
    e.crc = crc32(bytes);
    pwrite_all(fd_, bytes.data(), bytes.size(), data_end_, pack);
    data_end_ += bytes.size();
    image_crc = t == 0 ? e.crc : crc32_combine(image_crc, e.crc, bytes.size());
  }
  image_crcs_[static_cast<std::size_t>(camera)] = image_crc;
  present_[static_cast<std::size_t>(camera)] = 1;
}

void DatasetWriter::commit() {
  std::lock_guard lock(mutex_);
  const SlabGeometry& g = spec_.geometry;
  for (int c = 0; c < g.camera_count(); ++c) {
    if (!present_[static_cast<std::size_t>(c)]) {
      throw Error("dataset is incomplete: camera (" + std::to_string(c % g.cameras_u) + "," +
                  std::to_string(c / g.cameras_u) + ") has no image");
    }
  }
  const fs::path pack = directory_.staging() / kPackFile;
  const std::uint64_t data_start = detail::pack_data_start(entries_.size());
  std::vector<std::uint8_t> header(data_start, 0);
  std::copy(std::begin(detail::kPackMagic), std::end(detail::kPackMagic), header.begin());
  detail::put_u32(&header[8], detail::kPackVersion);
  detail::put_u32(&header[12], static_cast<std::uint32_t>(g.camera_count()));
  detail::put_u32(&header[16], static_cast<std::uint32_t>(grid_.count()));
  detail::put_u32(&header[20], static_cast<std::uint32_t>(data_start));
  detail::put_u64(&header[24], data_end_);
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    std::uint8_t* p = &header[detail::kPackHeaderBytes + detail::kPackEntryBytes * i];
    detail::put_u64(p, entries_[i].offset);
    detail::put_u32(p + 8, entries_[i].size);
    detail::put_u32(p + 12, entries_[i].crc);
  }
  pwrite_all(fd_, header.data(), header.size(), 0, pack);
  if (::fsync(fd_) != 0) throw Error("cannot sync " + pack.string() + ": " + std::strerror(errno));
  ::close(fd_);
  fd_ = -1;

  detail::Manifest manifest;
  manifest.spec = spec_;
  manifest.pack_bytes = data_end_;
  manifest.image_crcs = image_crcs_;
  manifest.image_bytes.resize(image_crcs_.size());
  for (std::size_t c = 0; c < image_crcs_.size(); ++c) {
    std::uint64_t sum = 0;
    for (int t = 0; t < grid_.count(); ++t) sum += entries_[c * grid_.count() + t].size;
    manifest.image_bytes[c] = sum;
  }
  write_file_atomic(directory_.staging() / kManifestFile, detail::to_json(manifest).dump(1) + "\n");
  directory_.commit();
}

}  // namespace lf
