// A dataset decoded into memory as the renderer reads it (render/light_field.h).
#pragma once

#include "dataset/dataset.h"
#include "render/light_field.h"

namespace lf {

// Decodes every image, `threads` at a time, and with them every depth map when the dataset has
// them, as the renderer reads them: disparity maps (render/depth_map.h).
DecodedLightField decode_all(const Dataset& dataset, int threads);

}  // namespace lf
