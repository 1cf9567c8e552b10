// Which of the renderer's loops runs: the portable one, or the vector ones for processors with
// AVX2 or with AVX-512 (F, BW, VL, DQ and VBMI). All give identical pixels and footprints; the
// processor's best is chosen at start-up, and tests and benchmarks force lower levels to compare.
#pragma once

#include <string>
#include <string_view>

namespace lf {

enum class SimdLevel { kPortable, kAvx2, kAvx512 };

inline constexpr SimdLevel kAllSimdLevels[] = {SimdLevel::kPortable, SimdLevel::kAvx2,
                                               SimdLevel::kAvx512};

SimdLevel best_simd_level();  // what this processor (and this build) has
SimdLevel simd_level();       // what the renderer uses: the best, unless set_simd_level chose less
// For the whole process, from the next frame on (a frame already rendering keeps its level).
// Clamped to best_simd_level().
void set_simd_level(SimdLevel level);

// "portable", "avx2", "avx512".
std::string to_string(SimdLevel level);
// Accepts the names above; throws lf::Error otherwise.
SimdLevel parse_simd_level(std::string_view text);

}  // namespace lf
