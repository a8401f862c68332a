#include "bench/heap_counter.h"

#include <malloc.h>

#include <atomic>
#include <cstdlib>
#include <new>

namespace pm {
namespace {

std::atomic<size_t> g_now{0};
std::atomic<size_t> g_peak{0};

void* counted_alloc(size_t size, size_t align) {
  if (size == 0) size = 1;
  void* p = nullptr;
  if (align <= alignof(std::max_align_t)) {
    p = std::malloc(size);
  } else if (posix_memalign(&p, align, size) != 0) {
    p = nullptr;
  }
  if (!p) return nullptr;
  // Count what malloc really reserved, so the matching free subtracts the same amount.
  const size_t now =
      g_now.fetch_add(malloc_usable_size(p), std::memory_order_relaxed) + malloc_usable_size(p);
  size_t peak = g_peak.load(std::memory_order_relaxed);
  while (now > peak && !g_peak.compare_exchange_weak(peak, now, std::memory_order_relaxed)) {
  }
  return p;
}

void counted_free(void* p) {
  if (!p) return;
  g_now.fetch_sub(malloc_usable_size(p), std::memory_order_relaxed);
  std::free(p);
}

void* must_alloc(size_t size, size_t align) {
  void* p = counted_alloc(size, align);
  if (!p) throw std::bad_alloc();
  return p;
}

}  // namespace

size_t heap_bytes_now() { return g_now.load(std::memory_order_relaxed); }

size_t heap_reset_peak() {
  const size_t now = g_now.load(std::memory_order_relaxed);
  g_peak.store(now, std::memory_order_relaxed);
  return now;
}

size_t heap_peak_bytes() { return g_peak.load(std::memory_order_relaxed); }

}  // namespace pm

// Replacements of the global allocation functions ([new.delete]); the default alignment
// ones go through malloc, the over-aligned ones through posix_memalign.
void* operator new(size_t n) { return pm::must_alloc(n, 0); }
void* operator new[](size_t n) { return pm::must_alloc(n, 0); }
void* operator new(size_t n, std::align_val_t a) { return pm::must_alloc(n, size_t(a)); }
void* operator new[](size_t n, std::align_val_t a) { return pm::must_alloc(n, size_t(a)); }
void* operator new(size_t n, const std::nothrow_t&) noexcept { return pm::counted_alloc(n, 0); }
void* operator new[](size_t n, const std::nothrow_t&) noexcept { return pm::counted_alloc(n, 0); }
void* operator new(size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return pm::counted_alloc(n, size_t(a));
}
void* operator new[](size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return pm::counted_alloc(n, size_t(a));
}
void operator delete(void* p) noexcept { pm::counted_free(p); }
void operator delete[](void* p) noexcept { pm::counted_free(p); }
void operator delete(void* p, size_t) noexcept { pm::counted_free(p); }
void operator delete[](void* p, size_t) noexcept { pm::counted_free(p); }
void operator delete(void* p, std::align_val_t) noexcept { pm::counted_free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { pm::counted_free(p); }
void operator delete(void* p, size_t, std::align_val_t) noexcept { pm::counted_free(p); }
void operator delete[](void* p, size_t, std::align_val_t) noexcept { pm::counted_free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { pm::counted_free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { pm::counted_free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  pm::counted_free(p);
}
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  pm::counted_free(p);
}
