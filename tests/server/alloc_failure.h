// Makes large heap allocations fail, so that tests can show what the server does when it runs
// out of memory on a big model. alloc_failure.cpp replaces operator new for the whole
// server_tests binary (a plain malloc wrapper plus one relaxed atomic load).
#pragma once

#include <cstddef>

namespace pm::test {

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
