// The portable loops: blend.h's per-pixel blend over each chunk and ycc.h's conversions, for
// processors without the vector instruction sets (and as the reference the vector loops are tested
// against).
#include "render/blend.h"
#include "render/kernel.h"
#include "render/loops.h"
#include "render/ycc.h"

namespace lf::detail {
namespace {

template <Scheme S>
struct PortableLoops {
  static void taps(const FramePlan& plan, const RowForms& forms, int x0, int n, ChunkTaps& t) {
    chunk_taps<S>(plan, forms, x0, n, t);
  }
  static int render(const FramePlan& plan, const RowForms& forms, int x0, int n, ChunkTaps& t,
                    const Sources& src, Rgb8 background, std::uint8_t* row) {
    render_chunk<S>(plan, forms, x0, n, t, src, background, row);
    return 0;
  }
};

constexpr LoopTable kPortableLoops = loop_table<PortableLoops>({ycc420_rows, ycc444_row});

}  // namespace

const LoopTable& portable_loops() {
  return kPortableLoops;
}

}  // namespace lf::detail
