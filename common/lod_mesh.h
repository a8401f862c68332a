// The client side of a progressive mesh: a mesh that refines (applies vertex splits) and
// coarsens (undoes them) in place, like Hoppe's PMeshIter.
//
// Vertices and faces stay in PM order: at LOD n the mesh has base_vertices + n vertices and
// the first F(n) faces. Adjacency is a corner table (Rossignac): corner c = 3f + k, stored
// interleaved (table()): a corner's vertex and its opposite side side by side, so that a face
// is 24 contiguous bytes and a fan walk that reaches a face out of cache waits for one line,
// not two.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "common/corner_table.h"
#include "common/mesh.h"
#include "common/pm.h"
#include "common/status.h"

namespace pm {

class LodMesh {
 public:
  // Starts from the base mesh. Fails if it is not an oriented manifold or has bad indices.
  Status reset(const QuantizedMesh& base);

  // Applies one vertex split. Every index is checked against the current mesh; a split that
  // would break the mesh (vl or vr not next to vs, both absent, ...) is refused with an error
  // and leaves the mesh unchanged.
  Status refine(const VertexSplit& split);
  // The same, given `fan_of_vs`: what corners_around(split.vs) or fan_corners(split.vs) returns
  // on the mesh as it is now (a closed fan from any corner; asserted in debug builds). Saves
  // walking the fan again when the caller has just walked it.
  Status refine(const VertexSplit& split, const std::vector<uint32_t>& fan_of_vs);

  // refine() in two steps, for a caller that updates its own data from the fan of vs
  // (RenderMesh): plan_refine() makes every check refine() makes and walks the fan of vs,
  // changing nothing in the mesh; on a refusal it returns false with *error set to the Status
  // refine() would return. commit_refine(split, plan) then applies the split, as refine() does
  // (nothing else may change the mesh in between). After plan_refine(), last_fan() is the fan
  // of vs (n corners) and fan_ring() its ring, n + 1 vertices: the i-th corner is of face
  // (vs, ring[i + 1], ring[i]) (ring[n] = ring[0] for a closed fan); fan position p moves to
  // vt iff plan.moves(p, n).
  struct SplitPlan {
    uint32_t first = 0;  // the run of fan positions [first, first + moved), wrapping, goes to vt
    uint32_t moved = 0;
    uint32_t t_first = kInvalidIndex, t_last = kInvalidIndex;  // first and last corner of the run
    uint32_t s_left = kInvalidIndex, s_right = kInvalidIndex;  // the faces beside it that stay
    bool moves(uint32_t p, uint32_t n) const {
      return (p >= first ? p - first : p + n - first) < moved;
    }
  };
  bool plan_refine(const VertexSplit& split, SplitPlan* plan, Status* error);
  // A hint for the fan walks of refine() and plan_refine() (they give the same fans either
  // way): the caller prefetches the fans of coming splits (common/fan_prefetch.h), so a walk
  // finds its faces in cache, and one chain of loads round the fan is cheaper than two walks
  // at once (knot-1m, client_refine: 5 % slower with two).
  void set_fans_prefetched(bool prefetched) { fans_prefetched_ = prefetched; }
  void commit_refine(const VertexSplit& split, const SplitPlan& plan);
  // commit_refine() for a caller that loops over the run anyway (RenderMesh): all of it but
  // rewriting the run's corners, which the caller then does itself: table_of_run()[2 * c] = vt
  // (= vertex_count() - 1) for c = last_fan()[p] at every fan position p that plan.moves().
  // The mesh is not valid until it has. (A second loop over the run costs a mispredicted exit.)
  void commit_refine_except_run(const VertexSplit& split, const SplitPlan& plan);
  uint32_t* table_of_run() { return table_.data(); }
  // (fan_ring() has room for at least 8 entries; those past the ring hold vertex ids of earlier
  // fans since reset(), or 0, so a caller may prefetch from a fixed number of them.)
  const uint32_t* fan_ring() const { return fan_ring_.data() + fan_base_; }
  // Where in last_fan() the corner vertex_corner(vs) is, after plan_refine() or refine() of a
  // closed fan (0 for an open one): the fan from there is corners_around(vs).
  size_t last_fan_start() const { return fan_start_; }

  // Undoes the last vertex split applied (the mesh must have been refined at least once).
  // `split` must be the record that was applied last.
  Status coarsen(const VertexSplit& split);
  // Whether refine() logs what coarsen() needs (vs's position before each split, 12 bytes a
  // split; on by default). A mesh that only grows (the codec's) turns it off, before reset();
  // coarsen() then refuses.
  void set_coarsenable(bool on) { coarsenable_ = on; }

  // (vertex_corner_ has one entry per vertex, as positions_ has three: no division by 3.)
  uint32_t vertex_count() const { return uint32_t(vertex_corner_.size()); }
  uint32_t face_count() const { return uint32_t(table_.size() / 6); }
  uint32_t corner_count() const { return uint32_t(table_.size() / 2); }
  uint32_t splits_applied() const { return vertex_count() - base_vertices_; }

  const std::vector<int32_t>& positions() const { return positions_; }  // 3 per vertex
  // The corner table (common/corner_table.h), two entries a corner: table()[2c] is the vertex
  // of corner c, table()[2c + 1] the next corner of its opposite o, next(o) (kInvalidIndex on a
  // border). With next(o) stored, a fan walk steps from one face to the next with a single
  // load, turn_next(c) = next(on(prev(c))) and turn_prev(c) = on(next(c)), instead of a load
  // and a % 3 on its chain of dependent loads.
  const uint32_t* table() const { return table_.data(); }
  static uint32_t vertex_at(const uint32_t* table, uint32_t c) { return table[2 * size_t(c)]; }
  static uint32_t on_at(const uint32_t* table, uint32_t c) { return table[2 * size_t(c) + 1]; }
  uint32_t corner_vertex(uint32_t c) const { return vertex_at(table_.data(), c); }
  uint32_t opposite_next(uint32_t c) const { return on_at(table_.data(), c); }
  // The faces as a flat index array (3 per face) and the opposite_next column: copies.
  std::vector<uint32_t> indices() const;
  std::vector<uint32_t> opposite_nexts() const;
  // The plain opposite of c; vertex_corner(v) one corner of vertex v < vertex_count().
  uint32_t opposite(uint32_t c) const {
    const uint32_t n = opposite_next(c);
    return n == kInvalidIndex ? kInvalidIndex : prev_corner(n);
  }
  uint32_t vertex_corner(uint32_t v) const { return vertex_corner_[v]; }
  // turn_next / turn_prev of common/corner_table.h on table().
  static uint32_t turn_next(const uint32_t* table, uint32_t c) {
    const uint32_t n = on_at(table, prev_corner(c));
    return n == kInvalidIndex ? kInvalidIndex : next_corner(n);
  }
  static uint32_t turn_prev(const uint32_t* table, uint32_t c) {
    return on_at(table, next_corner(c));
  }

  QuantizedMesh to_mesh() const { return {positions_, indices()}; }
  // The mesh without a copy (the indices are compacted in the table's memory); this LodMesh is
  // left empty (as default-constructed).
  QuantizedMesh take_mesh();

  // Reserves room for a mesh of up to `vertices` vertices and `faces` faces, so that refining
  // up to that size does not reallocate (optional; a hint, not a limit).
  void reserve(uint32_t vertices, uint32_t faces);

  // Memory hints for applying a run of splits (they change nothing; any v is allowed): call
  // prefetch_vertex(vs) some splits ahead, then prefetch_fan(vs) a few splits ahead, so that
  // the fan walk of refine() finds its first face in cache.
  void prefetch_vertex(uint32_t v) const {
    if (v < vertex_corner_.size()) {
      __builtin_prefetch(&vertex_corner_[v]);
      __builtin_prefetch(&positions_[3 * size_t(v)]);
    }
  }
  // The corner slot of a wing of a coming split, which commit_refine() writes (a scattered
  // store: on knot-1m a fifth of commit_refine()'s time was waiting for these lines).
  [[gnu::always_inline]] void prefetch_corner_slot(uint32_t v) const {
    if (v < vertex_corner_.size()) __builtin_prefetch(&vertex_corner_[v], 1);
  }
  [[gnu::always_inline]] void prefetch_fan(uint32_t v) const {
    if (v >= vertex_corner_.size()) return;
    const uint32_t c = vertex_corner_[v];
    if (c < corner_count()) {
      // The face's first corner, 3 floor(c / 3), by the multiply GCC uses for c % 3 in hot code
      // (in code it takes for cold, such as a caller's rarely taken branch, it emits a divide).
      const uint32_t first = uint32_t((uint64_t(c) * 0xAAAAAAABu) >> 33) * 3;
      const uint32_t* face = &table_[2 * size_t(first)];  // 24 bytes: one line or two
      __builtin_prefetch(face);
      __builtin_prefetch(face + 5);
    }
  }

  // The corners around vs before the last successful refine() (its whole fan, in turn_next
  // order from the fan start, or from some corner of a closed fan; the moved corners now hold
  // vt), or around vt before the last successful coarsen() (the removed faces included).
  // Scratch: valid until the next call that changes the mesh.
  std::span<const uint32_t> last_fan() const { return {last_fan_data(), last_fan_size_}; }

  // Replaces `out` with the corners of vertex v (one per incident face), in turn_next order:
  // from the fan start for an open fan; for a closed fan from the corner the mesh stores for v
  // (so its order is defined only up to rotation). Empty if v is not a vertex.
  void corners_around(uint32_t v, std::vector<uint32_t>& out) const;
  // The same corners walked both ways from the stored one at once (two chains of loads in
  // flight: faster out of cache), so a closed fan starts at some other corner of the cycle.
  void fan_corners(uint32_t v, std::vector<uint32_t>& out) const;

  // Checks every invariant of the corner table (tests call it after each operation).
  Status validate() const;

 private:
  Status refused(const VertexSplit& split, const std::string& why) const;
  // These return nullptr, or why the split is refused (see refused()).
  const char* check_indices(const VertexSplit& split) const;
  bool walk_fan(uint32_t c);
  bool walk_fan_one_way(uint32_t c);
  void ring_from_fan(size_t n, bool closed);
  void grow_fan(size_t n);
  const char* plan_fan(const VertexSplit& split, bool closed, SplitPlan* plan);
  void link(uint32_t a, uint32_t b);

  uint32_t base_vertices_ = 0;
  std::vector<int32_t> positions_;
  std::vector<uint32_t> table_;           // per corner: its vertex, next(opposite) (table())
  std::vector<uint32_t> vertex_corner_;   // one corner of each vertex
  std::vector<uint32_t> scratch_;         // fans walked by coarsen() and reset(), reused
  std::vector<uint32_t> fan_;             // the fan of vs of the last refine, room kept ahead
  std::vector<uint32_t> fan_ring_;        // fan_ring(), room kept ahead (>= fan_base_ + n + 4)
  static constexpr uint32_t kHalf = 32;   // walk_fan(): room each way from the middle of fan_
  bool last_fan_in_scratch_ = false;      // last_fan(): fan_ (from fan_base_) or scratch_
  size_t last_fan_size_ = 0;
  uint32_t fan_base_ = 0;                 // where last_fan(), fan_ring() begin in fan_, fan_ring_
  uint32_t fan_start_ = 0;                // last_fan_start()
  bool fans_prefetched_ = false;          // set_fans_prefetched()
  bool coarsenable_ = true;               // set_coarsenable(): vs_before_ is kept
  const uint32_t* last_fan_data() const {
    return last_fan_in_scratch_ ? scratch_.data() : fan_.data() + fan_base_;
  }
  std::vector<Int3> vs_before_;           // vs positions before each applied split (for coarsen)
};

// Convenience: the mesh after the first n vertex splits (n clamped to the sequence length).
Result<QuantizedMesh> extract_lod(const ProgressiveMesh& pm, size_t n);

}  // namespace pm
