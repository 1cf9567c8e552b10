#include "dataset/decoded.h"

#include "common/parallel.h"
#include "render/depth_map.h"

namespace lf {

DecodedLightField decode_all(const Dataset& dataset, int threads) {
  DecodedLightField out;
  out.geometry = dataset.geometry();
  const auto cameras = static_cast<std::size_t>(out.geometry.camera_count());
  out.images.resize(cameras);
  if (dataset.has_depth()) out.disparities.resize(cameras);
  parallel_for(out.geometry.camera_count(), threads, [&](int camera) {
    thread_local JpegCodec codec;
    const auto c = static_cast<std::size_t>(camera);
    dataset.decode_image(camera, out.images[c], codec);
    if (dataset.has_depth()) {
      thread_local std::vector<float> depth;
      dataset.decode_depth(camera, depth);
      out.disparities[c] = disparity_map_from_depth(out.geometry, depth);
    }
  });
  return out;
}

}  // namespace lf
