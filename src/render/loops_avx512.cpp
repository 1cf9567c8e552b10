// The AVX-512 loops, this file compiled with -mavx512f -mavx512bw -mavx512vl -mavx512dq
// -mavx512vbmi (no FMA, as for AVX2): the taps vectorised sixteen lanes wide, the blends sixteen
// pixels at a time (simd_avx512.h), with the AVX2 blends and then the portable code for the groups
// those do not handle. The YCbCr conversions are the AVX2 ones (ycc_avx2.h), compiled here.
#include "render/blend.h"
#include "render/kernel.h"
#include "render/loops.h"
#include "render/simd_avx512.h"
#include "render/ycc_avx2.h"

namespace lf::detail {
namespace {

template <Scheme S>
struct Avx512Loops {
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
    return avx512::blend_span16<S>(src, t, 0, n, background, row);
  }
};

constexpr LoopTable kAvx512Loops = loop_table<Avx512Loops>({avx2::ycc420_rows, avx2::ycc444_row});

}  // namespace

const LoopTable& avx512_loops() {
  return kAvx512Loops;
}

}  // namespace lf::detail
