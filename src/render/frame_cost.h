// What one frame of the fast path moves through memory: the output pixels it writes and the camera
// samples it reads. Counted with the renderer's own per-pixel decisions (render/kernel.h), as the
// footprint is, so a benchmark's bandwidth figure counts exactly the bytes the kernel touches.
#pragma once

#include <cstdint>

#include "render/geometry.h"
#include "render/scheme.h"

namespace lf {

struct FrameCost {
  std::uint64_t pixels = 0;   // output pixels, every one written (3 bytes)
  std::uint64_t covered = 0;  // pixels whose ray meets the slab; the others get the background
  std::uint64_t samples = 0;  // camera pixels read with non-zero weight (3 bytes each); at most
                              // that for the depth-corrected scheme, which also reads its maps
};

// Throws lf::Error for an invalid geometry or viewer.
FrameCost frame_cost(const SlabGeometry& geometry, const Viewer& viewer, Scheme scheme);

}  // namespace lf
