#include "render/loops.h"

namespace lf::detail {

namespace {

const LoopTable& loop_table(SimdLevel level) {
  // A level the processor lacks runs the best it has (set_simd_level clamps the same way).
  if (level > best_simd_level()) level = best_simd_level();
#if LF_RENDER_X86
  if (level == SimdLevel::kAvx512) return avx512_loops();
  if (level == SimdLevel::kAvx2) return avx2_loops();
#endif
  return portable_loops();
}

}  // namespace

const ChunkLoops& chunk_loops(Scheme scheme, SimdLevel level) {
  return loop_table(level).by_scheme[static_cast<int>(scheme)];
}

const ChunkLoops& chunk_loops(Scheme scheme) {
  return chunk_loops(scheme, simd_level());
}

RenderDepthChunkFunction depth_chunk_loop(SimdLevel level) {
  return loop_table(level).depth;
}

RenderDepthChunkFunction depth_chunk_loop() {
  return depth_chunk_loop(simd_level());
}

const YccLoops& ycc_loops(SimdLevel level) {
  return loop_table(level).ycc;
}

const YccLoops& ycc_loops() {
  return ycc_loops(simd_level());
}

}  // namespace lf::detail
