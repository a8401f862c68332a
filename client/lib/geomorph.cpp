#include "client/lib/geomorph.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstring>

namespace pm {

namespace {

std::array<float, 3> to_model(const Quantizer& q, const Int3& g) {
  return {float(q.to_model(g[0], 0)), float(q.to_model(g[1], 1)), float(q.to_model(g[2], 2))};
}

void append(std::vector<float>& out, const std::array<float, 3>& v) {
  out.insert(out.end(), v.begin(), v.end());
}

}  // namespace

Geomorph Geomorph::build(const RenderMesh& at_j, std::span<const VertexSplit> splits,
                         std::vector<VertexState> log) {
  Geomorph g;
  const uint32_t nv_j = at_j.vertex_count();
  const uint32_t nv_i = nv_j - uint32_t(splits.size());
  g.lod_to_ = at_j.splits_applied();
  g.lod_from_ = g.lod_to_ - uint32_t(splits.size());
  g.vertex_count_ = nv_j;
  g.face_count_ = at_j.face_count();
  const Quantizer& q = at_j.quantizer();
  const std::vector<int32_t>& pos = at_j.lod().positions();
  auto current = [&](uint32_t v) {
    return Int3{pos[3 * size_t(v)], pos[3 * size_t(v) + 1], pos[3 * size_t(v) + 2]};
  };

  // The LOD-i state of vertex u < nv_i: logged before its first change, else still current.
  std::sort(log.begin(), log.end(),
            [](const VertexState& a, const VertexState& b) { return a.vertex < b.vertex; });
  auto state_at_i = [&](uint32_t u) {
    const auto it = std::lower_bound(log.begin(), log.end(), u, [](const VertexState& s, uint32_t v) {
      return s.vertex < v;
    });
    if (it != log.end() && it->vertex == u) return *it;
    return VertexState{u, current(u), at_j.normal_sum(u)};
  };

  // Ancestors of the new vertices: split k made vertex nv_i + k out of splits[k].vs.
  std::vector<uint32_t> ancestor(splits.size());
  for (size_t k = 0; k < splits.size(); ++k) {
    const uint32_t vs = splits[k].vs;
    assert(vs < nv_i + k);
    ancestor[k] = vs < nv_i ? vs : ancestor[vs - nv_i];
  }

  auto add = [&](uint32_t v, const VertexState& start) {
    const std::array<float, 3> p0 = to_model(q, start.position), p1 = at_j.position_of(v);
    const std::array<float, 3> n0 = RenderMesh::normal_from_sum(start.normal_sum),
                               n1 = at_j.normal_of(v);
    if (p0 == p1 && n0 == n1) return;  // does not move
    g.vertices_.push_back(v);
    append(g.start_positions_, p0);
    append(g.end_positions_, p1);
    append(g.start_normals_, n0);
    append(g.end_normals_, n1);
  };
  for (const VertexState& s : log) {
    if (s.vertex < nv_i) add(s.vertex, s);
  }
  for (uint32_t k = 0; k < splits.size(); ++k) add(nv_i + k, state_at_i(ancestor[k]));
  return g;
}

void Geomorph::evaluate(float alpha, float* positions, float* normals) const {
  const float a = std::clamp(alpha, 0.0f, 1.0f), b = 1.0f - a;
  const size_t n = vertices_.size();
  const float* s = start_positions_.data();
  const float* e = end_positions_.data();
  for (size_t m = 0; m < n; ++m) {
    float* out = positions + 3 * size_t(vertices_[m]);
    for (int k = 0; k < 3; ++k) out[k] = b * s[3 * m + k] + a * e[3 * m + k];
  }
  if (normals == nullptr) return;
  const float* sn = start_normals_.data();
  const float* en = end_normals_.data();
  for (size_t m = 0; m < n; ++m) {
    float* out = normals + 3 * size_t(vertices_[m]);
    // The ends exactly; between, the normalized lerp (the end normal if it cancels out).
    if (a == 0.0f || a == 1.0f) {
      std::memcpy(out, (a == 0.0f ? sn : en) + 3 * m, 3 * sizeof(float));
      continue;
    }
    float v[3];
    for (int k = 0; k < 3; ++k) v[k] = b * sn[3 * m + k] + a * en[3 * m + k];
    const float len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (len > 1e-20f) {
      for (int k = 0; k < 3; ++k) out[k] = v[k] / len;
    } else {
      std::memcpy(out, en + 3 * m, 3 * sizeof(float));
    }
  }
}

}  // namespace pm
