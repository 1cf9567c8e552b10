// The three transmission models (docs/client.md), as a client that explores one served light
// field frame by frame:
//   local     downloads the whole dataset once, then renders every frame itself;
//   remote    sends each viewpoint and receives the rendered framebuffer;
//   on-demand fetches only the tiles (or images) each frame's footprint needs, keeps them in an
//             LRU cache, prefetches the footprints of predicted viewpoints, and renders itself.
// All three produce the same pixels for the same viewpoint and scheme (with raw frames).
#pragma once

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <boost/asio/awaitable.hpp>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "client/connection.h"
#include "client/predict.h"
#include "client/tile_cache.h"
#include "client/tile_source.h"
#include "common/image.h"
#include "convert/convert.h"
#include "protocol/messages.h"
#include "render/depth_map.h"
#include "render/geometry.h"
#include "render/scheme.h"

namespace lf::client {

enum class Mode { kLocal, kRemote, kOnDemand };
Mode parse_mode(const std::string& text);  // local, remote, ondemand
std::string to_string(Mode mode);

// The dataset as the server describes it.
struct RemoteDataset {
  protocol::Metadata metadata;
  SlabGeometry geometry;
  TileGrid grid;  // as stored: one tile per image when untiled
};
RemoteDataset describe(const protocol::Metadata& metadata);

// Makes the source of stored parts for on-demand and local clients, once the dataset is known.
using TileSourceFactory = std::function<boost::asio::awaitable<std::unique_ptr<TileSource>>(
    Connection& connection, const RemoteDataset& dataset)>;

struct ModelOptions {
  std::string dataset;
  Scheme scheme = Scheme::kUVBilinear;
  // Remote frames: raw, or JPEG with a quality and subsampling.
  convert::FrameFormat frame;
  // On-demand: cache capacity in bytes of decoded pixels; 0 picks a default (see
  // default_cache_bytes).
  std::size_t cache_bytes = 0;
  PrefetchMode prefetch = PrefetchMode::kNone;
  int prefetch_horizon = 2;  // predicted frames whose footprints are prefetched
  int prefetch_limit =
      64;  // prefetch requests in flight at most: bounds how long one can delay a demand fetch
  std::chrono::milliseconds timeout{30000};
  // A local download still running at this time is abandoned (a bounded run's end).
  std::chrono::steady_clock::time_point deadline = std::chrono::steady_clock::time_point::max();
  // On-demand and local: where stored parts come from. Empty: over the model's connection, from
  // each part's holders when the dataset is partitioned (partitioned_tiles.h), else GET_IMAGE.
  // Local clients stream the dataset (GET_DATASET) only from a connection's sole holder; from
  // any other source they fetch it part by part.
  TileSourceFactory tiles;
};

// What one frame cost, split the way the thesis splits it.
struct FrameCost {
  double render_ms = 0;     // client CPU time (thread time): footprint, decoding, interpolation
  double transfer_ms = 0;   // waiting on the network, the server's own time taken out
  double queue_ms = 0;      // remote: the request's wait in the server's queue
  double server_ms = 0;     // remote: the server's cache, render and encode time
  double total_ms = 0;      // wall time from the frame's start to its pixels
  std::uint64_t bytes = 0;  // received for this frame
  int fetched = 0;          // on-demand: tiles (or images) fetched for this frame
  int cache_hits = 0;       // on-demand: footprint tiles found in the cache
  int prefetch_hits = 0;    // of those, the ones prefetch brought
};

// Thread CPU time, for render costs that mean something when many simulated clients share the
// machine's cores.
double thread_cpu_ms();

class Model {
 public:
  virtual ~Model() = default;
  // Once, before the first frame (local: the download). Returns its cost (zero for others).
  virtual boost::asio::awaitable<FrameCost> setup() = 0;
  // One frame; the pixels are left in `frame`.
  virtual boost::asio::awaitable<FrameCost> render_frame(const Viewer& viewer, Image& frame) = 0;
  // Ends the run (on-demand: prefetched tiles never used count as wasted).
  virtual void finish() {}
  virtual const CacheCounters* cache_counters() const { return nullptr; }
  // Received parts (tiles or images) whose data did not match the CRC-32 sent with them; each
  // failed its fetch (a demanded one failed its frame, a prefetched one was dropped).
  std::uint64_t checksum_errors() const { return checksum_errors_; }
  // Lost connections re-established: the model's own and those of its tile source.
  int reconnects() const {
    return connection_.reconnects() + (tiles_ != nullptr ? tiles_->reconnects() : 0);
  }
  const RemoteDataset& dataset() const { return dataset_; }
  // Closes the connections its tile source opened (not the model's own).
  void close() {
    if (tiles_) tiles_->close();
  }

 protected:
  Model(Connection& connection, ModelOptions options, RemoteDataset dataset,
        std::unique_ptr<TileSource> tiles)
      : connection_(connection),
        options_(std::move(options)),
        dataset_(std::move(dataset)),
        tiles_(std::move(tiles)) {}
  Connection& connection_;
  ModelOptions options_;
  RemoteDataset dataset_;
  std::unique_ptr<TileSource> tiles_;  // on-demand and local: where stored parts come from
  std::uint64_t checksum_errors_ = 0;
};

// Fetches the dataset's metadata over `connection` (open) and makes the model.
boost::asio::awaitable<std::unique_ptr<Model>> make_model(Mode mode, Connection& connection,
                                                          ModelOptions options);

// The on-demand cache's default size: three frames' footprints at the dataset's image size,
// seen from the thesis's default viewpoint, and at least 4 MiB. Coherent navigation reuses most
// of one frame's tiles in the next, so this hits on such paths and leaves room for prefetch,
// without holding the whole dataset (which would turn on-demand into local).
std::size_t default_cache_bytes(const RemoteDataset& dataset, Scheme scheme);

// The disparities the dataset's depth maps hold, as the server describes them; throws lf::Error,
// saying how to get them, for a dataset without depth maps.
DisparityRange depth_range(const RemoteDataset& dataset);

}  // namespace lf::client
