#include "render/footprint.h"

#include <algorithm>
#include <array>

#include "render/kernel.h"
#include "render/loops.h"

namespace lf {

void Footprint::reset(int cameras, TileGrid grid) {
  grid_ = grid;
  cameras_ = cameras;
  flags_.assign(static_cast<std::size_t>(cameras) * grid.count(), 0);
}

void Footprint::add(const Footprint& other) {
  if (other.cameras_ != cameras_ || other.grid_.count() != grid_.count() ||
      other.grid_.tile_size() != grid_.tile_size()) {
    throw Error("footprints with different tile grids cannot be merged");
  }
  for (std::size_t i = 0; i < flags_.size(); ++i) flags_[i] |= other.flags_[i];
}

bool Footprint::contains_image(int camera) const {
  const auto first = flags_.begin() + static_cast<std::ptrdiff_t>(index(camera, 0));
  return std::any_of(first, first + grid_.count(), [](std::uint8_t f) { return f != 0; });
}

std::vector<int> Footprint::images() const {
  std::vector<int> out;
  for (int c = 0; c < cameras_; ++c) {
    if (contains_image(c)) out.push_back(c);
  }
  return out;
}

std::vector<TileId> Footprint::tiles() const {
  std::vector<TileId> out;
  for (int c = 0; c < cameras_; ++c) {
    for (int t = 0; t < grid_.count(); ++t) {
      if (contains(c, t)) out.push_back({c, t});
    }
  }
  return out;
}

int Footprint::image_count() const {
  return static_cast<int>(images().size());
}

int Footprint::tile_count() const {
  return static_cast<int>(
      std::count_if(flags_.begin(), flags_.end(), [](std::uint8_t f) { return f != 0; }));
}

Footprint compute_footprint(const SlabGeometry& g, const Viewer& viewer, Scheme scheme,
                            int tile_size) {
  Footprint footprint;
  compute_footprint(g, viewer, scheme, tile_size, footprint);
  return footprint;
}

void compute_footprint(const SlabGeometry& g, const Viewer& viewer, Scheme scheme, int tile_size,
                       Footprint& footprint) {
  validate(g);
  validate(g, viewer);
  const TileGrid grid(g.image_width, g.image_height, tile_size);
  footprint.reset(g.camera_count(), grid);
  // Tile column of each pixel column and tile row of each pixel row, to avoid a division per tap;
  // kept per thread, so that a thread computing footprints allocates them once.
  thread_local std::vector<int> tile_column, tile_row;
  tile_column.resize(static_cast<std::size_t>(g.image_width));
  tile_row.resize(static_cast<std::size_t>(g.image_height));
  for (int x = 0; x < g.image_width; ++x) tile_column[static_cast<std::size_t>(x)] = x / tile_size;
  for (int y = 0; y < g.image_height; ++y)
    tile_row[static_cast<std::size_t>(y)] = (y / tile_size) * grid.tiles_x();
  const detail::FramePlan plan = detail::make_frame_plan(g, viewer);
  detail::dispatch_scheme(scheme, [&]<Scheme S>() {
    constexpr bool kUvLinear = bilinear_in_uv(S);
    constexpr bool kStLinear = bilinear_in_st(S);
    // The renderer's own taps, computed by the loops of its instruction set (any set gives the
    // same taps; this one is the fastest) and read straight from their arrays. Neighbouring
    // pixels nearly always fall in the same cameras and tiles: a pixel whose cells equal the
    // previous covered pixel's adds nothing and costs only the comparison.
    const detail::ChunkTapsFunction taps = detail::chunk_loops(S).taps;
    detail::ChunkTaps t;
    std::array<int, 8> last{};
    last.fill(-1);
    for (int y = 0; y < plan.height; ++y) {
      const detail::RowForms forms = detail::row_forms(plan, y, S);
      for (int x0 = 0; x0 < plan.width; x0 += detail::kChunk) {
        const int n = std::min(detail::kChunk, plan.width - x0);
        taps(plan, forms, x0, n, t);
        for (int i = 0; i < n; ++i) {
          if (!t.inside[i]) continue;
          // A linear axis with one tap has both indices equal (and weight 0); a nearest one has
          // one.
          const int u1 = kUvLinear ? t.u1[i] : t.u0[i], v1 = kUvLinear ? t.v1[i] : t.v0[i];
          const int s1 = kStLinear ? t.s1[i] : t.s0[i], t1 = kStLinear ? t.t1[i] : t.t0[i];
          const std::array<int, 8> cells = {t.u0[i],
                                            u1,
                                            t.v0[i],
                                            v1,
                                            tile_column[static_cast<std::size_t>(t.s0[i])],
                                            tile_column[static_cast<std::size_t>(s1)],
                                            tile_row[static_cast<std::size_t>(t.t0[i])],
                                            tile_row[static_cast<std::size_t>(t1)]};
          if (cells == last) continue;
          last = cells;
          for (const int v : {cells[2], cells[3]}) {
            for (const int u : {cells[0], cells[1]}) {
              const int camera = v * g.cameras_u + u;
              for (const int row : {cells[6], cells[7]}) {
                for (const int column : {cells[4], cells[5]}) footprint.add(camera, row + column);
              }
            }
          }
        }
      }
    }
  });
}

}  // namespace lf
