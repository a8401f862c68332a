// A binary min-heap of edges keyed by collapse cost, with each entry's position tracked so a
// cost can change or an entry leave in O(log n) (as in pmp's decimation heap).
#pragma once

#include <cstdint>
#include <vector>

#include "common/mesh.h"

namespace pm {

class EdgeHeap {
 public:
  // Ids are in [0, capacity).
  explicit EdgeHeap(uint32_t capacity) : position_(capacity, kInvalidIndex), cost_(capacity, 0) {
    heap_.reserve(capacity);
  }

  bool empty() const { return heap_.empty(); }
  uint32_t size() const { return uint32_t(heap_.size()); }
  bool contains(uint32_t id) const { return position_[id] != kInvalidIndex; }
  uint32_t top() const { return heap_[0]; }
  float top_cost() const { return cost_[heap_[0]]; }
  float cost(uint32_t id) const { return cost_[id]; }

  // Inserts id, or moves it to its new cost if present.
  void update(uint32_t id, float cost) {
    if (!contains(id)) {
      cost_[id] = cost;
      position_[id] = uint32_t(heap_.size());
      heap_.push_back(id);
      sift_up(position_[id]);
      return;
    }
    const float old = cost_[id];
    cost_[id] = cost;
    if (cost < old) {
      sift_up(position_[id]);
    } else {
      sift_down(position_[id]);
    }
  }

  void remove(uint32_t id) {
    const uint32_t pos = position_[id];
    if (pos == kInvalidIndex) return;
    position_[id] = kInvalidIndex;
    const uint32_t last = heap_.back();
    heap_.pop_back();
    if (last == id) return;
    heap_[pos] = last;
    position_[last] = pos;
    sift_up(pos);
    sift_down(position_[last]);
  }

 private:
  // Ties go to the smaller id, so the order is deterministic.
  bool less(uint32_t a, uint32_t b) const {
    return cost_[a] < cost_[b] || (cost_[a] == cost_[b] && a < b);
  }
  void place(uint32_t pos, uint32_t id) {
    heap_[pos] = id;
    position_[id] = pos;
  }
  void sift_up(uint32_t pos) {
    const uint32_t id = heap_[pos];
    while (pos > 0) {
      const uint32_t parent = (pos - 1) / 2;
      if (!less(id, heap_[parent])) break;
      place(pos, heap_[parent]);
      pos = parent;
    }
    place(pos, id);
  }
  void sift_down(uint32_t pos) {
    const uint32_t id = heap_[pos];
    const uint32_t n = uint32_t(heap_.size());
    for (;;) {
      uint32_t child = 2 * pos + 1;
      if (child >= n) break;
      if (child + 1 < n && less(heap_[child + 1], heap_[child])) ++child;
      if (!less(heap_[child], id)) break;
      place(pos, heap_[child]);
      pos = child;
    }
    place(pos, id);
  }

  std::vector<uint32_t> heap_;
  std::vector<uint32_t> position_;
  std::vector<float> cost_;
};

}  // namespace pm
