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
  // A group is scanned whole for each lookup, which is quadratic in a vertex's valence (a fan
  // of 20000 faces took seconds): large groups are sorted by end vertex and searched instead.
  constexpr uint32_t kMaxScan = 16;
  const auto end_of = [&corners](uint32_t d) { return corners[prev_corner(d)]; };
  for (uint32_t v = 0; v < vertex_count; ++v) {
    if (offsets[v + 1] - offsets[v] <= kMaxScan) continue;
    std::sort(edge_corner.begin() + offsets[v], edge_corner.begin() + offsets[v + 1],
              [&end_of](uint32_t x, uint32_t y) { return end_of(x) < end_of(y); });
  }
  // The half-edges from -> to: how many there are, and (if any) the corner opposite the first.
  const auto find = [&](uint32_t from, uint32_t to, uint32_t* first) -> uint32_t {
    const uint32_t* begin = edge_corner.data() + offsets[from];
    const uint32_t* end = edge_corner.data() + offsets[from + 1];
    if (end - begin > kMaxScan) {
      begin = std::partition_point(begin, end, [&](uint32_t d) { return end_of(d) < to; });
      end = std::partition_point(begin, end, [&](uint32_t d) { return end_of(d) == to; });
      if (begin != end) *first = *begin;
      return uint32_t(end - begin);
    }
    uint32_t count = 0;
    for (const uint32_t* p = begin; p < end; ++p) {
      if (end_of(*p) == to && count++ == 0) *first = *p;
    }
    return count;
  };
  for (uint32_t c = 0; c < n; ++c) {
    const uint32_t from = corners[next_corner(c)], to = corners[prev_corner(c)];
    // The reverse half-edge to -> from, among the half-edges leaving `to`.
    uint32_t match = kInvalidIndex, same = kInvalidIndex;
    if (find(to, from, &match) > 1) return false;  // two faces use to -> from
    if (find(from, to, &same) > 1) return false;   // two faces use from -> to
    opposite[c] = match;
  }
  return true;
}

}  // namespace pm
