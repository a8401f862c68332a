// Transparent huge pages for large arrays that are read at random (the corner table and the
// per-vertex arrays of a big mesh in PM order). With 4 KiB pages every scattered access of a
// 1M-face mesh also misses the TLB; with 2 MiB pages the whole mesh needs a few dozen entries.
// Only a hint: where the system has no transparent huge pages (or only "never"), nothing
// changes, and the contents of the memory are never affected.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace pm {

// Asks the kernel to back the 2 MiB-aligned part of [data, data + bytes) with huge pages.
// Meant for memory not touched yet (a fresh reserve()), which is then faulted in as huge pages.
inline void advise_huge_pages(const void* data, size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr uintptr_t kHuge = uintptr_t(2) << 20;
  const uintptr_t begin = (reinterpret_cast<uintptr_t>(data) + kHuge - 1) & ~(kHuge - 1);
  const uintptr_t end = (reinterpret_cast<uintptr_t>(data) + bytes) & ~(kHuge - 1);
  if (end > begin) (void)madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#else
  (void)data;
  (void)bytes;
#endif
}

// v.reserve(n), then the hint on the whole capacity if it is large (at least 4 MiB, so that
// some aligned 2 MiB page lies inside).
template <class T>
void reserve_huge(std::vector<T>& v, size_t n) {
  const T* before = v.data();
  v.reserve(n);
  if (v.data() != before && v.capacity() * sizeof(T) >= (size_t(4) << 20)) {
    advise_huge_pages(v.data(), v.capacity() * sizeof(T));
  }
}

}  // namespace pm
