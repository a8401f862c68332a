// Renumbering the base mesh of a progressive mesh, so that the PM follows the vertex and face
// order of a base mesh codec (Draco renumbers both) instead of carrying a mapping table.
//
// Vertex splits reference vertices only (vs, vl, vr), never faces, and LodMesh uses only the
// oriented triangles of the base (not the face order, nor which corner of a face comes first),
// so a renumbered PM reconstructs the same mesh up to renumbering. Vertices >= base_vertices are
// created by the splits in order and keep their numbers.
//
// The finest-LOD checksum (common/checksum.h) covers vertex and face order, so it must be
// computed after renumbering. Server order: build the PM, encode the base, decode it, renumber
// the PM to follow the decoded base (renumber_base_to_match), then compute the checksum and
// encode the file.
#pragma once

#include <cstdint>
#include <vector>

#include "common/mesh.h"
#include "common/pm.h"
#include "common/status.h"

namespace pm {

// How a renumbered base relates to the old one.
struct BaseRenumbering {
  std::vector<uint32_t> new_index_of_old_vertex;  // size base_vertices, a permutation
  std::vector<uint32_t> face_order;               // new face j is old face face_order[j]
  // New face j's corner k is old face face_order[j]'s corner (k + face_rotation[j]) % 3, values
  // 0-2. Empty means no rotation. Rotating keeps the orientation.
  std::vector<uint8_t> face_rotation;
};

// Permutes the base vertices and faces of pm (and rotates faces as told) and remaps every
// vsplit's vs, vl and vr that are < base_vertices. Fails with kInvalidArgument, leaving pm
// unchanged, if new_index_of_old_vertex or face_order is not a permutation of the right size,
// or face_rotation is neither empty nor one value in [0, 2] per face.
Status renumber_base(ProgressiveMesh& pm, const std::vector<uint32_t>& new_index_of_old_vertex,
                     const std::vector<uint32_t>& face_order,
                     const std::vector<uint8_t>& face_rotation = {});
Status renumber_base(ProgressiveMesh& pm, const BaseRenumbering& renumbering);

// Finds a renumbering that turns `base` into `target` exactly: same vertex positions, and the
// same faces with the same corner order. `target` must be `base` renumbered (e.g. decoded by a
// codec); vertices at equal positions are told apart by the faces around them (any mapping
// that keeps positions and oriented faces is equally valid for the vsplits). Fails with
// kCorrupt, naming the first face or vertex that has no counterpart, if the counts differ, a
// face of one has no face with the same positions in the other, or the adjacency differs
// (e.g. the codec flipped or merged something).
Result<BaseRenumbering> match_base_mesh(const QuantizedMesh& base, const QuantizedMesh& target);

// match_base_mesh(pm.base, target), then renumber_base. Afterwards pm.base == target exactly.
// On failure pm is unchanged.
Status renumber_base_to_match(ProgressiveMesh& pm, const QuantizedMesh& target);

}  // namespace pm
