// Reordering a vertex-split sequence into rounds sorted by vs (see split_rounds.h).
#include "proto/split_rounds.h"

#include <algorithm>
#include <numeric>
#include <utility>

#include "common/lod_mesh.h"
#include "proto/vsplit_coding.h"

namespace pm {

namespace {

// Whether a split whose vs has the closed canonical fan `nbrs` has its wings the wrong way
// round for VSPL encodings 4 and 5 (PROTOCOL.md 3.6.5): vl after vr.
bool wings_backwards(const std::vector<uint32_t>& nbrs, const VertexSplit& s) {
  const auto l = std::find(nbrs.begin(), nbrs.end(), s.vl);
  const auto r = std::find(nbrs.begin(), nbrs.end(), s.vr);
  return l != nbrs.end() && r != nbrs.end() && l > r;
}

}  // namespace

Result<std::vector<uint32_t>> order_rounds_by_vs(ProgressiveMesh& pm) {
  LodMesh mesh;
  PM_RETURN_IF_ERROR(mesh.reset(pm.base));
  const uint32_t nb = pm.base_vertices();
  const size_t n = pm.vsplits.size();
  std::vector<VertexSplit> out(pm.vsplits);
  // Old vertex index -> new one: the base vertices keep theirs, a split's vt (old index nb + j)
  // is kInvalidIndex (never "existing") until its round ends. A split turned round (vs and vt
  // exchanged) also exchanges what its two vertices are called from then on.
  std::vector<uint32_t> new_id(size_t(nb) + n, kInvalidIndex);
  std::iota(new_id.begin(), new_id.begin() + nb, 0u);
  std::vector<uint32_t> stamp(size_t(nb) + n, 0), corners, members, rounds, nbrs;
  std::vector<uint8_t> backwards;  // per member: its wings are to be turned round
  auto remap = [&](uint32_t v) { return v == kInvalidIndex ? v : new_id[v]; };
  uint32_t round = 0;
  for (size_t i = 0; i < n;) {
    // The round: splits i, i+1, ... while each vs (in the final numbering, which every vertex
    // created before the round already has) is free; its fan is the one at the round's start.
    ++round;
    const uint32_t n0 = mesh.vertex_count();
    members.clear();
    backwards.clear();
    for (size_t j = i; j < n; ++j) {
      VertexSplit& s = out[j];
      s.vs = remap(pm.vsplits[j].vs);
      s.vl = remap(pm.vsplits[j].vl);
      s.vr = remap(pm.vsplits[j].vr);
      if (s.vs >= n0 || stamp[s.vs] == round || (s.vl != kInvalidIndex && s.vl >= n0) ||
          (s.vr != kInvalidIndex && s.vr >= n0)) {
        break;
      }
      // vs and its ring are taken for the round; the fan also tells the wings' order.
      stamp[s.vs] = round;
      const bool closed = canonical_fan(mesh, s.vs, corners, nbrs);
      for (uint32_t v : nbrs) stamp[v] = round;
      members.push_back(uint32_t(j));
      backwards.push_back(closed && wings_backwards(nbrs, s));
    }
    if (members.empty()) {  // not a valid split here: mesh.refine() below says why
      members.push_back(uint32_t(i));
      backwards.push_back(0);
    }
    std::vector<VertexSplit> sorted;
    sorted.reserve(members.size());
    for (uint32_t j : members) sorted.push_back(out[j]);
    std::vector<uint32_t> order(members.size());
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(),
                     [&](uint32_t x, uint32_t y) { return sorted[x].vs < sorted[y].vs; });
    for (size_t r = 0; r < order.size(); ++r) {
      VertexSplit& s = out[i + r];
      s = sorted[order[r]];
      // Errors stay where they were: the r-th split of the round carries the error after r + 1
      // splits, so they keep decreasing along the sequence.
      s.error = pm.vsplits[i + r].error;
      s.error_model = pm.vsplits[i + r].error_model;
      const uint32_t j = members[order[r]];
      new_id[size_t(nb) + j] = n0 + uint32_t(r);
      if (backwards[order[r]]) {
        // Turned round: vs(after) and vt exchange places, and so do vl and vr (the faces
        // (vs, vt, vl) and (vt, vs, vr) stay the same faces). The vertex the old records
        // call vs is then the new one, and the one they call vt keeps vs's index.
        std::swap(s.vs_position, s.vt_position);
        std::swap(s.vl, s.vr);
        new_id[pm.vsplits[j].vs] = n0 + uint32_t(r);
        new_id[size_t(nb) + j] = s.vs;
      }
      const Status applied = mesh.refine(s);
      if (!applied.is_ok()) return applied;
    }
    rounds.push_back(uint32_t(members.size()));
    i += members.size();
  }
  pm.vsplits = std::move(out);
  return rounds;
}

}  // namespace pm
