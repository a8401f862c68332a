// The client side of a progressive mesh: a mesh that refines (applies vertex splits) and
// coarsens (undoes them) in place, like Hoppe's PMeshIter.
//
// Vertices and faces stay in PM order: at LOD n the mesh has base_vertices + n vertices and
// the first F(n) faces. Adjacency is a corner table (Rossignac): corner c = 3f + k.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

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
  // The same, given `fan_of_vs`: what corners_around(split.vs) returns on the mesh as it is now
  // (asserted in debug builds). Saves walking the fan again when the caller has just walked it.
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
  void commit_refine(const VertexSplit& split, const SplitPlan& plan);
  const uint32_t* fan_ring() const { return fan_ring_.data(); }

  // Undoes the last vertex split applied (the mesh must have been refined at least once).
  // `split` must be the record that was applied last.
  Status coarsen(const VertexSplit& split);

  // (vertex_corner_ has one entry per vertex, as positions_ has three: no division by 3.)
  uint32_t vertex_count() const { return uint32_t(vertex_corner_.size()); }
  uint32_t face_count() const { return uint32_t(corners_.size() / 3); }
  uint32_t splits_applied() const { return vertex_count() - base_vertices_; }

  const std::vector<int32_t>& positions() const { return positions_; }  // 3 per vertex
  const std::vector<uint32_t>& indices() const { return corners_; }     // 3 per face
  // The corner table (common/corner_table.h): the opposite of each corner (kInvalidIndex on a
  // border) and one corner of vertex v < vertex_count().
  const std::vector<uint32_t>& opposites() const { return opposite_; }
  uint32_t vertex_corner(uint32_t v) const { return vertex_corner_[v]; }

  QuantizedMesh to_mesh() const { return {positions_, corners_}; }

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
  void prefetch_fan(uint32_t v) const {
    if (v >= vertex_corner_.size()) return;
    const uint32_t c = vertex_corner_[v];
    if (c < corners_.size()) {
      __builtin_prefetch(&corners_[c - c % 3]);
      __builtin_prefetch(&opposite_[c - c % 3]);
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

  // Checks every invariant of the corner table (tests call it after each operation).
  Status validate() const;

 private:
  Status refused(const VertexSplit& split, const std::string& why) const;
  // These return nullptr, or why the split is refused (see refused()).
  const char* check_indices(const VertexSplit& split) const;
  bool walk_fan(uint32_t c);
  void ring_from_fan(size_t n, bool closed);
  void grow_fan(size_t n);
  const char* plan_fan(const VertexSplit& split, bool closed, SplitPlan* plan);
  void link(uint32_t a, uint32_t b);

  uint32_t base_vertices_ = 0;
  std::vector<int32_t> positions_;
  std::vector<uint32_t> corners_;         // vertex of each corner
  std::vector<uint32_t> opposite_;        // opposite corner, or kInvalidIndex on a border
  std::vector<uint32_t> vertex_corner_;   // one corner of each vertex
  std::vector<uint32_t> scratch_;         // fans walked by coarsen() and reset(), reused
  std::vector<uint32_t> fan_;             // the fan of vs of the last refine, room kept ahead
  std::vector<uint32_t> fan_ring_;        // fan_ring(), room kept ahead (size >= n + 4)
  bool last_fan_in_scratch_ = false;      // last_fan(): fan_ or scratch_, and its size
  size_t last_fan_size_ = 0;
  const uint32_t* last_fan_data() const {
    return last_fan_in_scratch_ ? scratch_.data() : fan_.data();
  }
  std::vector<Int3> vs_before_;           // vs positions before each applied split (for coarsen)
};

// Convenience: the mesh after the first n vertex splits (n clamped to the sequence length).
Result<QuantizedMesh> extract_lod(const ProgressiveMesh& pm, size_t n);

}  // namespace pm
