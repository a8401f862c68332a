// Progressive-mesh construction by quadric-error edge collapse.
//   Garland & Heckbert, "Surface Simplification Using Quadric Error Metrics", SIGGRAPH 1997.
//   Hoppe, "Progressive Meshes", SIGGRAPH 1996 (the vertex-split records).
//   Chen & Hu 2006 (area-weighted average quadric), Dey et al. 1999 (link condition).
//
// The mesh lives in a corner table (corner_table.h). Every edge has one heap entry, stored
// under its canonical corner (the smaller of its two corners, or its only one on a border),
// with the collapse's cost and target. The cheapest entry is checked for legality when it comes
// to the top; after a collapse every edge around the surviving vertex is re-costed. When the heap
// runs dry, all remaining edges are re-costed once more in case a neighbour's change made one
// legal again, until a sweep collapses nothing.
//
// Speed: the heap order jumps around the mesh, so the neighbourhood of each collapse is seldom
// in the cache and much of the time goes to waiting for memory. Costing an edge therefore
// walks no fans: the placement's star terms (memoryless quadric, volume constraint) come from
// per-vertex sums over each star (StarSum), kept up to date by each collapse, less the edge's
// wing faces. The re-costing after a collapse fetches what all its edges need at once
// (quadrics, star sums, positions and heap slots prefetched), so the misses overlap. The
// arrays read at random sit on transparent huge pages (fewer TLB misses); each vertex's
// position and quadric share one 128-byte record (VertexData: two lines, not three or four);
// and the heap is 8-ary with each sibling group on one cache line (a third of the levels of a
// binary heap) and (cost, id) compared as one 64-bit key.
//
// This file: the entry point, the setup (quadrics, star sums, the first costs) and the
// vsplits made from the collapse records. pm_builder_internal.h lists the other parts.
#include "common/pm_builder.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/pm_builder_internal.h"

namespace pm {

namespace pm_builder {

Status Builder::init() {
  for (uint32_t c = 0; c < 3 * nf_; ++c) {
    if (corners_[c] >= nv_) return Status::invalid_argument("face " + std::to_string(c / 3) + " has a bad index");
    if (corners_[c] == corners_[next_corner(c)]) {
      return Status::invalid_argument("face " + std::to_string(c / 3) + " repeats a vertex");
    }
  }
  reserve_huge(opposite_, 3 * size_t(nf_));
  if (!build_opposites(corners_, nv_, opposite_)) {
    return Status::invalid_argument("mesh is not an oriented manifold (clean it first)");
  }
  reserve_huge(vertex_corner_, nv_);
  vertex_corner_.assign(nv_, kInvalidIndex);
  std::vector<uint32_t> count(nv_, 0);
  for (uint32_t c = 0; c < 3 * nf_; ++c) {
    vertex_corner_[corners_[c]] = c;
    ++count[corners_[c]];
  }
  for (uint32_t v = 0; v < nv_; ++v) {
    if (vertex_corner_[v] == kInvalidIndex) {
      return Status::invalid_argument("vertex " + std::to_string(v) + " is used by no face");
    }
    fan_of(v, fan_a_);
    if (fan_a_.size() != count[v]) {
      return Status::invalid_argument("vertex " + std::to_string(v) + " is non-manifold");
    }
  }
  live_faces_ = nf_;

  // Plane quadrics of the faces, and perpendicular planes along borders.
  for (uint32_t f = 0; f < nf_; ++f) {
    const uint32_t* v = &corners_[3 * f];
    const Vec3 p0 = point(v[0]), p1 = point(v[1]), p2 = point(v[2]);
    const Quadric q = triangle_quadric(p0, p1, p2);
    // Exact: the coordinates are integers below 2^24, so the products fit a double's mantissa.
    const Vec3 n0 = cross(sub(p1, p0), sub(p2, p0));
    if (n0[0] == 0 && n0[1] == 0 && n0[2] == 0) ++zero_area_faces_;
    for (int k = 0; k < 3; ++k) vert_[v[k]].q += q;
    for (int k = 0; k < 3; ++k) {
      const uint32_t c = 3 * f + k;
      if (opposite_[c] != kInvalidIndex) continue;
      const uint32_t a = corners_[next_corner(c)], b = corners_[prev_corner(c)];
      const Vec3 pa = point(a), pb = point(b);
      const Vec3 e = sub(pb, pa);
      const Vec3 n = cross(sub(p1, p0), sub(p2, p0));
      Vec3 m = cross(e, n);
      const double len = length(m);
      if (len == 0) continue;
      m = {m[0] / len, m[1] / len, m[2] / len};
      Quadric bq = Quadric::plane(m, -dot(m, pa), opt_.boundary_weight * dot(e, e));
      vert_[a].q += bq;
      vert_[b].q += bq;
    }
  }
  if (uses_stars()) {
    reserve_huge(star_, nv_);
    star_.assign(nv_, StarSum{});
    for (uint32_t f = 0; f < nf_; ++f) {
      const StarSum t = face_term_of(f);
      for (int k = 0; k < 3; ++k) star_[corners_[3 * f + k]] += t;
    }
  }
  reserve_huge(collapses_, nv_);  // 24 MB on a 1M-face mesh: else 6000 page faults
  recost_all();
  return Status::ok();
}

void Builder::count_components(const QuantizedMesh& mesh, BuildStats* stats) {
  stats->zero_area_faces = zero_area_faces_;
  // Union-find over the input's vertices (stamp_ as the parents): after mesh_clean every
  // vertex has one fan, so faces that share a vertex are connected through edges.
  std::vector<uint32_t>& parent = stamp_;
  for (uint32_t v = 0; v < nv_; ++v) parent[v] = v;
  auto find = [&](uint32_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];  // path halving
    return v;
  };
  for (uint32_t f = 0; f < nf_; ++f) {
    const uint32_t* t = &mesh.indices[3 * size_t(f)];
    const uint32_t r0 = find(t[0]);
    for (int k = 1; k < 3; ++k) {
      const uint32_t r = find(t[k]);
      if (r != r0) parent[std::max(r, r0)] = std::min(r, r0);  // roots stay the smallest id
    }
  }
  // Number the components in the order of their smallest vertex.
  std::vector<uint32_t> component(nv_);
  uint32_t n = 0;
  for (uint32_t v = 0; v < nv_; ++v) {
    const uint32_t r = find(v);
    component[v] = r == v ? n++ : component[r];
  }
  struct Part {
    uint32_t input_faces = 0, base_faces = 0;
    bool open = false;
    Int3 lo{INT32_MAX, INT32_MAX, INT32_MAX}, hi{INT32_MIN, INT32_MIN, INT32_MIN};
  };
  std::vector<Part> parts(n);
  for (uint32_t v = 0; v < nv_; ++v) {
    Part& p = parts[component[v]];
    for (int k = 0; k < 3; ++k) {
      p.lo[k] = std::min(p.lo[k], mesh.positions[3 * size_t(v) + k]);
      p.hi[k] = std::max(p.hi[k], mesh.positions[3 * size_t(v) + k]);
    }
  }
  for (uint32_t f = 0; f < nf_; ++f) ++parts[component[mesh.indices[3 * size_t(f)]]].input_faces;
  // The mesh left: its faces keep their slots, and their vertices their ids.
  for (uint32_t c = 0; c < 3 * nf_; ++c) {
    if (corners_[c] == kInvalidIndex) continue;
    Part& p = parts[component[corners_[c]]];
    if (c % 3 == 0) ++p.base_faces;
    if (opposite_[c] == kInvalidIndex) p.open = true;
  }
  stats->components = n;
  for (const Part& p : parts) {
    const bool at_minimum = p.base_faces == (p.open ? 1u : 4u);
    if (!p.open) ++stats->closed_components;
    if (at_minimum) ++(p.open ? stats->open_at_minimum : stats->closed_at_minimum);
    if (p.base_faces == p.input_faces) {
      ++stats->unsimplified_components;
      stats->unsimplified_faces += p.base_faces;
    }
    bool small = !at_minimum;
    for (int k = 0; k < 3; ++k) small = small && p.hi[k] - p.lo[k] <= kSmallComponentSteps;
    if (small) {
      ++stats->small_components;
      stats->small_component_faces += p.base_faces;
    }
  }
}

ProgressiveMesh Builder::finish() const {
  ProgressiveMesh pm;
  pm.quantizer = quantizer_;
  std::vector<uint32_t> id(nv_, kInvalidIndex);
  uint32_t next = 0;
  for (uint32_t v = 0; v < nv_; ++v) {
    if (vertex_corner_[v] == kInvalidIndex) continue;
    id[v] = next++;
    pm.base.positions.insert(pm.base.positions.end(), vert_[v].p, vert_[v].p + 3);
  }
  const size_t m = collapses_.size();
  for (size_t i = 0; i < m; ++i) id[collapses_[m - 1 - i].vt] = next++;
  for (uint32_t c = 0; c < 3 * nf_; ++c) {
    if (corners_[c] != kInvalidIndex) pm.base.indices.push_back(id[corners_[c]]);
  }
  auto map = [&](uint32_t v) { return v == kInvalidIndex ? kInvalidIndex : id[v]; };
  // error after split i = largest cost among collapses 0 .. m-2-i (still applied).
  std::vector<float> max_cost, max_model;
  reserve_huge(max_cost, m + 1);
  reserve_huge(max_model, m + 1);
  max_cost.assign(m + 1, 0);
  max_model.assign(m + 1, 0);
  for (size_t k = 0; k < m; ++k) {
    max_cost[k + 1] = std::max(max_cost[k], collapses_[k].cost);
    max_model[k + 1] = std::max(max_model[k], collapses_[k].error_model);
  }
  pm.base_error = max_cost[m];
  pm.base_error_model = max_model[m];
  reserve_huge(pm.vsplits, m);
  pm.vsplits.resize(m);
  for (size_t i = 0; i < m; ++i) {
    const Collapse& col = collapses_[m - 1 - i];
    VertexSplit& s = pm.vsplits[i];
    s.vs = map(col.vs);
    s.vl = map(col.vl);
    s.vr = map(col.vr);
    s.vs_position = col.vs_position;
    s.vt_position = col.vt_position;
    s.error = max_cost[m - 1 - i];
    s.error_model = max_model[m - 1 - i];
  }
  return pm;
}

}  // namespace pm_builder

Result<ProgressiveMesh> build_progressive_mesh(const QuantizedMesh& mesh, const Quantizer& quantizer,
                                               const BuildOptions& options, BuildStats* stats) {
  if (mesh.face_count() == 0) return Status::invalid_argument("mesh has no faces");
  if (mesh.face_count() > (UINT32_MAX - 3) / 3) return Status::invalid_argument("mesh too large");
  for (int32_t p : mesh.positions) {
    if (p < 0 || p > quantizer.max_value()) {
      return Status::invalid_argument("position outside the quantization grid");
    }
  }
  if (options.lattice_placement &&
      (options.lattice_shift < kOffsetStepShift || options.lattice_shift > kMaxLatticeShift)) {
    return Status::invalid_argument("lattice_shift must be in [" +
                                    std::to_string(kOffsetStepShift) + ", " +
                                    std::to_string(kMaxLatticeShift) + "]");
  }
  pm_builder::Builder builder(mesh, quantizer, options);
  PM_RETURN_IF_ERROR(builder.init());
  BuildStats local;
  builder.run(stats ? stats : &local);
  if (stats) builder.count_components(mesh, stats);
  return builder.finish();
}

}  // namespace pm
