#include "client/lib/lod_select.h"

#include <algorithm>
#include <cassert>
#include <vector>

namespace pm {

double lod_error_model(const LodTable& table, size_t n) {
  return n == 0 ? table.base_error_model : table.vsplits[n - 1].error_model;
}

double lod_error_model(const ProgressiveMesh& pm, size_t n) {
  return n == 0 ? pm.base_error_model : pm.vsplits[n - 1].error_model;
}

LodChoice choose_lod(const LodTable& table, const LodTarget& target) {
  assert(table.faces.size() == table.vsplits.size() + 1);
  const size_t all = table.vsplits.size();
  LodChoice c;
  switch (target.kind) {
    case LodTarget::Kind::kAll:
      c.vsplits = all;
      break;
    case LodTarget::Kind::kMaxFaces: {
      // Face counts never decrease along the splits, so the answer is a binary search.
      const auto it = std::upper_bound(table.faces.begin(), table.faces.end(), target.count);
      c.satisfied = it != table.faces.begin();
      c.vsplits = c.satisfied ? size_t(it - table.faces.begin()) - 1 : 0;
      break;
    }
    case LodTarget::Kind::kMaxVertices: {
      const uint64_t base = table.base_vertices;
      c.satisfied = target.count >= base;
      c.vsplits = c.satisfied ? size_t(std::min<uint64_t>(target.count - base, all)) : 0;
      break;
    }
    case LodTarget::Kind::kMaxError: {
      // Errors never increase along the splits: find the first LOD at or below the target.
      size_t lo = 0, hi = all + 1;  // answer in [lo, hi); hi == all + 1 means none
      while (lo < hi) {
        const size_t mid = lo + (hi - lo) / 2;
        if (lod_error_model(table, mid) <= target.error) {
          hi = mid;
        } else {
          lo = mid + 1;
        }
      }
      c.satisfied = lo <= all;
      c.vsplits = std::min(lo, all);
      break;
    }
  }
  return c;
}

LodChoice choose_lod(const ProgressiveMesh& pm, const LodTarget& target) {
  const std::vector<uint32_t> faces = lod_face_counts(pm);
  LodTable table;
  table.base_vertices = pm.base_vertices();
  table.base_error_model = pm.base_error_model;
  table.faces = faces;
  table.vsplits = pm.vsplits;
  return choose_lod(table, target);
}

}  // namespace pm
