// Corner-table helpers (Rossignac): corner c = 3 f + k is face f's k-th vertex slot.
// For corner c at vertex v of face (v, a, b), a = vertex(next(c)), b = vertex(prev(c)), and the
// corner opposite(c) is the far corner of the face across edge (a, b).
//
// Walking around v: turn_next(c) crosses edge (v, a) and lands in the face whose previous vertex
// is a; turn_prev(c) crosses (v, b). An open fan is walked from the face whose (v, b) edge is a
// border (fan start) in turn_next order to the face whose (v, a) edge is a border.
#pragma once

#include <cstdint>
#include <vector>

#include "common/mesh.h"

namespace pm {

inline uint32_t next_corner(uint32_t c) { return c % 3 == 2 ? c - 2 : c + 1; }
inline uint32_t prev_corner(uint32_t c) { return c % 3 == 0 ? c + 2 : c - 1; }

// The corner of v in the face across edge (v, vertex(next(c))), or kInvalidIndex at a border.
inline uint32_t turn_next(const uint32_t* opposite, uint32_t c) {
  const uint32_t o = opposite[prev_corner(c)];
  return o == kInvalidIndex ? kInvalidIndex : prev_corner(o);
}
// The corner of v in the face across edge (v, vertex(prev(c))), or kInvalidIndex at a border.
inline uint32_t turn_prev(const uint32_t* opposite, uint32_t c) {
  const uint32_t o = opposite[next_corner(c)];
  return o == kInvalidIndex ? kInvalidIndex : next_corner(o);
}

// Appends the corners around the vertex of corner c to `out`, in turn_next order from the fan
// start. Returns true if the fan is closed (an interior vertex). At most `limit` corners are
// visited, so a damaged table cannot loop forever.
inline bool collect_fan(const uint32_t* opposite, uint32_t c, std::vector<uint32_t>& out,
                        uint32_t limit) {
  uint32_t start = c;
  bool closed = false;
  for (uint32_t i = 0; i < limit; ++i) {
    const uint32_t p = turn_prev(opposite, start);
    if (p == kInvalidIndex) break;
    if (p == c) {
      closed = true;
      break;
    }
    start = p;
  }
  uint32_t cur = start;
  for (uint32_t i = 0; i < limit && cur != kInvalidIndex; ++i) {
    out.push_back(cur);
    cur = turn_next(opposite, cur);
    if (cur == start) break;
  }
  return closed;
}

// Builds opposite[] for the triangles in `corners` (3 per face). Returns false if a directed
// edge appears twice or an undirected edge has more than two faces (not an oriented manifold
// with boundary). Unmatched edges get kInvalidIndex.
bool build_opposites(const std::vector<uint32_t>& corners, uint32_t vertex_count,
                     std::vector<uint32_t>& opposite);

}  // namespace pm
