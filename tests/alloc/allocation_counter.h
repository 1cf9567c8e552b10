// Test-only: a count of the global operator new calls made by threads that opted in. The
// replacement operators (allocation_counter.cpp) are linked into test_alloc alone, never into a
// library or a program, so nothing else pays for the counting.
#pragma once

#include <cstdint>

namespace lf::testing {

// From now on, allocations made by the calling thread are counted (or no longer are).
void count_allocations_on_this_thread(bool counted);
// Allocations counted so far, on all counted threads together.
std::uint64_t counted_allocations();

}  // namespace lf::testing
