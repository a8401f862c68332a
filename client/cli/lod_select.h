// Which LOD `pmstream-client decode` writes for --faces, --vertices or --error.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "common/pm.h"

namespace pm::cli {

struct LodTarget {
  enum class Kind { kAll, kMaxFaces, kMaxVertices, kMaxError };
  Kind kind = Kind::kAll;
  uint64_t count = 0;  // kMaxFaces, kMaxVertices
  double error = 0;    // kMaxError, model units
};

struct LodChoice {
  size_t vsplits = 0;     // how many of pm's vsplits to apply
  bool satisfied = true;  // false if no LOD of pm meets the target (then the closest is chosen)
};

// Model-unit error of the LOD after n splits: base_error_model for n == 0, else the error_model
// of split n - 1 (non-increasing in n).
double lod_error_model(const ProgressiveMesh& pm, size_t n);

// kAll: every split in pm. kMaxFaces / kMaxVertices: the finest LOD with at most that many
// faces / vertices (the base mesh, unsatisfied, if even it has more). kMaxError: the coarsest
// LOD (fewest splits) whose model-unit error is <= error (all of pm's splits, unsatisfied, if
// none is). Only the splits in pm count, so for a partial PM "all" means all received.
LodChoice choose_lod(const ProgressiveMesh& pm, const LodTarget& target);

}  // namespace pm::cli
