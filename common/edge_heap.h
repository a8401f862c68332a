// A min-heap (8-ary) of edges keyed by collapse cost, with each entry's position tracked so a
// cost can change or an entry leave in O(log n) (as in pmp's decimation heap). Costs live in
// the heap entries themselves, so sifting compares without chasing ids.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "common/huge_pages.h"
#include "common/mesh.h"

namespace pm {

class EdgeHeap {
 public:
  // Ids are in [0, capacity).
  explicit EdgeHeap(uint32_t capacity)
      : storage_(new Entry[size_t(capacity) + kPad]) {
    // Huge pages (common/huge_pages.h): sifts and position updates land all over both arrays.
    advise_huge_pages(storage_.get(), (size_t(capacity) + kPad) * sizeof(Entry));
    reserve_huge(position_, capacity);
    position_.assign(capacity, kInvalidIndex);
    // Entry 0 at an address of 56 mod 64 puts every group of kArity = 8 siblings (children
    // 8 p + 1 .. 8 p + 8) on one 64-byte cache line, so a sift reads one line a level.
    // Left uninitialised: only the entries in use are ever touched.
    Entry* p = storage_.get();
    while (reinterpret_cast<uintptr_t>(p) % 64 != 56) ++p;
    heap_ = p;
  }

  bool empty() const { return size_ == 0; }
  uint32_t size() const { return size_; }
  bool contains(uint32_t id) const { return position_[id] != kInvalidIndex; }
  uint32_t top() const { return heap_[0].id(); }
  float top_cost() const { return heap_[0].cost(); }

  // Cache hints for an update or removal of id coming up (the heap is far bigger than the
  // cache): first its position, then, once that has arrived, its entry and that entry's
  // children, where a sift down goes first. Always inlined: GCC may otherwise find a function
  // whose only effect is a prefetch "const" and drop its calls.
  [[gnu::always_inline]] void prefetch_position(uint32_t id) const {
    __builtin_prefetch(&position_[id]);
  }
  [[gnu::always_inline]] void prefetch_entry(uint32_t id) const {
    const uint32_t pos = position_[id];
    if (pos == kInvalidIndex) return;
    __builtin_prefetch(&heap_[pos]);
    if (kArity * size_t(pos) + 1 < size_) __builtin_prefetch(&heap_[kArity * pos + 1]);
  }
  // The id at heap position pos < size(): position 0 is the top, 1 .. 8 are the next
  // candidates for it (for prefetching what the next pops will need).
  uint32_t id_at(uint32_t pos) const { return heap_[pos].id(); }

  // Replaces the contents with (id, cost) pairs in O(n) (Floyd's heap construction).
  void build(const std::vector<uint32_t>& ids, const std::vector<float>& costs) {
    for (uint32_t i = 0; i < size_; ++i) position_[heap_[i].id()] = kInvalidIndex;
    size_ = uint32_t(ids.size());
    for (size_t i = 0; i < ids.size(); ++i) {
      heap_[i] = Entry::make(costs[i], ids[i]);
      position_[ids[i]] = uint32_t(i);
    }
    if (size_ > 1) {
      for (uint32_t i = (size_ - 2) / kArity + 1; i-- > 0;) sift_down(i);
    }
  }

  // Inserts id, or moves it to its new cost if present.
  void update(uint32_t id, float cost) {
    uint32_t pos = position_[id];
    if (pos == kInvalidIndex) {
      pos = size_++;
      heap_[pos] = Entry::make(cost, id);
      sift_up(pos);
      return;
    }
    const Entry old = heap_[pos];
    heap_[pos] = Entry::make(cost, id);
    if (heap_[pos].key < old.key) {
      sift_up(pos);
    } else {
      sift_down(pos);
    }
  }

  void remove(uint32_t id) {
    const uint32_t pos = position_[id];
    if (pos == kInvalidIndex) return;
    position_[id] = kInvalidIndex;
    const Entry last = heap_[--size_];
    if (last.id() == id) return;
    heap_[pos] = last;
    position_[last.id()] = pos;
    sift_up(pos);
    sift_down(position_[last.id()]);
  }

 private:
  // An 8-ary heap: a third of the levels of a binary one, and a node's eight children share
  // one cache line, so a sift down through the (far from cached) lower levels misses on one
  // line a level. The order is total (cost, then id), so the entries come to the top in the
  // same order whatever the arity or layout.
  static constexpr uint32_t kArity = 8;
  static constexpr size_t kPad = 8;  // room to align heap_ (see the constructor)
  // (cost, id) as one integer: costs are never negative or NaN (quadric errors, clamped at
  // 0), and the bits of non-negative floats order as the floats do, so comparing keys is the
  // (cost, then smaller id) order in one compare. -0 is stored as +0, which it equals.
  struct Entry {
    uint64_t key;
    static Entry make(float cost, uint32_t id) {
      uint32_t bits = 0;
      if (cost > 0) __builtin_memcpy(&bits, &cost, 4);
      return {uint64_t(bits) << 32 | id};
    }
    uint32_t id() const { return uint32_t(key); }
    float cost() const {
      const uint32_t bits = uint32_t(key >> 32);
      float c;
      __builtin_memcpy(&c, &bits, 4);
      return c;
    }
  };
  void place(uint32_t pos, const Entry& e) {
    heap_[pos] = e;
    position_[e.id()] = pos;
  }
  void sift_up(uint32_t pos) {
    const Entry e = heap_[pos];
    while (pos > 0) {
      const uint32_t parent = (pos - 1) / kArity;
      if (!(e.key < heap_[parent].key)) break;
      place(pos, heap_[parent]);
      pos = parent;
    }
    place(pos, e);
  }
  void sift_down(uint32_t pos) {
    const Entry e = heap_[pos];
    const uint32_t n = size_;
    for (;;) {
      const uint32_t first = kArity * pos + 1;
      if (first >= n) break;
      uint32_t child = first;
      uint64_t least = heap_[first].key;
      const uint32_t end = n - first < kArity ? n : first + kArity;
      for (uint32_t k = first + 1; k < end; ++k) {
        const uint64_t key = heap_[k].key;
        child = key < least ? k : child;
        least = key < least ? key : least;
      }
      if (!(least < e.key)) break;
      place(pos, heap_[child]);
      pos = child;
    }
    place(pos, e);
  }

  std::unique_ptr<Entry[]> storage_;
  Entry* heap_ = nullptr;  // heap_[0 .. size_), inside storage_
  uint32_t size_ = 0;
  std::vector<uint32_t> position_;
};

}  // namespace pm
