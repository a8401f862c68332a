// Geomorphs (Hoppe, "Progressive Meshes", 1996, section 4.2): a smooth transition between two
// LODs i < j. The connectivity is LOD j's throughout; every vertex of LOD j moves from the
// position of its ancestor in LOD i (the vertex it came from by the splits i..j-1: follow vt to
// vs back through those splits; for a vertex of LOD i, itself as it was in LOD i) to its own
// position in LOD j. At alpha = 0 the mesh looks exactly like LOD i (the faces that the splits
// added are degenerate), at alpha = 1 it is LOD j.
//
// Only the vertices whose position or normal differs between the two ends are stored, so
// evaluating is one lerp pass over them, and a renderer uploads just those (vertices()).
// Normals: lerp of the ancestor's LOD-i normal and the vertex's LOD-j normal, normalized
// (both ends are area-weighted normals, client/lib/render_mesh.h); exactly the end normals at
// alpha 0 and 1.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "client/lib/render_mesh.h"
#include "common/pm.h"

namespace pm {

class Geomorph {
 public:
  Geomorph() = default;

  // Builds the geomorph for a mesh that was refined from LOD i to LOD j = at_j.splits_applied()
  // by `splits` (the records i .. j-1) with at_j's touch log on (begin_touch_log() at LOD i;
  // `log` is what end_touch_log() returned at LOD j).
  static Geomorph build(const RenderMesh& at_j, std::span<const VertexSplit> splits,
                        std::vector<VertexState> log);

  uint32_t lod_from() const { return lod_from_; }
  uint32_t lod_to() const { return lod_to_; }
  uint32_t vertex_count() const { return vertex_count_; }  // of LOD j
  uint32_t face_count() const { return face_count_; }      // of LOD j

  // The moving vertices (ascending ids) and, 3 floats each, their positions and normals at
  // alpha 0 and 1.
  const std::vector<uint32_t>& vertices() const { return vertices_; }
  const std::vector<float>& start_positions() const { return start_positions_; }
  const std::vector<float>& end_positions() const { return end_positions_; }
  const std::vector<float>& start_normals() const { return start_normals_; }
  const std::vector<float>& end_normals() const { return end_normals_; }

  // Writes the moving vertices' entries of `positions` (and of `normals` unless null), arrays
  // of 3 * vertex_count() floats whose other entries hold LOD j's data (e.g. copies of
  // RenderMesh::positions() / normals() at LOD j): position (1 - alpha) * start + alpha * end,
  // so exactly start at 0 and end at 1. alpha is clamped to [0, 1].
  void evaluate(float alpha, float* positions, float* normals) const;

 private:
  uint32_t lod_from_ = 0, lod_to_ = 0;
  uint32_t vertex_count_ = 0, face_count_ = 0;
  std::vector<uint32_t> vertices_;
  std::vector<float> start_positions_, end_positions_;
  std::vector<float> start_normals_, end_normals_;
};

}  // namespace pm
