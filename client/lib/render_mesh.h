// A LodMesh with render buffers kept up to date incrementally: float positions in model units,
// area-weighted vertex normals, and the face array, each a flat array in PM order, plus the
// exact set of elements that changed since the renderer last looked (take_changes()).
//
// Normals: each vertex keeps the sum of the cross products (p1 - p0) x (p2 - p0) of its faces,
// in 64-bit integers on the quantization grid (exact: the grid is cubic, so the directions are
// those of model space). A split or collapse updates only the sums of the vertices of the faces
// it changes, and the float normal is normalize(sum) of that exact sum, so it is bitwise the
// normal a rebuild from scratch gives, whatever order the splits came in.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "common/fan_prefetch.h"
#include "common/lod_mesh.h"
#include "common/mesh.h"
#include "common/pm.h"
#include "common/quantize.h"
#include "common/status.h"

namespace pm {

// Elements [begin, end).
struct IndexRange {
  uint32_t begin = 0;
  uint32_t end = 0;
  uint32_t size() const { return end - begin; }
  bool operator==(const IndexRange&) const = default;
};

// What differs between the render buffers now and at the previous take_changes() (for the
// first call: everything). Ranges are sorted, disjoint and not adjacent (merged). Elements
// beyond the previous count are always listed (the renderer's copy has nothing there); below
// it, exactly the elements whose data differs are listed. Elements at or past the current
// count are never listed: draw only vertex_count vertices and face_count faces.
struct ChangeSet {
  uint32_t vertex_count = 0;  // now
  uint32_t face_count = 0;
  uint32_t previous_vertex_count = 0;  // at the previous take_changes()
  uint32_t previous_face_count = 0;
  std::vector<IndexRange> positions;  // vertex ids
  std::vector<IndexRange> normals;    // vertex ids
  std::vector<IndexRange> faces;      // face ids (a face is listed if any of its corners differs)
  uint32_t corners_changed = 0;       // corners rewritten in place among the previous faces

  bool empty() const { return positions.empty() && normals.empty() && faces.empty(); }
  void clear();
};

// Number of elements in ranges.
uint32_t range_total(const std::vector<IndexRange>& ranges);

// The state of a vertex before a change, logged for geomorphs (see begin_touch_log()).
struct VertexState {
  uint32_t vertex = 0;
  Int3 position{};                      // grid units
  std::array<uint64_t, 3> normal_sum{};  // two's complement, see the file comment
};

class RenderMesh {
 public:
  // Starts from the base mesh on the grid of `quantizer`. Fails, as LodMesh::reset does, on a
  // mesh that is not an oriented manifold, and on positions off the grid; then the mesh is
  // empty (no vertex, no face) until the next reset.
  Status reset(const QuantizedMesh& base, const Quantizer& quantizer);

  // Room for up to this many vertices and faces without reallocation (a hint).
  void reserve(uint32_t vertices, uint32_t faces);

  // Applies or undoes one vertex split, as LodMesh::refine / coarsen (same checks; a refused
  // record leaves everything unchanged), and updates the normal sums of the vertices whose
  // faces changed. Also refused: positions off the grid. Buffers catch up in take_changes().
  Status refine(const VertexSplit& split);
  Status coarsen(const VertexSplit& split);
  // Applies the splits in order, the same as refine() on each, faster (it prefetches ahead);
  // stops at the first refused one. `applied` (may be null) receives how many were applied.
  Status refine(std::span<const VertexSplit> splits, size_t* applied);
  // Undoes the splits from the last one back, the same as coarsen() on splits.back(), then on
  // the one before it, and so on, faster (it prefetches ahead): `splits` are the last splits
  // applied, in the order they were applied. Stops at the first refused one; `undone` (may be
  // null) receives how many were undone.
  Status coarsen(std::span<const VertexSplit> splits, size_t* undone);

  // Brings positions(), normals() and faces() up to date with the mesh and returns what
  // changed in them since the previous call. Cost: proportional to the elements touched since
  // then (plus sorting them), not to the mesh size.
  ChangeSet take_changes();
  void take_changes(ChangeSet* out);  // the same, reusing out's vectors

  // The render buffers as of the last take_changes(): 3 floats per vertex (model units), 3
  // floats per vertex (unit length, or 0 for a vertex whose faces' normals cancel), 3 indices
  // per face (counter-clockwise). The first F(n) faces are LOD n.
  const std::vector<float>& positions() const { return positions_; }
  const std::vector<float>& normals() const { return normals_; }
  const std::vector<uint32_t>& faces() const { return faces_; }

  // The mesh as it is now (always current).
  const LodMesh& lod() const { return lod_; }
  const Quantizer& quantizer() const { return quantizer_; }
  uint32_t vertex_count() const { return lod_.vertex_count(); }
  uint32_t face_count() const { return lod_.face_count(); }
  uint32_t splits_applied() const { return lod_.splits_applied(); }

  // Current position (model units) and normal of vertex v < vertex_count(), computed now.
  std::array<float, 3> position_of(uint32_t v) const;
  std::array<float, 3> normal_of(uint32_t v) const;
  static std::array<float, 3> normal_from_sum(const std::array<uint64_t, 3>& sum);
  std::array<uint64_t, 3> normal_sum(uint32_t v) const {
    return {slots_[v].sum[0], slots_[v].sum[1], slots_[v].sum[2]};
  }

  // From begin_touch_log() to end_touch_log(), the first change to each vertex that existed at
  // begin logs its state before the change. end_touch_log() returns the log (in touch order).
  void begin_touch_log();
  std::vector<VertexState> end_touch_log();

 private:
  // kDirty: in dirty_vertices_ / dirty_faces_; kMoved: the vertex's position changed too.
  enum : uint8_t { kDirty = 1, kLogged = 2, kMark = 4, kMoved = 8 };

  bool on_grid(const Int3& p) const;
  bool refine_one(const VertexSplit& split, Status* error);  // refine(split), false if refused
  void log_split(const VertexSplit& split, const int32_t* old_vs);
  void mark_vertex(uint32_t v);
  void mark_moved(uint32_t v);
  void mark_face(uint32_t f);
  void log_vertex(uint32_t v, const int32_t* position);
  void log_vertex_slow(uint32_t v, const int32_t* position);
  void add_face_normal(uint32_t v, const int64_t* n);
  void sub_face_normal(uint32_t v, const int64_t* n);

  LodMesh lod_;
  Quantizer quantizer_;
  // One per vertex slot (slots of removed vertices are reused): the normal sum, the flags and
  // a copy of the grid position (equal to lod_.positions() for every vertex of the mesh), in
  // one cache line, so that a scattered vertex costs refine() and take_changes() one miss
  // instead of three.
  struct alignas(64) VertexSlot {
    uint64_t sum[3];
    uint64_t flags;
    int32_t position[3];
  };
  std::vector<VertexSlot> slots_;
  uint64_t& vflags(uint32_t v) { return slots_[v].flags; }
  std::vector<uint8_t> fflags_;    // per face slot
  // Touched since the last take_changes(), each once: the first dirty_*_count_ entries (the
  // size of each vector is room kept ahead, so that refine() appends without checks).
  std::vector<uint32_t> dirty_vertices_;
  std::vector<uint32_t> dirty_faces_;
  size_t dirty_vertex_count_ = 0;
  size_t dirty_face_count_ = 0;
  std::vector<uint32_t> fan_;      // scratch for coarsen
  FanPrefetcher prefetch_;         // for refine(span)
  std::vector<uint64_t> bits_;     // scratch for take_changes, all zero between calls
  bool logging_ = false;
  uint32_t log_vertices_ = 0;  // vertex count at begin_touch_log()
  std::vector<VertexState> log_;

  // Render buffers and their counts as of the last take_changes().
  std::vector<float> positions_;
  std::vector<float> normals_;
  std::vector<uint32_t> faces_;
  uint32_t render_vertices_ = 0;
  uint32_t render_faces_ = 0;
};

}  // namespace pm
