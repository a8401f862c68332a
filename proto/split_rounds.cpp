// Reordering a vertex-split sequence into rounds sorted by vs (see split_rounds.h).
#include "proto/split_rounds.h"

#include <algorithm>
#include <numeric>

#include "common/lod_mesh.h"

namespace pm {

Result<std::vector<uint32_t>> order_rounds_by_vs(ProgressiveMesh& pm) {
  LodMesh mesh;
  PM_RETURN_IF_ERROR(mesh.reset(pm.base));
  const uint32_t nb = pm.base_vertices();
  const size_t n = pm.vsplits.size();
  std::vector<VertexSplit> out(pm.vsplits);
  // Old vt index - nb -> new vt index; kInvalidIndex (so never "existing") until its round ends.
  std::vector<uint32_t> new_id(n, kInvalidIndex);
  std::vector<uint32_t> stamp(size_t(nb) + n, 0), corners, members, rounds;
  auto remap = [&](uint32_t v) { return v == kInvalidIndex || v < nb ? v : new_id[v - nb]; };
  uint32_t round = 0;
  for (size_t i = 0; i < n;) {
    // The round: splits i, i+1, ... while each vs (in the final numbering, which every vertex
    // created before the round already has) is free; its fan is the one at the round's start.
    ++round;
    const uint32_t n0 = mesh.vertex_count();
    members.clear();
    for (size_t j = i; j < n; ++j) {
      VertexSplit& s = out[j];
      s.vs = remap(pm.vsplits[j].vs);
      s.vl = remap(pm.vsplits[j].vl);
      s.vr = remap(pm.vsplits[j].vr);
      if (s.vs >= n0 || stamp[s.vs] == round || (s.vl != kInvalidIndex && s.vl >= n0) ||
          (s.vr != kInvalidIndex && s.vr >= n0)) {
        break;
      }
      stamp[s.vs] = round;
      mesh.corners_around(s.vs, corners);
      for (uint32_t c : corners) {
        for (uint32_t k : {c - c % 3, c - c % 3 + 1, c - c % 3 + 2}) stamp[mesh.indices()[k]] = round;
      }
      members.push_back(uint32_t(j));
    }
    if (members.empty()) members.push_back(uint32_t(i));  // a vs made by the previous split
    std::vector<VertexSplit> sorted;
    sorted.reserve(members.size());
    for (uint32_t j : members) sorted.push_back(out[j]);
    std::vector<uint32_t> order(members.size());
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(),
                     [&](uint32_t x, uint32_t y) { return sorted[x].vs < sorted[y].vs; });
    for (size_t r = 0; r < order.size(); ++r) {
      out[i + r] = sorted[order[r]];
      // Errors stay where they were: the r-th split of the round carries the error after r + 1
      // splits, so they keep decreasing along the sequence.
      out[i + r].error = pm.vsplits[i + r].error;
      out[i + r].error_model = pm.vsplits[i + r].error_model;
      new_id[members[order[r]]] = n0 + uint32_t(r);
      const Status applied = mesh.refine(out[i + r]);
      if (!applied.is_ok()) return applied;
    }
    rounds.push_back(uint32_t(members.size()));
    i += members.size();
  }
  pm.vsplits = std::move(out);
  return rounds;
}

}  // namespace pm
