// Internal to src/render: the namespace that holds the inline code of the renderer's internal
// headers (kernel.h, blend.h, simd_avx2.h, simd_avx512.h), named after the instruction set the
// including file is compiled for.
//
// Why: the vector loops are translation units compiled with their own flags (loops_avx2.cpp with
// -mavx2, loops_avx512.cpp with -mavx512*, see CMakeLists.txt). An inline function or template they
// instantiate from a shared header, and do not inline everywhere, is emitted as a weak symbol
// compiled with those flags; the linker keeps one copy of each weak symbol for the whole program,
// possibly the AVX2 one, and portable callers would then run AVX2 instructions on a processor
// without them. Code in this inline namespace has a different mangled name per instruction set,
// so each set of flags has its own copies, while callers still write lf::detail::chunk_taps.
//
// The name comes from the compiler's own predefined macros, so a file compiled with other flags
// cannot forget to pick its namespace. Only data types without member functions (FramePlan,
// ChunkTaps, Sources, ...) are shared between the instruction sets, outside this namespace; the
// vector files also call no std:: function that might be emitted out of line (std::min and the
// like are replaced by conditional expressions). tests/render/isa_symbols.cmake checks both with
// nm on the compiled objects.
#pragma once

#if defined(__AVX512F__)
#define LF_RENDER_ISA isa_avx512
#elif defined(__AVX2__)
#define LF_RENDER_ISA isa_avx2
#else
#define LF_RENDER_ISA isa_baseline
#endif
