// A progressive mesh in memory (Hoppe 1996): a base mesh plus the ordered vertex splits that
// refine it, one at a time, back to the full mesh.
//
// Numbering ("PM order"): the base mesh owns vertices [0, base_vertices) and faces
// [0, base_faces). Vertex split i creates vertex base_vertices + i and appends its one or two
// new faces to the face array, so every LOD is a prefix of the vertex array and of the face
// array. The only in-place changes are corners of faces around vs that move from vs to vt.
//
/*
            vl                        vl
           /  \                      / | \
          /    \        vsplit      /  |  \
   ... vs ------ ...   ------->  .. vs---vt ..    new faces: (vs, vt, vl) and (vt, vs, vr)
          \    /        <-------    \  |  /
           \  /          ecol        \ | /
            vr                        vr
*/
//
// Which faces around vs move to vt: walking around vs from the face whose previous corner is
// vl (face (vs, x, vl)) across edge (vs, x) to the next face, up to and including the face whose
// next corner is vr (face (vs, vr, y)). See lod_mesh.cpp for the border cases.
#pragma once

#include <cstdint>
#include <vector>

#include "common/mesh.h"
#include "common/quantize.h"

namespace pm {

struct VertexSplit {
  uint32_t vs = kInvalidIndex;  // the vertex that splits (exists before the split)
  uint32_t vl = kInvalidIndex;  // left wing: new face (vs, vt, vl); kInvalidIndex if absent
  uint32_t vr = kInvalidIndex;  // right wing: new face (vt, vs, vr); kInvalidIndex if absent
  Int3 vs_position{};           // position of vs after the split (grid units)
  Int3 vt_position{};           // position of the new vertex vt (grid units)
  // Error of the mesh after this split: the largest collapse error among the collapses still
  // applied (so it never increases along the sequence).
  float error = 0;        // quadric error, in squared grid units
  float error_model = 0;  // estimate of the RMS geometric distance, in model units
  uint8_t face_count() const { return uint8_t((vl != kInvalidIndex) + (vr != kInvalidIndex)); }
};

struct ProgressiveMesh {
  Quantizer quantizer;
  QuantizedMesh base;              // LOD 0, in PM order
  std::vector<VertexSplit> vsplits;
  float base_error = 0;            // error of the base mesh (same units as VertexSplit::error)
  float base_error_model = 0;

  uint32_t base_vertices() const { return base.vertex_count(); }
  uint32_t base_faces() const { return base.face_count(); }
  uint32_t full_vertices() const { return base_vertices() + uint32_t(vsplits.size()); }
};

// Per-LOD counts: lod_faces(pm)[n] is the face count after n vertex splits (size vsplits + 1).
std::vector<uint32_t> lod_face_counts(const ProgressiveMesh& pm);

}  // namespace pm
