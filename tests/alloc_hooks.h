// Test hooks on the heap: alloc_hooks.cpp replaces operator new for the test binaries that
// link it (proto_tests and server_tests; a plain malloc wrapper plus two relaxed atomics).
//   - The largest single allocation, so tests can prove that a hostile count is refused before
//     anything is allocated for it.
//   - Allocations that fail, so tests can show what the server does when it runs out of memory
//     on a big model.
#pragma once

#include <cstddef>

namespace pm::test {

// Resets the record, then largest_allocation() is the largest allocation since.
void reset_largest_allocation();
size_t largest_allocation();

// While one exists, every operator new of more than `bytes` throws std::bad_alloc, on every
// thread.
class FailAllocationsOver {
 public:
  explicit FailAllocationsOver(size_t bytes);
  ~FailAllocationsOver();
  FailAllocationsOver(const FailAllocationsOver&) = delete;
  FailAllocationsOver& operator=(const FailAllocationsOver&) = delete;
};

}  // namespace pm::test
