#include "bench/simplifier.h"

#include <string>

namespace pm {

void note_early_stops(SimplifyResult& r) {
  for (size_t i = 0; i < r.targets.size() && i < r.levels.size(); ++i) {
    if (r.levels[i].face_count() > r.targets[i]) {
      r.note += (r.note.empty() ? "" : "; ") + std::string("stopped early: ") +
                std::to_string(r.levels[i].face_count()) + " faces for target " +
                std::to_string(r.targets[i]);
    }
  }
}

Mesh compact_mesh(const float* positions, size_t vertex_count, const uint32_t* indices,
                  size_t index_count) {
  Mesh out;
  std::vector<uint32_t> remap(vertex_count, kInvalidIndex);
  out.indices.resize(index_count);
  for (size_t i = 0; i < index_count; ++i) {
    uint32_t& r = remap[indices[i]];
    if (r == kInvalidIndex) {
      r = uint32_t(out.positions.size() / 3);
      const float* p = positions + 3 * size_t(indices[i]);
      out.positions.insert(out.positions.end(), p, p + 3);
    }
    out.indices[i] = r;
  }
  return out;
}

}  // namespace pm
