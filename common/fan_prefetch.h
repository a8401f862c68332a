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

class FanPrefetcher {
 public:
  static constexpr uint32_t kMaxWalks = 16;  // start() does nothing while this many are active
  static constexpr uint32_t kMaxSteps = 24;  // a walk ends after this many faces

  // Begins walking the fan of v (nothing if v is not a vertex of `mesh`).
  void start(const LodMesh& mesh, uint32_t v) {
    if (v >= mesh.vertex_count() || count_ == kMaxWalks) return;
    const uint32_t c = mesh.vertex_corner(v);
    if (c >= mesh.indices().size()) return;
    prefetch_face(mesh, c);
    walks_[count_++] = {c, c, 0, false};
  }

  // Moves every walk one face on, prefetching that face, and calls on_vertex(u) for each
  // vertex of the ring that the face a walk has reached (read from lines prefetched a step
  // ago) adds: both others of the first face, then one a face.
  template <class OnVertex>
  void step(const LodMesh& mesh, OnVertex&& on_vertex) {
    const uint32_t* ix = mesh.indices().data();
    const uint32_t* on = mesh.opposite_nexts().data();
    const uint32_t n = uint32_t(mesh.indices().size());
    uint32_t kept = 0;
    for (uint32_t i = 0; i < count_; ++i) {
      Walk w = walks_[i];
      if (w.cur >= n || w.first >= n) continue;  // the mesh shrank under this walk
      if (w.steps == 0) on_vertex(ix[prev_corner(w.cur)]);
      on_vertex(ix[w.backward ? prev_corner(w.cur) : next_corner(w.cur)]);
      uint32_t next = w.backward ? LodMesh::turn_prev(on, w.cur) : LodMesh::turn_next(on, w.cur);
      ++w.steps;
      if (next == kInvalidIndex && !w.backward) {
        // An open fan: the faces before the first one, walking the other way.
        w.backward = true;
        next = LodMesh::turn_prev(on, w.first);
      }
      if (next == kInvalidIndex || next == w.first || next >= n || w.steps == kMaxSteps) {
        continue;
      }
      prefetch_face(mesh, next);
      w.cur = next;
      walks_[kept++] = w;
    }
    count_ = kept;
  }

  void clear() { count_ = 0; }

 private:
  struct Walk {
    uint32_t first;  // where the walk began
    uint32_t cur;    // the face it is at (prefetched)
    uint32_t steps;
    bool backward;
  };

  [[gnu::always_inline]] static void prefetch_face(const LodMesh& mesh, uint32_t c) {
    const uint32_t f = c - c % 3;
    prefetch_bytes(mesh.opposite_nexts().data() + f, 12);
    prefetch_bytes(mesh.indices().data() + f, 12);
  }

  std::array<Walk, kMaxWalks> walks_{};
  uint32_t count_ = 0;
};

}  // namespace pm
