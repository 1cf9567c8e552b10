#include "render/simd.h"

#include <algorithm>
#include <atomic>

#include "common/error.h"

namespace lf {
namespace {

SimdLevel detect_simd_level() {
#if LF_RENDER_X86
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
      __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq") &&
      __builtin_cpu_supports("avx512vbmi")) {
    return SimdLevel::kAvx512;
  }
  if (__builtin_cpu_supports("avx2")) return SimdLevel::kAvx2;
#endif
  return SimdLevel::kPortable;
}

const SimdLevel g_best_level = detect_simd_level();
std::atomic<SimdLevel> g_level{g_best_level};

}  // namespace

SimdLevel best_simd_level() {
  return g_best_level;
}

SimdLevel simd_level() {
  return g_level.load(std::memory_order_relaxed);
}

void set_simd_level(SimdLevel level) {
  g_level = std::min(level, g_best_level);
}

std::string to_string(SimdLevel level) {
  switch (level) {
    case SimdLevel::kPortable:
      return "portable";
    case SimdLevel::kAvx2:
      return "avx2";
    case SimdLevel::kAvx512:
      return "avx512";
  }
  return "unknown";
}

SimdLevel parse_simd_level(std::string_view text) {
  for (const SimdLevel level : kAllSimdLevels) {
    if (text == to_string(level)) return level;
  }
  throw Error("unknown instruction set level '" + std::string(text) + "' (portable, avx2, avx512)");
}

}  // namespace lf
