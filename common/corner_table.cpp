#include "common/corner_table.h"

#include <algorithm>

namespace pm {

bool build_opposites(const std::vector<uint32_t>& corners, uint32_t vertex_count,
                     std::vector<uint32_t>& opposite) {
  const uint32_t n = uint32_t(corners.size());
  opposite.assign(n, kInvalidIndex);
  // Half-edges keyed by (from, to) in a CSR over `from`, so matching is O(n) without hashing.
  std::vector<uint32_t> offsets(vertex_count + 1, 0);
  for (uint32_t c = 0; c < n; ++c) ++offsets[corners[next_corner(c)] + 1];
  for (uint32_t v = 0; v < vertex_count; ++v) offsets[v + 1] += offsets[v];
  std::vector<uint32_t> fill(offsets.begin(), offsets.end() - 1);
  std::vector<uint32_t> edge_corner(n);  // the corner opposite each half-edge, grouped by from
  for (uint32_t c = 0; c < n; ++c) edge_corner[fill[corners[next_corner(c)]]++] = c;
  for (uint32_t c = 0; c < n; ++c) {
    const uint32_t from = corners[next_corner(c)], to = corners[prev_corner(c)];
    // Look for the reverse half-edge to -> from among the half-edges leaving `to`.
    uint32_t match = kInvalidIndex, same = 0;
    for (uint32_t i = offsets[to]; i < offsets[to + 1]; ++i) {
      const uint32_t d = edge_corner[i];
      if (corners[prev_corner(d)] == from) {
        if (match != kInvalidIndex) return false;  // two faces use to -> from
        match = d;
      }
    }
    for (uint32_t i = offsets[from]; i < offsets[from + 1]; ++i) {
      same += corners[prev_corner(edge_corner[i])] == to;
    }
    if (same > 1) return false;  // two faces use from -> to
    opposite[c] = match;
  }
  return true;
}

}  // namespace pm
