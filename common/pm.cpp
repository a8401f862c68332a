#include "common/pm.h"

namespace pm {

std::vector<uint32_t> lod_face_counts(const ProgressiveMesh& pm) {
  std::vector<uint32_t> counts(pm.vsplits.size() + 1);
  counts[0] = pm.base_faces();
  for (size_t i = 0; i < pm.vsplits.size(); ++i) {
    counts[i + 1] = counts[i] + pm.vsplits[i].face_count();
  }
  return counts;
}

}  // namespace pm
