// Prefetching the fans of coming vertex splits. Walking round a vertex in a corner table is a
// chain of dependent loads (each face's opposite corners say where the next face is), so a
// split whose fan is not in cache waits for one memory access per face, one after the other.
// A FanPrefetcher walks the fans of several coming splits at once, one face per walk each time
// it is stepped, and prefetches each face before the walk steps into it: the misses of a dozen
// walks are in flight together, and the walk itself only reads lines already requested.
//
// Use, over a run of splits: start(vs of split k + depth) and step() once per split applied.
// Only hints: any vertex is allowed, the mesh may change between calls (a walk then follows
// whatever the table holds, bounded), and the results of the splits do not depend on it.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "common/corner_table.h"
#include "common/lod_mesh.h"

namespace pm {

// Prefetches the bytes [p, p + size), size <= 64: one line, or two when they straddle. Both
// ends unconditionally: a second prefetch of the same line is cheaper than testing for the
// straddle, a branch taken at random (size / 64 of the time) and so often mispredicted.
// always_inline: GCC 12 finds a function whose only effect is __builtin_prefetch "const" before
// inlining it and then deletes the calls (measured: no prefetch left in the caller's code).
[[gnu::always_inline]] inline void prefetch_bytes(const void* p, size_t size) {
  const char* c = static_cast<const char*>(p);
  __builtin_prefetch(c);
  __builtin_prefetch(c + size - 1);
}

// next_corner(c) and prev_corner(c) without a branch (GCC 12 compiles the plain selects into
// branches on c % 3, mispredicted a third of the time): m = c * 3^-1 mod 2^32 is in
// [2^32 / 3, 2^33 / 3) exactly for c % 3 == 2, and at most (2^32 - 1) / 3 for c % 3 == 0. The
// empty asm hides m from the optimizer, which then keeps the selects as cmov.
[[gnu::always_inline]] inline uint32_t fan_next_corner(uint32_t c) {
  uint32_t m = c * 0xAAAAAAABu;
  asm("" : "+r"(m));
  return m - 0x55555556u <= 0x55555554u ? c - 2 : c + 1;
}
[[gnu::always_inline]] inline uint32_t fan_prev_corner(uint32_t c) {
  uint32_t m = c * 0xAAAAAAABu;
  asm("" : "+r"(m));
  return m <= 0x55555555u ? c + 2 : c - 1;
}

class FanPrefetcher {
 public:
  static constexpr uint32_t kMaxWalks = 16;  // start() does nothing while this many are active
  static constexpr uint32_t kMaxSteps = 24;  // a walk ends after this many faces

  // Begins walking the fan of v (nothing if v is not a vertex of `mesh`).
  void start(const LodMesh& mesh, uint32_t v) {
    if (v >= mesh.vertex_count() || count_ == kMaxWalks) return;
    const uint32_t c = mesh.vertex_corner(v);
    if (c >= mesh.corner_count()) return;
    prefetch_face(mesh, c);
    const uint32_t pc = fan_prev_corner(c);
    walks_[count_++] = {pc, pc, 0, false};
  }

  // Moves every walk one face on, prefetching that face, and calls on_vertex(u) for a vertex
  // of the ring in the face a walk has reached (read from lines prefetched a step ago): the
  // vertex at prev(corner of vs) of each face (the one it shares with the face before it in
  // turn_next order), and at the border of an open fan the last face's other one, before
  // walking back from the first face.
  // Forward, a walk holds p = prev(corner of vs) and steps with one load, p = on(p)
  // (lod_mesh.h), no % 3 on its chain.
  template <class OnVertex>
  void step(const LodMesh& mesh, OnVertex&& on_vertex) {
    step(mesh, on_vertex, [](uint32_t) {});
  }
  // The same, also calling on_face(f) for each face f the walks step into (with its prefetch),
  // for a caller's per-face data.
  template <class OnVertex, class OnFace>
  void step(const LodMesh& mesh, OnVertex&& on_vertex, OnFace&& on_face) {
    const uint32_t* t = mesh.table();
    auto ix = [t](uint32_t c) { return LodMesh::vertex_at(t, c); };
    auto on = [t](uint32_t c) { return LodMesh::on_at(t, c); };
    const uint32_t n = mesh.corner_count();
    uint32_t kept = 0;
    for (uint32_t i = 0; i < count_; ++i) {
      Walk w = walks_[i];
      if (w.at >= n || w.first >= n) continue;  // the mesh shrank under this walk
      uint32_t next;
      if (!w.backward) [[likely]] {
        on_vertex(ix(w.at));
        next = on(w.at);
        if (next == kInvalidIndex) {
          // An open fan: the far vertex of this face, then the faces before the first one,
          // walking the other way (at = the corner of vs itself from then on).
          on_vertex(ix(fan_prev_corner(w.at)));
          w.backward = true;
          next = on(fan_prev_corner(w.first));  // turn_prev(first corner)
        }
      } else {
        on_vertex(ix(fan_prev_corner(w.at)));
        next = on(fan_next_corner(w.at));  // turn_prev
      }
      ++w.steps;
      if (next == kInvalidIndex || next == w.first || next >= n || w.steps == kMaxSteps) {
        continue;
      }
      prefetch_face(mesh, next);
      on_face(next / 3);
      w.at = next;
      walks_[kept++] = w;
    }
    count_ = kept;
  }

  void clear() { count_ = 0; }

 private:
  struct Walk {
    uint32_t first;  // prev of the corner of vs the walk began at
    uint32_t at;     // forward: prev of its current corner; backward: the corner (prefetched)
    uint32_t steps;
    bool backward;
  };

  // The face's 24 bytes of the table (lod_mesh.h): one line, or two. (c - c % 3 is a multiply
  // and a shift: no branch.)
  [[gnu::always_inline]] static void prefetch_face(const LodMesh& mesh, uint32_t c) {
    const uint32_t f = c - c % 3;
    prefetch_bytes(mesh.table() + 2 * size_t(f), 24);
  }

  std::array<Walk, kMaxWalks> walks_{};
  uint32_t count_ = 0;
};

}  // namespace pm
