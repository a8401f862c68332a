// Helpers for tests of the PM builder and reconstruction.
#pragma once

#include <algorithm>
#include <array>
#include <vector>

#include "common/mesh.h"

namespace pm::test {

// Oriented triangles as position triples, each rotated to its smallest rotation, sorted: two
// meshes with equal keys have the same oriented triangles up to vertex and face renumbering.
inline std::vector<std::array<int32_t, 9>> triangle_keys(const QuantizedMesh& m) {
  std::vector<std::array<int32_t, 9>> keys;
  keys.reserve(m.face_count());
  for (uint32_t f = 0; f < m.face_count(); ++f) {
    std::array<int32_t, 9> best{};
    for (int r = 0; r < 3; ++r) {
      std::array<int32_t, 9> k;
      for (int j = 0; j < 3; ++j) {
        const uint32_t v = m.indices[3 * f + (r + j) % 3];
        for (int a = 0; a < 3; ++a) k[3 * j + a] = m.positions[3 * v + a];
      }
      if (r == 0 || k < best) best = k;
    }
    keys.push_back(best);
  }
  std::sort(keys.begin(), keys.end());
  return keys;
}

}  // namespace pm::test
