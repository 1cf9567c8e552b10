#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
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

void DatasetWriter::make_part_of(const Dataset& whole, CameraRange cameras) {
  std::lock_guard lock(mutex_);
  const SlabGeometry& g = spec_.geometry;
  if (whole.is_part()) throw Error("dataset " + whole.name() + " is already a part of another");
  if (cameras.first < 0 || cameras.first >= cameras.end || cameras.end > g.camera_count()) {
    throw Error("cameras [" + std::to_string(cameras.first) + ", " + std::to_string(cameras.end) +
                ") are not a part of the " + std::to_string(g.camera_count()) + " cameras");
  }
  if (std::find(present_.begin(), present_.end(), 1) != present_.end())
    throw Error("make_part_of() after an image was added");
  is_part_ = true;
  part_ = cameras;
  whole_version_ = whole.version();
  whole_image_bytes_.resize(present_.size());
  whole_image_crcs_.resize(present_.size());
  for (int c = 0; c < g.camera_count(); ++c) {
    whole_image_bytes_[static_cast<std::size_t>(c)] = whole.image_stored_bytes(c);
    whole_image_crcs_[static_cast<std::size_t>(c)] = whole.image_crc(c);
  }
}

void DatasetWriter::add_stored_image(const Dataset& source, int camera) {
  const SlabGeometry& g = spec_.geometry;
  const SlabGeometry& sg = source.geometry();
  if (source.spec().encoding != spec_.encoding || source.spec().tile_size != spec_.tile_size ||
      sg.cameras_u != g.cameras_u || sg.cameras_v != g.cameras_v ||
      sg.image_width != g.image_width || sg.image_height != g.image_height) {
    throw Error("dataset " + source.name() + " is stored differently from the one being written");
  }
  if (camera < 0 || camera >= g.camera_count())
    throw Error("camera index " + std::to_string(camera) + " out of range");
  std::vector<std::vector<std::uint8_t>> tiles(static_cast<std::size_t>(grid_.count()));
  for (int t = 0; t < grid_.count(); ++t) {
    const std::span<const std::uint8_t> bytes = source.tile_bytes(camera, t);
    tiles[static_cast<std::size_t>(t)].assign(bytes.begin(), bytes.end());
  }
  append(camera, std::move(tiles));
}

void DatasetWriter::append(int camera, std::vector<std::vector<std::uint8_t>> tiles) {
  std::lock_guard lock(mutex_);
  if (present_[static_cast<std::size_t>(camera)])
    throw Error("camera " + std::to_string(camera) + " added twice");
  if (is_part_ && !part_.contains(camera)) {
    throw Error("camera " + std::to_string(camera) + " is outside the part's cameras [" +
                std::to_string(part_.first) + ", " + std::to_string(part_.end) + ")");
  }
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
  const CameraRange held = is_part_ ? part_ : CameraRange{0, g.camera_count()};
  for (int c = held.first; c < held.end; ++c) {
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
  if (is_part_) {
    // Every camera as the whole has it; those held are the same bytes.
    manifest.is_part = true;
    manifest.part_cameras = part_;
    manifest.whole_version = whole_version_;
    manifest.image_bytes = whole_image_bytes_;
    manifest.image_crcs = whole_image_crcs_;
  }
  write_file_atomic(directory_.staging() / kManifestFile, detail::to_json(manifest).dump(1) + "\n");
  directory_.commit();
}

void write_dataset_part(const Dataset& whole, CameraRange cameras, const fs::path& directory,
                        bool replace, const std::function<void()>& on_camera) {
  DatasetWriter writer(directory, whole.spec(), replace);
  writer.make_part_of(whole, cameras);
  for (int c = cameras.first; c < cameras.end; ++c) {
    writer.add_stored_image(whole, c);
    if (on_camera) on_camera();
  }
  writer.commit();
}

CameraRange split_range(const SlabGeometry& g, int parts, int index) {
  const int cameras = g.camera_count();
  if (parts < 2 || parts > cameras) {
    throw Error("cannot split " + std::to_string(cameras) + " cameras into " +
                std::to_string(parts) + " parts (2.." + std::to_string(cameras) + ")");
  }
  if (index < 1 || index > parts) {
    throw Error("part " + std::to_string(index) + " is not one of 1.." + std::to_string(parts));
  }
  const auto bound = [&](int i) {
    if (parts <= g.cameras_v) return i * g.cameras_v / parts * g.cameras_u;  // whole rows
    return static_cast<int>(static_cast<long long>(i) * cameras / parts);
  };
  return {bound(index - 1), bound(index)};
}

}  // namespace lf
