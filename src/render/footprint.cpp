#include "render/footprint.h"

#include <algorithm>
#include <array>

#include "render/kernel.h"

namespace lf {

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

int Footprint::image_count() const { return static_cast<int>(images().size()); }

int Footprint::tile_count() const {
  return static_cast<int>(std::count_if(flags_.begin(), flags_.end(), [](std::uint8_t f) { return f != 0; }));
}

Footprint compute_footprint(const SlabGeometry& g, const Viewer& viewer, Scheme scheme, int tile_size) {
  validate(g);
  validate(g, viewer);
  const TileGrid grid(g.image_width, g.image_height, tile_size);
  Footprint footprint(g.camera_count(), grid);
  // Tile column of each pixel column and tile row of each pixel row, to avoid a division per tap.
  std::vector<int> tile_column(static_cast<std::size_t>(g.image_width));
  std::vector<int> tile_row(static_cast<std::size_t>(g.image_height));
  for (int x = 0; x < g.image_width; ++x) tile_column[static_cast<std::size_t>(x)] = x / tile_size;
  for (int y = 0; y < g.image_height; ++y) tile_row[static_cast<std::size_t>(y)] = (y / tile_size) * grid.tiles_x();
  // Neighbouring pixels nearly always read the same cameras and tiles: a pixel whose taps land in
  // the same (camera, tile) cells as the previous covered pixel's adds nothing, and is skipped.
  std::array<int, 8> last{};
  last.fill(-1);
  detail::for_each_covered_pixel(
      detail::make_frame_plan(g, viewer), scheme,
      [&](const detail::AxisTaps& u, const detail::AxisTaps& v, const detail::AxisTaps& s, const detail::AxisTaps& t) {
        const auto at = [](const detail::AxisTaps& a, int i) { return a.index[i < a.count ? i : 0]; };
        const std::array<int, 8> cells = {at(u, 0), at(u, 1), at(v, 0), at(v, 1),
                                          tile_column[static_cast<std::size_t>(at(s, 0))],
                                          tile_column[static_cast<std::size_t>(at(s, 1))],
                                          tile_row[static_cast<std::size_t>(at(t, 0))],
                                          tile_row[static_cast<std::size_t>(at(t, 1))]};
        if (cells == last) return;
        last = cells;
        for (int iv = 0; iv < v.count; ++iv) {
          for (int iu = 0; iu < u.count; ++iu) {
            const int camera = v.index[iv] * g.cameras_u + u.index[iu];
            for (int it = 0; it < t.count; ++it) {
              for (int is = 0; is < s.count; ++is) {
                footprint.add(camera, tile_row[static_cast<std::size_t>(t.index[it])] +
                                          tile_column[static_cast<std::size_t>(s.index[is])]);
              }
            }
          }
        }
      });
  return footprint;
}

}  // namespace lf
