// Which LOD to show for a target given as a face count, a vertex count or an error: shared by
// pmstream-client decode (over a whole ProgressiveMesh) and the streaming client (over the
// splits received so far, client/lib/streaming_mesh.h).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "common/pm.h"

namespace pm {

struct LodTarget {
  enum class Kind { kAll, kMaxFaces, kMaxVertices, kMaxError };
  Kind kind = Kind::kAll;
  uint64_t count = 0;  // kMaxFaces, kMaxVertices
  double error = 0;    // kMaxError, model units
};

struct LodChoice {
  size_t vsplits = 0;     // how many of the splits to apply
  bool satisfied = true;  // false if no LOD meets the target (then the closest is chosen)
};

// The counts and errors a choice looks at: LOD n (n = 0 .. vsplits.size()) has
// base_vertices + n vertices and faces[n] faces.
struct LodTable {
  uint32_t base_vertices = 0;
  float base_error_model = 0;
  std::span<const uint32_t> faces;          // size vsplits.size() + 1, non-decreasing
  std::span<const VertexSplit> vsplits;     // their error_model, non-increasing
};

// Model-unit error of the LOD after n splits: base_error_model for n == 0, else the error_model
// of split n - 1 (non-increasing in n).
double lod_error_model(const ProgressiveMesh& pm, size_t n);
double lod_error_model(const LodTable& table, size_t n);

// kAll: every split. kMaxFaces / kMaxVertices: the finest LOD with at most that many faces /
// vertices (the base mesh, unsatisfied, if even it has more). kMaxError: the coarsest LOD
// (fewest splits) whose model-unit error is <= error (all the splits, unsatisfied, if none is).
// Only the splits given count, so for a partial PM "all" means all received.
// Precondition: table.faces.size() == table.vsplits.size() + 1.
LodChoice choose_lod(const LodTable& table, const LodTarget& target);
LodChoice choose_lod(const ProgressiveMesh& pm, const LodTarget& target);

}  // namespace pm
