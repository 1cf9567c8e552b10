// The AVX2 loops, this file compiled with -mavx2 (and nothing else: no FMA, so the taps' float
// arithmetic is the portable loop's): the taps vectorised eight lanes wide, the blends eight pixels
// at a time (simd_avx2.h) with the portable code for the groups those do not handle; the YCbCr
// conversions sixteen pixels at a time (ycc_avx2.h).
#include "render/blend.h"
#include "render/kernel.h"
#include "render/loops.h"
#include "render/simd_avx2.h"
#include "render/ycc_avx2.h"

namespace lf::detail {
namespace {

template <Scheme S>
struct Avx2Loops {
  static void taps(const FramePlan& plan, const RowForms& forms, int x0, int n, ChunkTaps& t) {
    chunk_taps<S>(plan, forms, x0, n, t);
  }
  static int render(const FramePlan& plan, const RowForms& forms, int x0, int n, ChunkTaps& t,
                    const Sources& src, Rgb8 background, std::uint8_t* row) {
    if (plan.refocused) {
      // Eight at a time, with each camera's own taps (simd_avx2.h's blend8).
      chunk_taps<S>(plan, forms, x0, n, t);
      return avx2::blend_span8<S, true>(src, t, 0, n, background, row);
    }
    chunk_taps<S>(plan, forms, x0, n, t);
    return avx2::blend_span8<S>(src, t, 0, n, background, row);
  }
};

constexpr LoopTable kAvx2Loops = loop_table<Avx2Loops>({avx2::ycc420_rows, avx2::ycc444_row});

}  // namespace

const LoopTable& avx2_loops() {
  return kAvx2Loops;
}

}  // namespace lf::detail
