// Internal to src/server: the decoded tiles of every served light field, one copy shared by all
// event loops, within one bound in bytes (--cache-bytes), without a lock anywhere.
//
// How it stays lock-free, and why no loop ever reads freed memory:
//
// - Slots. Every tile of every dataset has a slot: an atomic pointer to its decoded pixels
//   (grid.rect(tile) RGB8, rows of the tile's width), null while not decoded. A loop that finds
//   a slot null decodes the tile into a buffer of its own, then publishes it with one
//   compare-exchange (release); when another loop published first, it frees its own and takes
//   the winner's. Readers only load (acquire). A published tile is never written again.
// - Bytes. One counter holds every decoded byte the store owns: published tiles, tiles being
//   decoded, tiles evicted but not yet freed, whole light fields. A loop reserves a tile's bytes
//   before decoding it, evicting first if they do not fit. When nothing can be evicted it takes
//   them anyway: the store then exceeds its capacity by what the frames in progress hold, that
//   is, the tiles used since the oldest frame still in progress on any loop began (one frame's
//   footprint larger than the store; or loops whose frames overlap, each reading while the other
//   is mid-frame), and evicted tiles not yet freed; the next frame after those end evicts again.
// - Readers. Each loop is a reader with an announced epoch: it enters (stores the store's epoch,
//   seq_cst) before its first slot load of a job, and leaves (stores 0, release) at the end of
//   the job, between turns of its loop: a quiescent state. Before taking a tile's pointer it
//   raises the slot's use stamp to its epoch (a seq_cst read, and a compare-exchange when the
//   stamp is older). Each job that reads tiles takes a new epoch (one fetch-add per frame), so a
//   stamp tells which frames used the tile; frames of a light field held whole touch no tile.
// - Eviction (a clock hand over all slots, a second chance for tiles used since the last sweep).
//   An evictor advances the epoch, takes a slot whose stamp is older than every reader's epoch
//   (no frame in progress uses it), exchanges its pointer for null, then reads the stamp and the
//   readers again: if still no reader in progress has an epoch at or below the stamp, it frees the
//   buffer at once; otherwise it keeps it on its own list of retired buffers and frees it at a
//   later safe point, once every reader has left or entered after that stamp. Since a reader
//   stamps before it loads, and all of these are seq_cst, a reader that got the old pointer is
//   seen by the evictor's second look; one that loads after the exchange sees null (or a new
//   tile) and decodes its own.
// - Whole light fields (the fast path without a footprint): a dataset whose decoded images fit
//   in half the capacity (all such datasets together, too) is held whole once one loop has built
//   it between requests: a raster per camera, filled from the published tiles (decoding those
//   missing), then published with one release store. A whole's disparity maps (the
//   depth-corrected scheme's; render/depth_map.h) are built apart, on its first depth-corrected
//   frame, and published beside it (build_depth), so that datasets with depth maps cost nothing
//   more until a frame needs them. Wholes are never freed while the server
//   runs; once a whole is published, that dataset's tiles are evicted.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "codec/jpeg.h"
#include "common/image.h"
#include "dataset/dataset.h"
#include "render/light_field.h"

namespace lf::server {

class Catalog;

// A whole decoded light field: one raster per camera, and the view the renderer reads.
struct WholeLightField {
  DecodedLightField images;
  LightFieldView view;
};

// A whole's disparity maps, and its view with them (what depth-corrected frames read).
struct WholeDepth {
  std::vector<std::vector<float>> maps;
  LightFieldView view;
};
enum class DepthState {
  kReady,     // published
  kBusy,      // another loop is decoding them
  kTooLarge,  // they do not fit beside the wholes held (half the capacity for all of them)
  kFailed,    // a depth tile did not decode (build_depth threw, once)
};

class TileStore {
 public:
  // `readers`: how many loops read it, each with its own index 0..readers-1.
  TileStore(const Catalog& catalog, std::size_t capacity_bytes, int readers);
  ~TileStore();
  TileStore(const TileStore&) = delete;
  TileStore& operator=(const TileStore&) = delete;

  // Quiescent-state bracketing of one reader's job: pointers taken between enter() and leave()
  // stay valid until leave(). enter() is idempotent until leave().
  void enter(int reader);
  void leave(int reader);

  // The decoded tile (with enter() first), or null when it is not decoded. Marks it used.
  const std::uint8_t* find(int reader, int dataset, int camera, int tile);
  // Decodes a tile that find() did not have and publishes it; returns the published pixels
  // (this reader's, or those of a loop that published first). `decoded` is set when this
  // reader's own decode was published (a miss), cleared when it found another's.
  const std::uint8_t* decode(int reader, int dataset, int camera, int tile, JpegCodec& codec,
                             bool& decoded);

  // Wholes. whole() is null until one is published (no enter() needed: wholes are never freed).
  const WholeLightField* whole(int dataset) const {
    return datasets_[static_cast<std::size_t>(dataset)].whole.load(std::memory_order_acquire);
  }
  // Whether the dataset may be held whole: its decoded images take at most half the capacity.
  bool may_hold_whole(int dataset) const;
  // Claims the building of a dataset's whole for the calling loop: true once, for one loop, if
  // its bytes fit beside the wholes already held (at most half the capacity together).
  bool claim_whole(int dataset);
  // The claimer's work, a slice at a time: fills up to `max_tiles` more tiles of the whole being
  // built (decoding those no loop has decoded; `misses` counts them); publishes it when complete
  // and returns true.
  bool build_whole(int reader, int dataset, JpegCodec& codec, int max_tiles, std::uint64_t& misses);
  // The published whole's disparity maps, or null until built.
  const WholeDepth* depth(int dataset) const {
    return datasets_[static_cast<std::size_t>(dataset)].depth.load(std::memory_order_acquire);
  }
  // For a dataset with depth maps whose whole is published: decodes and publishes its disparity
  // maps on the calling loop if no loop has, and they fit beside the wholes held. Throws what a
  // depth tile that does not decode throws (the maps are then never built).
  DepthState build_depth(int reader, int dataset);

  std::size_t bytes() const { return bytes_.load(std::memory_order_relaxed); }
  std::size_t capacity() const { return capacity_; }
  // The most bytes() has been, since construction.
  std::size_t peak_bytes() const { return peak_.load(std::memory_order_relaxed); }
  std::uint64_t evictions() const { return evictions_.load(std::memory_order_relaxed); }

 private:
  struct Slot {
    std::atomic<std::uint8_t*> pixels{nullptr};
    std::atomic<std::uint64_t> used{0};       // the epoch of the last reader that took it
    std::atomic<std::uint8_t> referenced{0};  // used since the clock hand last passed
    std::uint32_t bytes = 0;
  };
  struct DatasetSlots {
    const Dataset* dataset = nullptr;
    std::size_t first = 0;  // its first slot
    std::size_t whole_bytes = 0;
    std::atomic<const WholeLightField*> whole{nullptr};
    std::atomic<bool> claimed{false};
    std::unique_ptr<WholeLightField> building;  // the claimer's, until published
    int next = 0;                               // the claimer's next tile (camera-major)
    std::size_t depth_bytes = 0;                // its disparity maps', 4 a pixel
    std::atomic<const WholeDepth*> depth{nullptr};
    std::atomic<bool> depth_claimed{false};
    std::atomic<bool> depth_too_large{false};
    std::atomic<bool> depth_failed{false};
  };
  struct Retired {
    std::uint8_t* pixels;
    std::uint32_t bytes;
    std::uint64_t stamp;  // its slot's use stamp after it was unpublished
  };
  struct alignas(64) Reader {
    std::atomic<std::uint64_t> epoch{0};  // 0: outside a job
    bool sweep_futile = false;            // this job's eviction found nothing to evict
    std::vector<Retired> retired;         // this reader's, freed at its safe points
  };

  Slot& slot(int dataset, int camera, int tile) {
    const DatasetSlots& d = datasets_[static_cast<std::size_t>(dataset)];
    return slots_[d.first + static_cast<std::size_t>(camera) * d.dataset->tile_grid().count() +
                  static_cast<std::size_t>(tile)];
  }
  // Takes n bytes of the capacity, making room first (tile_store.cpp says when it exceeds it).
  void add_bytes(int reader, std::size_t n);
  // Evicts until `incoming` more bytes fit (true), or nothing more can be evicted (false).
  bool make_room(std::size_t incoming, int reader);
  // True when no reader in a job has an epoch at or below `stamp`.
  bool unused_since(std::uint64_t stamp) const;
  // Unpublishes the slot's tile; frees it now or retires it to `reader`'s list.
  void evict(int reader, Slot& s);
  void reclaim(int reader);

  std::size_t capacity_;
  std::atomic<std::size_t> bytes_{0};
  std::atomic<std::size_t> peak_{0};
  std::atomic<std::size_t> whole_bytes_{0};  // reserved by claimed wholes
  std::atomic<std::uint64_t> epoch_{1};
  std::atomic<std::size_t> hand_{0};
  std::atomic<std::uint64_t> evictions_{0};
  std::size_t slot_count_ = 0;
  std::unique_ptr<Slot[]> slots_;
  std::vector<DatasetSlots> datasets_;
  std::vector<Reader> readers_;
};

}  // namespace lf::server
