// Placement snapping for VSPL encoding 2 (proto/placement_snap.h).
#include "proto/placement_snap.h"

#include <array>
#include <cstdint>
#include <vector>

#include "proto/vsplit_coding.h"

namespace pm {

void snap_placements(ProgressiveMesh& pm) {
  const uint32_t nb = pm.base_vertices();
  const uint32_t n = uint32_t(pm.vsplits.size());
  const int32_t max_value = pm.quantizer.max_value();
  // Who wrote the position vs has before split i: the base (kInvalidIndex), or split j's
  // vs_position (2 j) or vt_position (2 j + 1).
  std::vector<uint32_t> writer(size_t(nb) + n, kInvalidIndex);
  std::vector<uint32_t> source(n);
  for (uint32_t i = 0; i < n; ++i) {
    const uint32_t vs = pm.vsplits[i].vs;
    source[i] = writer[vs];
    writer[vs] = 2 * i;
    writer[size_t(nb) + i] = 2 * i + 1;
  }
  // Finest split first: its vs and vt positions are final, the one it moves is not read yet.
  for (uint32_t i = n; i-- > 0;) {
    const VertexSplit& s = pm.vsplits[i];
    const uint32_t w = source[i];
    int32_t* before = w == kInvalidIndex ? &pm.base.positions[3 * size_t(s.vs)]
                      : w % 2 == 0       ? pm.vsplits[w / 2].vs_position.data()
                                         : pm.vsplits[w / 2].vt_position.data();
    const uint32_t j = nearest_segment_point(before, s.vs_position, s.vt_position);
    std::array<int64_t, 3> d;
    for (int a = 0; a < 3; ++a) {
      d[size_t(a)] = int64_t(s.vt_position[size_t(a)]) - s.vs_position[size_t(a)];
    }
    const int64_t step = offset_step(d, kOffsetStepShift);
    if (step == 1) continue;
    std::array<int32_t, 3> snapped;
    bool inside = true;
    for (int a = 0; a < 3; ++a) {
      const int64_t on_edge =
          segment_point(s.vs_position[size_t(a)], s.vt_position[size_t(a)], int(j));
      const int64_t p = on_edge + step * div_round(before[a] - on_edge, step);
      inside = inside && p >= 0 && p <= max_value;
      snapped[size_t(a)] = int32_t(p);
    }
    if (!inside || nearest_segment_point(snapped.data(), s.vs_position, s.vt_position) != j) {
      continue;
    }
    for (int a = 0; a < 3; ++a) before[a] = snapped[size_t(a)];
  }
}

}  // namespace pm
