#include "server/tile_store.h"

#include <algorithm>

#include "render/depth_map.h"
#include "server/catalog.h"

namespace lf::server {

namespace {

constexpr auto kSeqCst = std::memory_order_seq_cst;
constexpr auto kRelaxed = std::memory_order_relaxed;

std::size_t decoded_bytes(const Dataset& d) {
  return static_cast<std::size_t>(d.geometry().camera_count()) * d.geometry().image_bytes();
}

// Its disparity maps' bytes, 0 without depth.
std::size_t depth_bytes(const Dataset& d) {
  const SlabGeometry& g = d.geometry();
  return d.has_depth() ? static_cast<std::size_t>(g.camera_count()) * g.image_width *
                             g.image_height * sizeof(float)
                       : 0;
}

void raise_to(std::atomic<std::size_t>& peak, std::size_t value) {
  std::size_t seen = peak.load(kRelaxed);
  while (seen < value && !peak.compare_exchange_weak(seen, value, kRelaxed)) {
  }
}

}  // namespace

TileStore::TileStore(const Catalog& catalog, std::size_t capacity_bytes, int readers)
    : capacity_(capacity_bytes),
      datasets_(catalog.entries().size()),
      readers_(static_cast<std::size_t>(std::max(1, readers))) {
  for (std::size_t i = 0; i < datasets_.size(); ++i) {
    const Dataset& d = *catalog.entries()[i].dataset;
    datasets_[i].dataset = &d;
    datasets_[i].first = slot_count_;
    datasets_[i].whole_bytes = decoded_bytes(d);
    datasets_[i].depth_bytes = depth_bytes(d);
    slot_count_ += static_cast<std::size_t>(d.geometry().camera_count()) * d.tile_grid().count();
  }
  slots_ = std::make_unique<Slot[]>(slot_count_);
  for (const DatasetSlots& d : datasets_) {
    const TileGrid& grid = d.dataset->tile_grid();
    for (int camera = 0; camera < d.dataset->geometry().camera_count(); ++camera) {
      for (int tile = 0; tile < grid.count(); ++tile) {
        const TileRect r = grid.rect(tile);
        slots_[d.first + static_cast<std::size_t>(camera) * grid.count() +
               static_cast<std::size_t>(tile)]
            .bytes = static_cast<std::uint32_t>(r.width * r.height * 3);
      }
    }
  }
}

TileStore::~TileStore() {
  for (std::size_t i = 0; i < slot_count_; ++i) delete[] slots_[i].pixels.load(kRelaxed);
  for (Reader& r : readers_) {
    for (const Retired& t : r.retired) delete[] t.pixels;
  }
  for (DatasetSlots& d : datasets_) {
    delete d.whole.load(kRelaxed);
    delete d.depth.load(kRelaxed);
  }
}

// ---- Readers ----------------------------------------------------------------------------------

void TileStore::enter(int reader) {
  Reader& r = readers_[static_cast<std::size_t>(reader)];
  if (r.epoch.load(kRelaxed) != 0) return;
  // Each job that reads tiles gets an epoch of its own, so that eviction can tell the tiles of
  // the frames in progress from those of frames before (with one epoch shared by many frames,
  // a frame in progress would protect all of their tiles).
  const std::uint64_t e = epoch_.fetch_add(1, kSeqCst) + 1;
  r.sweep_futile = false;
  r.epoch.store(e, kSeqCst);
}

void TileStore::leave(int reader) {
  Reader& r = readers_[static_cast<std::size_t>(reader)];
  if (r.epoch.load(kRelaxed) == 0) return;
  r.epoch.store(0, std::memory_order_release);
  if (!r.retired.empty()) reclaim(reader);
}

const std::uint8_t* TileStore::find(int reader, int dataset, int camera, int tile) {
  Slot& s = slot(dataset, camera, tile);
  const std::uint64_t e = readers_[static_cast<std::size_t>(reader)].epoch.load(kRelaxed);
  // The stamp first, then the pointer: an evictor that unpublished the pointer after this load
  // sees the stamp (tile_store.h).
  std::uint64_t used = s.used.load(kSeqCst);
  while (used < e && !s.used.compare_exchange_weak(used, e, kSeqCst)) {
  }
  std::uint8_t* pixels = s.pixels.load(kSeqCst);
  if (pixels != nullptr && s.referenced.load(kRelaxed) == 0) s.referenced.store(1, kRelaxed);
  return pixels;
}

const std::uint8_t* TileStore::decode(int reader, int dataset, int camera, int tile,
                                      JpegCodec& codec, bool& decoded) {
  Slot& s = slot(dataset, camera, tile);
  const Dataset& d = *datasets_[static_cast<std::size_t>(dataset)].dataset;
  add_bytes(reader, s.bytes);
  std::unique_ptr<std::uint8_t[]> own;
  try {
    own = std::make_unique_for_overwrite<std::uint8_t[]>(s.bytes);
    d.decode_tile_to(camera, tile, own.get(),
                     static_cast<std::size_t>(d.tile_grid().rect(tile).width) * 3, codec);
  } catch (...) {
    bytes_.fetch_sub(s.bytes, kRelaxed);
    throw;
  }
  // Published with release, so a reader's acquire (seq_cst) load sees the pixels written.
  std::uint8_t* expected = nullptr;
  if (s.pixels.compare_exchange_strong(expected, own.get(), kSeqCst)) {
    decoded = true;
    s.referenced.store(1, kRelaxed);
    return own.release();
  }
  // Another loop published it first: take theirs (it is stamped: find() ran before).
  bytes_.fetch_sub(s.bytes, kRelaxed);
  decoded = false;
  return expected;
}

// ---- Bytes and eviction -----------------------------------------------------------------------

void TileStore::add_bytes(int reader, std::size_t n) {
  // Reserved while it fits; otherwise room is made, and when nothing more can be evicted (every
  // tile left is used by a frame in progress) the bytes are taken anyway: the one case in which
  // the store exceeds its capacity.
  // A sweep that found nothing to evict finds nothing again until this reader's next job (what
  // protects the tiles left is the frames in progress, this one among them), so it is not
  // repeated for every tile of a frame larger than the store.
  Reader& r = readers_[static_cast<std::size_t>(reader)];
  for (int attempt = 0;; ++attempt) {
    std::size_t b = bytes_.load(kRelaxed);
    while (b + n <= capacity_) {
      if (bytes_.compare_exchange_weak(b, b + n, kRelaxed)) {
        raise_to(peak_, b + n);
        return;
      }
    }
    if (attempt == 1 || r.sweep_futile) break;
    if (!make_room(n, reader)) r.sweep_futile = r.epoch.load(kRelaxed) != 0;
  }
  raise_to(peak_, bytes_.fetch_add(n, kRelaxed) + n);
}

bool TileStore::unused_since(std::uint64_t stamp) const {
  for (const Reader& r : readers_) {
    const std::uint64_t e = r.epoch.load(kSeqCst);
    if (e != 0 && e <= stamp) return false;
  }
  return true;
}

void TileStore::evict(int reader, Slot& s) {
  std::uint8_t* pixels = s.pixels.exchange(nullptr, kSeqCst);
  if (pixels == nullptr) return;  // another evictor took it
  evictions_.fetch_add(1, kRelaxed);
  const std::uint64_t stamp = s.used.load(kSeqCst);
  if (unused_since(stamp)) {
    delete[] pixels;
    bytes_.fetch_sub(s.bytes, kRelaxed);
    return;
  }
  readers_[static_cast<std::size_t>(reader)].retired.push_back({pixels, s.bytes, stamp});
}

void TileStore::reclaim(int reader) {
  std::vector<Retired>& retired = readers_[static_cast<std::size_t>(reader)].retired;
  std::erase_if(retired, [this](const Retired& t) {
    if (!unused_since(t.stamp)) return false;
    delete[] t.pixels;
    bytes_.fetch_sub(t.bytes, kRelaxed);
    return true;
  });
}

bool TileStore::make_room(std::size_t incoming, int reader) {
  reclaim(reader);
  // A clock hand over every slot: a tile used since the hand last passed gets a second chance,
  // one used by a frame in progress (its stamp not older than some reader's epoch) is skipped.
  epoch_.fetch_add(1, kSeqCst);
  const std::size_t steps = 2 * slot_count_;
  for (std::size_t i = 0; i < steps && bytes_.load(kRelaxed) + incoming > capacity_; ++i) {
    Slot& s = slots_[hand_.fetch_add(1, kRelaxed) % slot_count_];
    if (s.pixels.load(kRelaxed) == nullptr) continue;
    if (s.referenced.load(kRelaxed) != 0) {
      s.referenced.store(0, kRelaxed);
      continue;
    }
    if (!unused_since(s.used.load(kSeqCst))) continue;
    evict(reader, s);
  }
  return bytes_.load(kRelaxed) + incoming <= capacity_;
}

// ---- Wholes -----------------------------------------------------------------------------------

bool TileStore::may_hold_whole(int dataset) const {
  return datasets_[static_cast<std::size_t>(dataset)].whole_bytes <= capacity_ / 2;
}

bool TileStore::claim_whole(int dataset) {
  DatasetSlots& d = datasets_[static_cast<std::size_t>(dataset)];
  if (!may_hold_whole(dataset) || d.claimed.load(kRelaxed) || d.claimed.exchange(true, kSeqCst))
    return false;
  std::size_t held = whole_bytes_.load(kRelaxed);
  do {
    if (held + d.whole_bytes > capacity_ / 2) return false;  // claimed for good: never built
  } while (!whole_bytes_.compare_exchange_weak(held, held + d.whole_bytes, kRelaxed));
  return true;
}

bool TileStore::build_whole(int reader, int dataset, JpegCodec& codec, int max_tiles,
                            std::uint64_t& misses) {
  DatasetSlots& d = datasets_[static_cast<std::size_t>(dataset)];
  const Dataset& ds = *d.dataset;
  const SlabGeometry& g = ds.geometry();
  const TileGrid& grid = ds.tile_grid();
  if (d.whole.load(kRelaxed) != nullptr || (!d.building && d.next > 0)) return true;
  if (!d.building) {
    add_bytes(reader, d.whole_bytes);
    d.building = std::make_unique<WholeLightField>();
    d.building->images.geometry = g;
    d.building->images.images.assign(static_cast<std::size_t>(g.camera_count()),
                                     Image(g.image_width, g.image_height));
  }
  enter(reader);
  const int total = g.camera_count() * grid.count();
  const std::size_t pitch = static_cast<std::size_t>(g.image_width) * 3;
  for (int n = 0; n < max_tiles && d.next < total; ++n, ++d.next) {
    const int camera = d.next / grid.count(), tile = d.next % grid.count();
    const std::uint8_t* pixels = find(reader, dataset, camera, tile);
    if (pixels == nullptr) {
      bool decoded = false;
      try {
        pixels = decode(reader, dataset, camera, tile, codec, decoded);
      } catch (...) {
        // A tile that cannot be decoded: no whole for this dataset (it stays claimed, so no loop
        // tries again), and its bytes are given back.
        d.building.reset();
        bytes_.fetch_sub(d.whole_bytes, kRelaxed);
        whole_bytes_.fetch_sub(d.whole_bytes, kRelaxed);
        throw;
      }
      if (decoded) ++misses;
    }
    const TileRect r = grid.rect(tile);
    const std::size_t row = static_cast<std::size_t>(r.width) * 3;
    std::uint8_t* to = d.building->images.images[static_cast<std::size_t>(camera)].pixels.data() +
                       static_cast<std::size_t>(r.y) * pitch + static_cast<std::size_t>(r.x) * 3;
    for (int y = 0; y < r.height; ++y)
      std::copy_n(pixels + static_cast<std::size_t>(y) * row, row, to + y * pitch);
  }
  if (d.next < total) return false;
  d.building->view = d.building->images.view();
  d.whole.store(d.building.release(), std::memory_order_release);
  // The dataset's frames read the whole from now on: its tiles make room for others'.
  for (std::size_t i = d.first; i < d.first + static_cast<std::size_t>(total); ++i)
    evict(reader, slots_[i]);
  return true;
}

DepthState TileStore::build_depth(int reader, int dataset) {
  DatasetSlots& d = datasets_[static_cast<std::size_t>(dataset)];
  if (d.depth.load(std::memory_order_acquire) != nullptr) return DepthState::kReady;
  const auto settled = [&d] {
    if (d.depth_too_large.load(kRelaxed)) return DepthState::kTooLarge;
    if (d.depth_failed.load(kRelaxed)) return DepthState::kFailed;
    return DepthState::kBusy;
  };
  if (d.depth_claimed.exchange(true, kSeqCst)) {
    return d.depth.load(std::memory_order_acquire) != nullptr ? DepthState::kReady : settled();
  }
  // Beside the wholes, within the same half of the capacity.
  std::size_t held = whole_bytes_.load(kRelaxed);
  do {
    if (held + d.depth_bytes > capacity_ / 2) {
      d.depth_too_large.store(true, kRelaxed);
      return DepthState::kTooLarge;
    }
  } while (!whole_bytes_.compare_exchange_weak(held, held + d.depth_bytes, kRelaxed));
  add_bytes(reader, d.depth_bytes);
  const WholeLightField& whole = *d.whole.load(std::memory_order_acquire);
  const Dataset& ds = *d.dataset;
  auto built = std::make_unique<WholeDepth>();
  try {
    std::vector<float> depth;
    for (int camera = 0; camera < ds.geometry().camera_count(); ++camera) {
      ds.decode_depth(camera, depth);
      built->maps.push_back(disparity_map_from_depth(ds.geometry(), depth));
    }
  } catch (...) {
    // A depth tile that does not decode: no maps for this dataset (claimed for good), bytes back.
    bytes_.fetch_sub(d.depth_bytes, kRelaxed);
    whole_bytes_.fetch_sub(d.depth_bytes, kRelaxed);
    d.depth_failed.store(true, kRelaxed);
    throw;
  }
  built->view = whole.view;
  for (const std::vector<float>& map : built->maps) built->view.disparities.push_back(map.data());
  d.depth.store(built.release(), std::memory_order_release);
  return DepthState::kReady;
}

}  // namespace lf::server
