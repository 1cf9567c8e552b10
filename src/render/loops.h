// Internal to src/render (and its tests): the renderer's loops over one chunk of a row, once per
// instruction set, each set in its own translation unit compiled with that instruction set's flags
// (loops_portable.cpp; on x86-64 loops_avx2.cpp and loops_avx512.cpp, see CMakeLists.txt), and the
// one place that picks the set for the level simd_level() says (render/simd.h).
//
// Every set computes the same taps (IEEE single precision without contraction, the same
// operations in the same order) and the same pixels (exact integer blends), so the renderer and
// the footprint may use any of them; tests compare them.
#pragma once

#include <cstdint>

#include "common/image.h"
#include "render/depth_kernel.h"
#include "render/isa_namespace.h"
#include "render/kernel.h"
#include "render/scheme.h"
#include "render/simd.h"
#include "render/ycc.h"

namespace lf::detail {

struct Sources;       // blend.h
struct DepthSources;  // depth_kernel.h
struct DepthChunk;    // depth_kernel.h

// The taps of pixels x0 .. x0+n-1 of a row (kernel.h's chunk_taps).
using ChunkTapsFunction = void (*)(const FramePlan& plan, const RowForms& forms, int x0, int n,
                                   ChunkTaps& taps);

// Those pixels rendered into `row` (the chunk's first output pixel), with `taps` as scratch space.
// Returns how many of them the instruction set's widest code blended (16 or 8 at a time); the rest
// went to narrower code. Tests read it, to know that their views reach the vector code.
using RenderChunkFunction = int (*)(const FramePlan& plan, const RowForms& forms, int x0, int n,
                                    ChunkTaps& taps, const Sources& sources, Rgb8 background,
                                    std::uint8_t* row);

// The depth-corrected scheme's loop over those pixels (depth_kernel.h), with `chunk` as scratch.
using RenderDepthChunkFunction = void (*)(const FramePlan& plan, const RowForms& forms, int x0,
                                          int n, DepthChunk& chunk, const Sources& sources,
                                          const DepthSources& depth, Rgb8 background,
                                          std::uint8_t* row);

struct ChunkLoops {
  Scheme scheme = Scheme::kNearest;  // the forms they take are row_forms(plan, y, scheme)
  ChunkTapsFunction taps = nullptr;
  RenderChunkFunction render = nullptr;
};

// One instruction set's loops: the plane schemes' indexed by the Scheme's value, the
// depth-corrected scheme's, and its RGB to YCbCr conversions (ycc.h).
struct LoopTable {
  ChunkLoops by_scheme[4];
  RenderDepthChunkFunction depth = nullptr;
  YccLoops ycc;
};

// Each instruction set's table (the vector ones only where the build has them: LF_RENDER_X86).
// Calling a vector set's functions needs a processor that has it.
const LoopTable& portable_loops();
const LoopTable& avx2_loops();
const LoopTable& avx512_loops();

// The loops of a plane scheme (kPlaneSchemes) at `level`, or at simd_level(): what render() and
// compute_footprint() run.
const ChunkLoops& chunk_loops(Scheme scheme, SimdLevel level);
const ChunkLoops& chunk_loops(Scheme scheme);
// The depth-corrected scheme's loop at `level`, or at simd_level().
RenderDepthChunkFunction depth_chunk_loop(SimdLevel level);
RenderDepthChunkFunction depth_chunk_loop();
// The conversions at `level`, or at simd_level().
const YccLoops& ycc_loops(SimdLevel level);
const YccLoops& ycc_loops();

}  // namespace lf::detail

namespace lf::detail::inline LF_RENDER_ISA {

// Builds a table from Loops<S>::taps and Loops<S>::render and the conversions, in constant
// evaluation only (each instruction set's file holds its table as a constant: no code of it runs
// before it is chosen).
template <template <Scheme> class Loops>
constexpr LoopTable loop_table(YccLoops ycc) {
  LoopTable table;
  table.ycc = ycc;
  table.depth = render_depth_chunk<Sources, DepthSources>;
  const auto set = [&table]<Scheme S>() {
    table.by_scheme[static_cast<int>(S)] = {S, Loops<S>::taps, Loops<S>::render};
  };
  set.template operator()<Scheme::kNearest>();
  set.template operator()<Scheme::kUVBilinear>();
  set.template operator()<Scheme::kSTBilinear>();
  set.template operator()<Scheme::kQuadrilinear>();
  return table;
}

}  // namespace lf::detail::inline LF_RENDER_ISA
