#include "render/loops.h"

namespace lf::detail {

const ChunkLoops& chunk_loops(Scheme scheme, SimdLevel level) {
  const auto index = static_cast<int>(scheme);
  // A level the processor lacks runs the best it has (set_simd_level clamps the same way).
  if (level > best_simd_level()) level = best_simd_level();
#if LF_RENDER_X86
  if (level == SimdLevel::kAvx512) return avx512_loops().by_scheme[index];
  if (level == SimdLevel::kAvx2) return avx2_loops().by_scheme[index];
#endif
  return portable_loops().by_scheme[index];
}

const ChunkLoops& chunk_loops(Scheme scheme) {
  return chunk_loops(scheme, simd_level());
}

}  // namespace lf::detail
