// Base-mesh renumbering (see pm_renumber.h).
#include "common/pm_renumber.h"

#include <algorithm>
#include <array>
#include <string>
#include <utility>

#include "common/corner_table.h"

namespace pm {
namespace {

using FaceKey = std::array<int32_t, 9>;

Int3 position(const QuantizedMesh& m, uint32_t v) {
  return {m.positions[3 * size_t(v)], m.positions[3 * size_t(v) + 1],
          m.positions[3 * size_t(v) + 2]};
}

// The positions of face f's corners, starting at its smallest rotation, so that a face and
// its rotated copy have the same key.
FaceKey face_key(const QuantizedMesh& m, uint32_t f) {
  FaceKey best{};
  for (int r = 0; r < 3; ++r) {
    FaceKey k;
    for (int j = 0; j < 3; ++j) {
      const Int3 p = position(m, m.indices[3 * size_t(f) + (r + j) % 3]);
      std::copy(p.begin(), p.end(), k.begin() + 3 * j);
    }
    if (r == 0 || k < best) best = k;
  }
  return best;
}

// Maps the faces (and through them the vertices) of `a` onto `b`, one edge-connected component
// at a time: a seed face is matched by its positions, then the match spreads across edges,
// which fixes it for the whole component. A wrong seed (several faces with the same positions)
// fails to spread and is undone.
class Matcher {
 public:
  Matcher(const QuantizedMesh& a, const QuantizedMesh& b) : a_(a), b_(b) {}

  Result<BaseRenumbering> run() {
    const uint32_t nv = a_.vertex_count(), nf = a_.face_count();
    if (b_.vertex_count() != nv || b_.face_count() != nf) {
      return Status::corrupt("base mesh has " + std::to_string(nv) + " vertices and " +
                             std::to_string(nf) + " faces, the target " +
                             std::to_string(b_.vertex_count()) + " and " +
                             std::to_string(b_.face_count()));
    }
    for (const QuantizedMesh* m : {&a_, &b_}) {
      for (uint32_t i : m->indices) {
        if (i >= nv) return Status::invalid_argument("face index out of range");
      }
    }
    if (!build_opposites(a_.indices, nv, opposite_a_) ||
        !build_opposites(b_.indices, nv, opposite_b_)) {
      return Status::corrupt("an edge is used twice in the same direction: not oriented");
    }
    keys_b_.resize(nf);
    for (uint32_t g = 0; g < nf; ++g) keys_b_[g] = {face_key(b_, g), g};
    std::sort(keys_b_.begin(), keys_b_.end());
    vertex_ab_.assign(nv, kInvalidIndex);
    vertex_ba_.assign(nv, kInvalidIndex);
    face_ab_.assign(nf, kInvalidIndex);
    face_ba_.assign(nf, kInvalidIndex);
    rotation_ab_.assign(nf, 0);

    for (uint32_t f = 0; f < nf; ++f) {
      if (face_ab_[f] == kInvalidIndex && !match_component(f)) {
        return Status::corrupt("base face " + std::to_string(f) +
                               " has no counterpart with the same positions and neighbours in "
                               "the target mesh");
      }
    }
    PM_RETURN_IF_ERROR(match_unused_vertices());

    BaseRenumbering r;
    r.new_index_of_old_vertex = vertex_ab_;
    r.face_order.resize(nf);
    r.face_rotation.resize(nf);
    for (uint32_t g = 0; g < nf; ++g) {
      const uint32_t f = face_ba_[g];
      r.face_order[g] = f;
      // a's corner k is b's corner (k + rot) % 3, so b's corner k is a's (k + 3 - rot) % 3.
      r.face_rotation[g] = uint8_t((3 - rotation_ab_[f]) % 3);
    }
    return r;
  }

 private:
  bool match_component(uint32_t seed) {
    const FaceKey key = face_key(a_, seed);
    auto it = std::lower_bound(keys_b_.begin(), keys_b_.end(), std::make_pair(key, 0u));
    for (; it != keys_b_.end() && it->first == key; ++it) {
      const uint32_t g = it->second;
      if (face_ba_[g] != kInvalidIndex) continue;
      for (uint8_t rot = 0; rot < 3; ++rot) {
        log_faces_.clear();
        log_vertices_.clear();
        if (assign(seed, g, rot) && spread()) return true;
        undo();
      }
    }
    return false;
  }

  // Matches a's face f to b's face g with a's corner k at b's corner (k + rot) % 3.
  bool assign(uint32_t f, uint32_t g, uint8_t rot) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t va = a_.indices[3 * size_t(f) + k];
      const uint32_t vb = b_.indices[3 * size_t(g) + (k + rot) % 3];
      if (position(a_, va) != position(b_, vb)) return false;
      if (vertex_ab_[va] == kInvalidIndex && vertex_ba_[vb] == kInvalidIndex) {
        vertex_ab_[va] = vb;
        vertex_ba_[vb] = va;
        log_vertices_.push_back(va);
      } else if (vertex_ab_[va] != vb || vertex_ba_[vb] != va) {
        return false;
      }
    }
    face_ab_[f] = g;
    face_ba_[g] = f;
    rotation_ab_[f] = rot;
    log_faces_.push_back(f);
    return true;
  }

  // Breadth-first over the faces assigned in this attempt: the face across each edge in a must
  // be the face across the matching edge in b, with the opposite corners matching.
  bool spread() {
    for (size_t i = 0; i < log_faces_.size(); ++i) {
      const uint32_t f = log_faces_[i], g = face_ab_[f], rot = rotation_ab_[f];
      for (uint32_t k = 0; k < 3; ++k) {
        const uint32_t oa = opposite_a_[3 * f + k];
        const uint32_t ob = opposite_b_[3 * g + (k + rot) % 3];
        if ((oa == kInvalidIndex) != (ob == kInvalidIndex)) return false;
        if (oa == kInvalidIndex) continue;  // a border in both
        const uint32_t fa = oa / 3, fb = ob / 3;
        const uint8_t rot_across = uint8_t((ob % 3 + 3 - oa % 3) % 3);
        if (face_ab_[fa] != kInvalidIndex) {
          if (face_ab_[fa] != fb || rotation_ab_[fa] != rot_across) return false;
        } else if (face_ba_[fb] != kInvalidIndex || !assign(fa, fb, rot_across)) {
          return false;
        }
      }
    }
    return true;
  }

  void undo() {
    for (uint32_t f : log_faces_) {
      face_ba_[face_ab_[f]] = kInvalidIndex;
      face_ab_[f] = kInvalidIndex;
    }
    for (uint32_t v : log_vertices_) {
      vertex_ba_[vertex_ab_[v]] = kInvalidIndex;
      vertex_ab_[v] = kInvalidIndex;
    }
  }

  // Vertices no face uses (LodMesh refuses them, but the renumbering is defined for them too)
  // pair up by position.
  Status match_unused_vertices() {
    std::vector<std::pair<Int3, uint32_t>> left_a, left_b;
    for (uint32_t v = 0; v < a_.vertex_count(); ++v) {
      if (vertex_ab_[v] == kInvalidIndex) left_a.push_back({position(a_, v), v});
      if (vertex_ba_[v] == kInvalidIndex) left_b.push_back({position(b_, v), v});
    }
    std::sort(left_a.begin(), left_a.end());
    std::sort(left_b.begin(), left_b.end());
    for (size_t i = 0; i < left_a.size(); ++i) {
      if (i >= left_b.size() || left_a[i].first != left_b[i].first) {
        return Status::corrupt("base vertex " + std::to_string(left_a[i].second) +
                               " (used by no face) has no counterpart in the target mesh");
      }
      vertex_ab_[left_a[i].second] = left_b[i].second;
    }
    return Status::ok();
  }

  const QuantizedMesh& a_;
  const QuantizedMesh& b_;
  std::vector<uint32_t> opposite_a_, opposite_b_;     // corner tables (common/corner_table.h)
  std::vector<std::pair<FaceKey, uint32_t>> keys_b_;  // sorted
  std::vector<uint32_t> vertex_ab_, vertex_ba_, face_ab_, face_ba_;
  std::vector<uint8_t> rotation_ab_;
  std::vector<uint32_t> log_faces_, log_vertices_;  // assigned by the current attempt
};

bool is_permutation_of(const std::vector<uint32_t>& p, uint32_t n) {
  if (p.size() != n) return false;
  std::vector<bool> seen(n, false);
  for (uint32_t i : p) {
    if (i >= n || seen[i]) return false;
    seen[i] = true;
  }
  return true;
}

}  // namespace

Status renumber_base(ProgressiveMesh& pm, const std::vector<uint32_t>& new_index_of_old_vertex,
                     const std::vector<uint32_t>& face_order,
                     const std::vector<uint8_t>& face_rotation) {
  const uint32_t nv = pm.base_vertices(), nf = pm.base_faces();
  if (!is_permutation_of(new_index_of_old_vertex, nv)) {
    return Status::invalid_argument("renumber_base: the vertex map is not a permutation of " +
                                    std::to_string(nv) + " vertices");
  }
  if (!is_permutation_of(face_order, nf)) {
    return Status::invalid_argument("renumber_base: the face order is not a permutation of " +
                                    std::to_string(nf) + " faces");
  }
  if (!face_rotation.empty() &&
      (face_rotation.size() != nf ||
       std::any_of(face_rotation.begin(), face_rotation.end(), [](uint8_t r) { return r > 2; }))) {
    return Status::invalid_argument("renumber_base: face rotations must be one 0-2 per face");
  }
  const std::vector<uint32_t>& map = new_index_of_old_vertex;
  QuantizedMesh base;
  base.positions.resize(pm.base.positions.size());
  for (uint32_t v = 0; v < nv; ++v) {
    std::copy_n(&pm.base.positions[3 * size_t(v)], 3, &base.positions[3 * size_t(map[v])]);
  }
  base.indices.resize(pm.base.indices.size());
  for (uint32_t j = 0; j < nf; ++j) {
    const uint32_t f = face_order[j];
    const uint32_t rot = face_rotation.empty() ? 0 : face_rotation[j];
    for (uint32_t k = 0; k < 3; ++k) {
      base.indices[3 * size_t(j) + k] = map[pm.base.indices[3 * size_t(f) + (k + rot) % 3]];
    }
  }
  pm.base = std::move(base);
  // Vertices from nv on are made by the splits and keep their numbers (kInvalidIndex too).
  for (VertexSplit& s : pm.vsplits) {
    for (uint32_t* v : {&s.vs, &s.vl, &s.vr}) {
      if (*v < nv) *v = map[*v];
    }
  }
  return Status::ok();
}

Status renumber_base(ProgressiveMesh& pm, const BaseRenumbering& renumbering) {
  return renumber_base(pm, renumbering.new_index_of_old_vertex, renumbering.face_order,
                       renumbering.face_rotation);
}

Result<BaseRenumbering> match_base_mesh(const QuantizedMesh& base, const QuantizedMesh& target) {
  return Matcher(base, target).run();
}

Status renumber_base_to_match(ProgressiveMesh& pm, const QuantizedMesh& target) {
  PM_ASSIGN_OR_RETURN(BaseRenumbering r, match_base_mesh(pm.base, target));
  // Tried on the base alone first, so that pm stays unchanged if it does not give the target
  // (which would be a bug in the matcher, not bad input).
  ProgressiveMesh trial;
  trial.base = pm.base;
  PM_RETURN_IF_ERROR(renumber_base(trial, r));
  if (trial.base.positions != target.positions || trial.base.indices != target.indices) {
    return Status::internal("renumber_base_to_match: renumbered base differs from the target");
  }
  return renumber_base(pm, r);
}

}  // namespace pm
