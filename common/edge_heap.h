// A binary min-heap of edges keyed by collapse cost, with each entry's position tracked so a
// cost can change or an entry leave in O(log n) (as in pmp's decimation heap). Costs live in
// the heap entries themselves, so sifting compares without chasing ids.
#pragma once

#include <cstdint>
#include <vector>

#include "common/mesh.h"

namespace pm {

class EdgeHeap {
 public:
  // Ids are in [0, capacity).
  explicit EdgeHeap(uint32_t capacity) : position_(capacity, kInvalidIndex) {}

  bool empty() const { return heap_.empty(); }
  uint32_t size() const { return uint32_t(heap_.size()); }
  bool contains(uint32_t id) const { return position_[id] != kInvalidIndex; }
  uint32_t top() const { return heap_[0].id; }
  float top_cost() const { return heap_[0].cost; }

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
    if (2 * size_t(pos) + 1 < heap_.size()) __builtin_prefetch(&heap_[2 * pos + 1]);
  }
  // The id at heap position pos < size(): position 0 is the top, 1 and 2 are the next
  // candidates for it (for prefetching what the next pops will need).
  uint32_t id_at(uint32_t pos) const { return heap_[pos].id; }

  // Replaces the contents with (id, cost) pairs in O(n) (Floyd's heap construction).
  void build(const std::vector<uint32_t>& ids, const std::vector<float>& costs) {
    for (const Entry& e : heap_) position_[e.id] = kInvalidIndex;
    heap_.resize(ids.size());
    for (size_t i = 0; i < ids.size(); ++i) {
      heap_[i] = {costs[i], ids[i]};
      position_[ids[i]] = uint32_t(i);
    }
    for (size_t i = heap_.size() / 2; i-- > 0;) sift_down(uint32_t(i));
  }

  // Inserts id, or moves it to its new cost if present.
  void update(uint32_t id, float cost) {
    uint32_t pos = position_[id];
    if (pos == kInvalidIndex) {
      pos = uint32_t(heap_.size());
      heap_.push_back({cost, id});
      sift_up(pos);
      return;
    }
    const float old = heap_[pos].cost;
    heap_[pos].cost = cost;
    if (cost < old) {
      sift_up(pos);
    } else {
      sift_down(pos);
    }
  }

  void remove(uint32_t id) {
    const uint32_t pos = position_[id];
    if (pos == kInvalidIndex) return;
    position_[id] = kInvalidIndex;
    const Entry last = heap_.back();
    heap_.pop_back();
    if (last.id == id) return;
    heap_[pos] = last;
    position_[last.id] = pos;
    sift_up(pos);
    sift_down(position_[last.id]);
  }

 private:
  struct Entry {
    float cost;
    uint32_t id;
  };
  // Ties go to the smaller id, so the order is deterministic.
  static bool less(const Entry& a, const Entry& b) {
    return a.cost < b.cost || (a.cost == b.cost && a.id < b.id);
  }
  void place(uint32_t pos, const Entry& e) {
    heap_[pos] = e;
    position_[e.id] = pos;
  }
  void sift_up(uint32_t pos) {
    const Entry e = heap_[pos];
    while (pos > 0) {
      const uint32_t parent = (pos - 1) / 2;
      if (!less(e, heap_[parent])) break;
      place(pos, heap_[parent]);
      pos = parent;
    }
    place(pos, e);
  }
  void sift_down(uint32_t pos) {
    const Entry e = heap_[pos];
    const uint32_t n = uint32_t(heap_.size());
    for (;;) {
      uint32_t child = 2 * pos + 1;
      if (child >= n) break;
      if (child + 1 < n && less(heap_[child + 1], heap_[child])) ++child;
      if (!less(heap_[child], e)) break;
      place(pos, heap_[child]);
      pos = child;
    }
    place(pos, e);
  }

  std::vector<Entry> heap_;
  std::vector<uint32_t> position_;
};

}  // namespace pm
