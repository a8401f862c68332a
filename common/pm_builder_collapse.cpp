// The PM builder's collapse of one edge: the record the vsplit is made from, the star sums and
// the corner table brought up to date, and the edges around the surviving vertex re-costed.
#include <algorithm>
#include <cmath>

#include "common/pm_builder_internal.h"

namespace pm::pm_builder {

// Collapses the edge opposite corner c (fans of vs and vt are in fan_a_ / fan_b_ from is_legal).
void Builder::collapse(uint32_t c, bool keep_a, const Int3& target, double cost) {
  const uint32_t a = corners_[next_corner(c)], b = corners_[prev_corner(c)];
  const uint32_t vs = keep_a ? a : b, vt = keep_a ? b : a;
  const uint32_t o = opposite_[c];
  // Face of c runs a -> b. With vs = a it is (vs, vt, vl); otherwise it is (vt, vs, vr).
  const uint32_t f_c = c / 3, f_o = o != kInvalidIndex ? o / 3 : kInvalidIndex;
  const uint32_t fl = keep_a ? f_c : f_o, fr = keep_a ? f_o : f_c;
  const uint32_t vl = fl != kInvalidIndex ? (keep_a ? corners_[c] : corners_[o]) : kInvalidIndex;
  const uint32_t vr = fr != kInvalidIndex ? (keep_a ? corners_[o] : corners_[c]) : kInvalidIndex;

  // The heap entries of the edges at vs and vt (their slots were fetched when the edge came to
  // the top), for the removals here and the re-costing after.
  for (const std::vector<uint32_t>* fan : {&fan_a_, &fan_b_}) {
    for (uint32_t k : *fan) {
      heap_.prefetch_entry(next_corner(k));
      heap_.prefetch_entry(prev_corner(k));
    }
  }
  const Quadric merged = vert_[vs].q + vert_[vt].q;
  Collapse rec;
  rec.vs = vs, rec.vt = vt, rec.vl = vl, rec.vr = vr;
  rec.vs_position = {vert_[vs].p[0], vert_[vs].p[1], vert_[vs].p[2]};
  rec.vt_position = {vert_[vt].p[0], vert_[vt].p[1], vert_[vt].p[2]};
  rec.cost = finite_float(cost);
  // The model-unit estimate comes from the accumulated quadric alone (the area-weighted mean
  // squared distance to the original planes), not from the planning terms added to the cost.
  const Vec3 x = point(target);
  double accumulated = merged.evaluate(x);
  if (accumulated <= rounding_floor(merged, x)) accumulated = 0;
  const double mean_sq = merged.weight > 0 ? accumulated / merged.weight : 0;
  rec.error_model = finite_float(std::sqrt(mean_sq) * quantizer_.step);
  collapses_.push_back(rec);
  if (!star_.empty()) update_stars(vs, vt, fl, fr, target);

  for (uint32_t f : {fl, fr}) {
    if (f == kInvalidIndex) continue;
    for (int k = 0; k < 3; ++k) heap_.remove(3 * f + k);
  }
  // Faces of vt (other than the two removed ones) now belong to vs.
  for (uint32_t k : fan_b_) {
    if (k / 3 != fl && k / 3 != fr) corners_[k] = vs;
  }
  // Close each removed face: the faces across its two other edges become neighbours.
  for (uint32_t f : {fl, fr}) {
    if (f == kInvalidIndex) continue;
    uint32_t at_vs = 0, at_vt = 0, at_w = 0;
    for (uint32_t k = 3 * f; k < 3 * f + 3; ++k) {
      if (corners_[k] == vs) at_vs = k;
      else if (corners_[k] == vt) at_vt = k;
      else at_w = k;
    }
    const uint32_t x = opposite_[at_vs], y = opposite_[at_vt];
    if (x != kInvalidIndex) opposite_[x] = y;
    if (y != kInvalidIndex) opposite_[y] = x;
    const uint32_t w = corners_[at_w];
    // The wing keeps a corner in a surviving face next to it.
    for (uint32_t n : {x, y}) {
      if (n == kInvalidIndex) continue;
      if (corners_[next_corner(n)] == w) vertex_corner_[w] = next_corner(n);
      if (corners_[prev_corner(n)] == w) vertex_corner_[w] = prev_corner(n);
      if (corners_[next_corner(n)] == vs) vertex_corner_[vs] = next_corner(n);
      if (corners_[prev_corner(n)] == vs) vertex_corner_[vs] = prev_corner(n);
    }
    for (uint32_t k = 3 * f; k < 3 * f + 3; ++k) {
      corners_[k] = kInvalidIndex;
      opposite_[k] = kInvalidIndex;
    }
    --live_faces_;
  }
  if (corners_[vertex_corner_[vs]] != vs) {
    for (uint32_t k : fan_a_) {
      if (corners_[k] == vs) vertex_corner_[vs] = k;
    }
    for (uint32_t k : fan_b_) {
      if (corners_[k] == vs) vertex_corner_[vs] = k;
    }
  }
  vertex_corner_[vt] = kInvalidIndex;
  std::copy(target.begin(), target.end(), vert_[vs].p);
  vert_[vs].q = merged;
  recost_around(vs);
}

void Builder::update_stars(uint32_t vs, uint32_t vt, uint32_t fl, uint32_t fr,
                           const Int3& target) {
  const Vec3 t = point(target);
  StarSum merged;
  // Each face of either star changes once: the two that go leave their wing vertex's sum, the
  // others move their vs / vt corner to the target, which changes the sums of their other two
  // corners by the difference, and make up the new star of vs.
  for (const std::vector<uint32_t>* fan : {&fan_a_, &fan_b_}) {
    for (uint32_t k : *fan) {
      const uint32_t f = k / 3;
      if (fan == &fan_b_ && (f == fl || f == fr)) continue;  // already seen from vs
      const uint32_t y = corners_[next_corner(k)], z = corners_[prev_corner(k)];
      const Vec3 py = point(y), pz = point(z);
      StarSum d = face_term(point(corners_[k]), py, pz);
      if (f == fl || f == fr) {
        star_[y == vt ? z : y] -= d;
        continue;
      }
      const StarSum now = face_term(t, py, pz);
      merged += now;
      StarSum delta = now;
      delta -= d;
      star_[y] += delta;
      star_[z] += delta;
    }
  }
  star_[vs] = merged;
}

// Re-costs every edge around v. The 2-ring of a collapse is seldom in the cache (the heap order
// jumps around the mesh), so what the edges need is fetched for all of them at once first.
void Builder::recost_around(uint32_t v) {
  uint32_t start = kInvalidIndex;
  const bool closed = fan_of(v, fan_a_, &start);
  // Edge (v, next vertex) of each face, plus the start border edge of an open fan.
  ring_edges_.clear();
  ring_.clear();
  for (uint32_t c : fan_a_) {
    ring_edges_.push_back(prev_corner(c));
    ring_.push_back(corners_[next_corner(c)]);
  }
  if (!closed) {
    ring_edges_.push_back(next_corner(start));
    ring_.push_back(corners_[prev_corner(start)]);
  }
  const uint32_t n = uint32_t(ring_.size());
  // The far ends' positions and quadrics, and the edges' heap positions (either corner may
  // hold the entry).
  for (uint32_t i = 0; i < n; ++i) {
    prefetch_vertex(ring_[i]);
    const uint32_t e = ring_edges_[i], o = opposite_[e];
    heap_.prefetch_position(e);
    if (o != kInvalidIndex) heap_.prefetch_position(o);
  }
  // The far ends' star sums (update_stars has just written them).
  if (!star_.empty()) {
    for (uint32_t i = 0; i < n; ++i) {
      const char* t = reinterpret_cast<const char*>(&star_[ring_[i]]);
      __builtin_prefetch(t);
      __builtin_prefetch(t + 64);
    }
  }
  // The heap entries, whose positions have arrived by now.
  for (uint32_t i = 0; i < n; ++i) {
    const uint32_t e = ring_edges_[i], o = opposite_[e];
    heap_.prefetch_entry(e);
    if (o != kInvalidIndex) heap_.prefetch_entry(o);
  }
  // All the costs first, then all the heap updates, so the entries' misses have the costing's
  // time to arrive. (The heap's order is total, so the layout the updates leave does not
  // matter: the same entries pop in the same order.)
  ring_costs_.resize(n);
  for (uint32_t i = 0; i < n; ++i) {
    const uint32_t keep = canonical(ring_edges_[i]);
    forced_[keep] = kFree;
    ring_costs_[i] = float(best_candidate(keep).cost);
  }
  for (uint32_t i = 0; i < n; ++i) {
    const uint32_t e = ring_edges_[i], o = opposite_[e];
    const uint32_t keep = canonical(e);
    if (o != kInvalidIndex) heap_.remove(keep == e ? o : e);
    heap_.update(keep, ring_costs_[i]);
  }
}

}  // namespace pm::pm_builder
