#include "dataset/decoded.h"

#include "common/parallel.h"

namespace lf {

DecodedLightField decode_all(const Dataset& dataset, int threads) {
  DecodedLightField out;
  out.geometry = dataset.geometry();
  out.images.resize(static_cast<std::size_t>(out.geometry.camera_count()));
  parallel_for(out.geometry.camera_count(), threads, [&](int camera) {
    thread_local JpegCodec codec;
    dataset.decode_image(camera, out.images[static_cast<std::size_t>(camera)], codec);
  });
  return out;
}

}  // namespace lf
