// A dataset decoded into memory as the renderer reads it.
#pragma once

#include <vector>

#include "common/image.h"
#include "dataset/dataset.h"
#include "render/light_field.h"

namespace lf {

struct DecodedLightField {
  SlabGeometry geometry;
  std::vector<Image> images;  // by camera index

  LightFieldView view() const {
    LightFieldView v{geometry, {}};
    v.images.reserve(images.size());
    for (const Image& image : images) v.images.push_back(image.pixels.data());
    return v;
  }
};

// Decodes every image, `threads` at a time.
DecodedLightField decode_all(const Dataset& dataset, int threads);

}  // namespace lf
