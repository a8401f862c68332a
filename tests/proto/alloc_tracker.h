// Records the largest single heap allocation, so tests can prove that a hostile count is
// refused before anything is allocated for it. alloc_tracker.cpp replaces operator new for
// the whole proto_tests binary (a plain malloc wrapper plus one relaxed atomic update).
#pragma once

#include <cstddef>

namespace pm::test {

// Resets the record, then largest_allocation() is the largest allocation since.
void reset_largest_allocation();
size_t largest_allocation();

}  // namespace pm::test
