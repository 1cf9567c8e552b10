#include <algorithm>

#include "codec/depth_tile.h"
#include "dataset/dataset.h"
#include "dataset/manifest.h"
#include "dataset/pack_file.h"

namespace lf {
namespace fs = std::filesystem;

DatasetWriter::DatasetWriter(fs::path directory, DatasetSpec spec, bool replace)
    : spec_(std::move(spec)),
      grid_((validate(spec_), spec_.tile_grid())),
      directory_(std::move(directory), replace) {
  const int count = spec_.geometry.camera_count();
  const auto make_store = [&](Store& store, const char* file) {
    store.pack =
        std::make_unique<detail::PackWriter>(directory_.staging() / file, count, grid_.count());
    store.present.assign(static_cast<std::size_t>(count), 0);
    store.crcs.assign(static_cast<std::size_t>(count), 0);
  };
  make_store(images_, kPackFile);
  if (spec_.depth) make_store(depth_, kDepthPackFile);
}

DatasetWriter::~DatasetWriter() = default;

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
  append(images_, "image", camera, tiles);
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
  append(images_, "image", camera, tiles);
}

void DatasetWriter::make_part_of(const Dataset& whole, CameraRange cameras) {
  std::lock_guard lock(mutex_);
  const SlabGeometry& g = spec_.geometry;
  if (whole.is_part()) throw Error("dataset " + whole.name() + " is already a part of another");
  if (cameras.first < 0 || cameras.first >= cameras.end || cameras.end > g.camera_count()) {
    throw Error("cameras [" + std::to_string(cameras.first) + ", " + std::to_string(cameras.end) +
                ") are not a part of the " + std::to_string(g.camera_count()) + " cameras");
  }
  if (whole.has_depth() != spec_.depth) {
    throw Error(std::string("a part's spec must be its whole's: dataset ") + whole.name() +
                (whole.has_depth() ? " has" : " has no") + " depth maps");
  }
  const auto added = [](const Store& store) {
    return std::find(store.present.begin(), store.present.end(), 1) != store.present.end();
  };
  if (added(images_) || added(depth_)) throw Error("make_part_of() after an image was added");
  is_part_ = true;
  part_ = cameras;
  whole_version_ = whole.version();
  const auto count = static_cast<std::size_t>(g.camera_count());
  whole_image_bytes_.resize(count);
  whole_image_crcs_.resize(count);
  for (int c = 0; c < g.camera_count(); ++c) {
    whole_image_bytes_[static_cast<std::size_t>(c)] = whole.image_stored_bytes(c);
    whole_image_crcs_[static_cast<std::size_t>(c)] = whole.image_crc(c);
  }
  if (spec_.depth) {
    whole_depth_bytes_.resize(count);
    whole_depth_crcs_.resize(count);
    for (int c = 0; c < g.camera_count(); ++c) {
      whole_depth_bytes_[static_cast<std::size_t>(c)] = whole.depth_stored_bytes(c);
      whole_depth_crcs_[static_cast<std::size_t>(c)] = whole.depth_crc(c);
    }
    // A part's range is its whole's, so that every part of one dataset says the same.
    depth_disparities_ = whole.depth_disparity_range();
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
  append(images_, "image", camera, tiles);
}

void DatasetWriter::add_depth(int camera, std::span<const float> depth) {
  const SlabGeometry& g = spec_.geometry;
  if (!spec_.depth) {
    throw Error(
        "a depth map was added to a dataset written without depth maps "
        "(DatasetSpec::depth is not set)");
  }
  if (camera < 0 || camera >= g.camera_count())
    throw Error("camera index " + std::to_string(camera) + " out of range");
  const auto width = static_cast<std::size_t>(g.image_width);
  const std::size_t pixels = width * static_cast<std::size_t>(g.image_height);
  const std::string name = detail::camera_name(g, camera);
  if (depth.size() != pixels) {
    throw Error("depth map of " + name + " has " + std::to_string(depth.size()) +
                " values, the dataset's images have " + std::to_string(pixels) + " pixels (" +
                std::to_string(g.image_width) + "x" + std::to_string(g.image_height) + ")");
  }
  for (std::size_t i = 0; i < pixels; ++i) {
    if (!(depth[i] > 0)) {  // NaN, zero, negative (-infinity too)
      throw Error("depth map of " + name + ": " + std::to_string(depth[i]) + " at pixel (" +
                  std::to_string(i % width) + ", " + std::to_string(i / width) +
                  ") is not a depth in front of the cameras (a positive distance, or +infinity "
                  "where the ray meets nothing)");
    }
  }
  // The range of the map as the renderer reads it, and the tiles deflated, outside the lock, on
  // the caller's thread.
  const std::vector<float> disparities = disparity_map_from_depth(g, depth);
  const auto [low, high] = std::minmax_element(disparities.begin(), disparities.end());
  const DisparityRange range{*low, *high};
  std::vector<std::vector<std::uint8_t>> tiles(static_cast<std::size_t>(grid_.count()));
  for (int t = 0; t < grid_.count(); ++t) {
    const TileRect r = grid_.rect(t);
    tiles[static_cast<std::size_t>(t)] = encode_depth_tile(
        depth.data() + static_cast<std::size_t>(r.y) * width + r.x, r.width, r.height, width);
  }
  append(depth_, "depth map", camera, tiles, range);
}

void DatasetWriter::add_stored_depth(const Dataset& source, int camera) {
  const SlabGeometry& g = spec_.geometry;
  const SlabGeometry& sg = source.geometry();
  if (!spec_.depth) {
    throw Error(
        "a depth map was added to a dataset written without depth maps "
        "(DatasetSpec::depth is not set)");
  }
  if (!source.has_depth()) throw Error("dataset " + source.name() + " has no depth maps");
  if (source.spec().tile_size != spec_.tile_size || sg.cameras_u != g.cameras_u ||
      sg.cameras_v != g.cameras_v || sg.image_width != g.image_width ||
      sg.image_height != g.image_height) {
    throw Error("dataset " + source.name() +
                " stores depth maps in other tiles than the one being written");
  }
  if (camera < 0 || camera >= g.camera_count())
    throw Error("camera index " + std::to_string(camera) + " out of range");
  std::vector<std::vector<std::uint8_t>> tiles(static_cast<std::size_t>(grid_.count()));
  for (int t = 0; t < grid_.count(); ++t) {
    const std::span<const std::uint8_t> bytes = source.depth_tile_bytes(camera, t);
    tiles[static_cast<std::size_t>(t)].assign(bytes.begin(), bytes.end());
  }
  append(depth_, "depth map", camera, tiles, source.depth_disparity_range());
}

void DatasetWriter::append(Store& store, const char* what, int camera,
                           const std::vector<std::vector<std::uint8_t>>& tiles,
                           std::optional<DisparityRange> disparities) {
  std::lock_guard lock(mutex_);
  if (store.present[static_cast<std::size_t>(camera)])
    throw Error(std::string(what) + " of camera " + std::to_string(camera) + " added twice");
  if (is_part_ && !part_.contains(camera)) {
    throw Error("camera " + std::to_string(camera) + " is outside the part's cameras [" +
                std::to_string(part_.first) + ", " + std::to_string(part_.end) + ")");
  }
  store.crcs[static_cast<std::size_t>(camera)] = store.pack->append(camera, tiles);
  store.present[static_cast<std::size_t>(camera)] = 1;
  if (disparities) {
    depth_disparities_ = depth_disparities_
                             ? DisparityRange{std::min(depth_disparities_->low, disparities->low),
                                              std::max(depth_disparities_->high, disparities->high)}
                             : *disparities;
  }
}

void DatasetWriter::commit() {
  std::lock_guard lock(mutex_);
  const SlabGeometry& g = spec_.geometry;
  const CameraRange held = is_part_ ? part_ : CameraRange{0, g.camera_count()};
  for (int c = held.first; c < held.end; ++c) {
    if (!images_.present[static_cast<std::size_t>(c)]) {
      throw Error("dataset is incomplete: " + detail::camera_name(g, c) + " has no image");
    }
    if (spec_.depth && !depth_.present[static_cast<std::size_t>(c)]) {
      throw Error("dataset is incomplete: " + detail::camera_name(g, c) +
                  " has no depth map (the dataset's spec says it has depth maps)");
    }
  }

  detail::Manifest manifest;
  manifest.spec = spec_;
  manifest.pack_bytes = images_.pack->finish();
  manifest.image_crcs = images_.crcs;
  manifest.image_bytes.resize(images_.crcs.size());
  for (int c = 0; c < g.camera_count(); ++c)
    manifest.image_bytes[static_cast<std::size_t>(c)] = images_.pack->image_bytes(c);
  if (spec_.depth) {
    manifest.depth_pack_bytes = depth_.pack->finish();
    manifest.depth_crcs = depth_.crcs;
    manifest.depth_bytes.resize(depth_.crcs.size());
    for (int c = 0; c < g.camera_count(); ++c)
      manifest.depth_bytes[static_cast<std::size_t>(c)] = depth_.pack->image_bytes(c);
    manifest.depth_disparities = depth_disparities_.value_or(DisparityRange{});
  }
  if (is_part_) {
    // Every camera as the whole has it; those held are the same bytes.
    manifest.is_part = true;
    manifest.part_cameras = part_;
    manifest.whole_version = whole_version_;
    manifest.image_bytes = whole_image_bytes_;
    manifest.image_crcs = whole_image_crcs_;
    manifest.depth_bytes = whole_depth_bytes_;
    manifest.depth_crcs = whole_depth_crcs_;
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
    if (whole.has_depth()) writer.add_stored_depth(whole, c);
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
