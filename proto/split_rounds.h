// Independent rounds of vertex splits (Pajarola & Rossignac, "Compressed progressive meshes",
// 2000): consecutive splits whose vs are existing vertices, pairwise not adjacent, commute,
// so a round can be sent in increasing vs order and its vs coded as gaps (PROTOCOL.md 3.6.5).
#pragma once

#include <cstdint>
#include <vector>

#include "common/pm.h"
#include "common/status.h"

namespace pm {

// Splits pm.vsplits greedily into maximal runs of consecutive splits in which every vs exists
// before the run and is neither the vs nor a neighbour of an earlier vs of the run, sorts each
// run by vs, and renumbers the new vertices (and every later reference to them) to follow.
// Errors stay in place (the k-th split of a run keeps the k-th error), so they still do not
// increase along the sequence.
// The finest mesh is the same up to vertex and face numbering, so call it before the checksum
// (prepare_for_encoding does, for the coded encoding). Returns the run lengths. Fails, leaving
// pm unchanged, if a split does not apply (LodMesh::refine).
Result<std::vector<uint32_t>> order_rounds_by_vs(ProgressiveMesh& pm);

}  // namespace pm
