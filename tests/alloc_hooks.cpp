#include "alloc_hooks.h"

#include <atomic>
#include <cstdlib>
#include <new>

namespace pm::test {
namespace {
std::atomic<size_t> g_largest{0};
std::atomic<size_t> g_fail_over{0};  // 0: no allocation fails on purpose
}  // namespace

void reset_largest_allocation() { g_largest.store(0, std::memory_order_relaxed); }
size_t largest_allocation() { return g_largest.load(std::memory_order_relaxed); }

FailAllocationsOver::FailAllocationsOver(size_t bytes) { g_fail_over.store(bytes, std::memory_order_relaxed); }
FailAllocationsOver::~FailAllocationsOver() { g_fail_over.store(0, std::memory_order_relaxed); }

}  // namespace pm::test

void* operator new(size_t size) {
  const size_t limit = pm::test::g_fail_over.load(std::memory_order_relaxed);
  if (limit != 0 && size > limit) throw std::bad_alloc();
  size_t seen = pm::test::g_largest.load(std::memory_order_relaxed);
  while (size > seen &&
         !pm::test::g_largest.compare_exchange_weak(seen, size, std::memory_order_relaxed)) {
  }
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }
// Draco allocates with new (std::nothrow) and frees with plain delete; under ASan the nothrow
// form would otherwise come from the sanitizer and mismatch the free() above.
void* operator new(size_t size, const std::nothrow_t&) noexcept {
  try {
    return ::operator new(size);
  } catch (const std::bad_alloc&) {
    return nullptr;
  }
}
