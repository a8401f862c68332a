// The PM builder's legality checks, made when an edge comes to the top of the heap: the link
// condition (Dey et al. 1999) keeps the surface a manifold, and the geometry checks refuse
// foldovers, degenerate triangles and new needles.
#include <algorithm>
#include <cmath>

#include "common/pm_builder_internal.h"

namespace pm::pm_builder {

namespace {

// A new triangle whose compactness (1 for equilateral) falls below this is a needle.
constexpr double kMinCompactness = 1e-3;

}  // namespace

// True if moving vertex `moving` to `target` keeps every face of `fan` (except those that also
// contain `other`, which the collapse removes) non-degenerate and facing the same way.
GeometryCheck Builder::geometry_ok(const std::vector<uint32_t>& fan, uint32_t moving,
                                   uint32_t other, const Int3& target) const {
  const Vec3 t = point(target);
  for (uint32_t c : fan) {
    const uint32_t a = corners_[next_corner(c)], b = corners_[prev_corner(c)];
    if (a == other || b == other) continue;
    (void)moving;
    const Vec3 p = point(corners_[c]), pa = point(a), pb = point(b);
    const Vec3 n0 = cross(sub(pa, p), sub(pb, p));
    const Vec3 ea = sub(pa, t), eb = sub(pb, t);
    const Vec3 n1 = cross(ea, eb);
    const double area2 = dot(n1, n1);
    // Exact in the integer grid: a degenerate triangle.
    if (area2 == 0) return GeometryCheck::kDegenerate;
    if (dot(n0, n0) > 0 && dot(n0, n1) <= 0) return GeometryCheck::kFoldover;
    // Needle: compactness 4 sqrt(3) area / sum of squared edge lengths, below the threshold
    // and below the face's own before the move. (Slivers in the input may become no worse:
    // else a fan of thousands of thin triangles round one vertex could not simplify at all.)
    const Vec3 ab = sub(pb, pa);
    const double perim2 = dot(ea, ea) + dot(eb, eb) + dot(ab, ab);
    const double area = std::sqrt(area2);
    if (2 * std::sqrt(3.0) * area < kMinCompactness * perim2) {
      const Vec3 pa0 = sub(pa, p), pb0 = sub(pb, p);
      const double perim2_before = dot(pa0, pa0) + dot(pb0, pb0) + dot(ab, ab);
      if (area * perim2_before < std::sqrt(dot(n0, n0)) * perim2) return GeometryCheck::kNeedle;
    }
  }
  return GeometryCheck::kOk;
}

bool Builder::is_legal(uint32_t c, bool keep_a, const Int3& target, BuildStats* stats,
                       bool fans_ready) {
  const uint32_t a = corners_[next_corner(c)], b = corners_[prev_corner(c)];
  const uint32_t vs = keep_a ? a : b, vt = keep_a ? b : a;
  const uint32_t o = opposite_[c];
  const uint32_t w0 = corners_[c], w1 = o != kInvalidIndex ? corners_[o] : kInvalidIndex;

  bool closed_s, closed_t;
  if (fans_ready) {
    // A fan is open where one of its faces has no neighbour across its (v, next) edge.
    auto closed = [&](const std::vector<uint32_t>& fan) {
      for (uint32_t k : fan) {
        if (opposite_[prev_corner(k)] == kInvalidIndex) return false;
      }
      return true;
    };
    closed_s = closed(fan_a_);
    closed_t = closed(fan_b_);
  } else {
    closed_s = fan_of(vs, fan_a_);
    closed_t = fan_of(vt, fan_b_);
  }
  // An interior edge between two border vertices would pinch the surface.
  if (o != kInvalidIndex && !closed_s && !closed_t) {
    if (stats) {
      ++stats->rejected_link;
      ++stats->rejected_border;
    }
    return false;
  }
  // Link condition: the only common neighbours of vs and vt are the wing vertices.
  if (++stamp_id_ == 0) {
    std::fill(stamp_.begin(), stamp_.end(), 0);
    stamp_id_ = 1;
  }
  for (uint32_t k : fan_a_) {
    stamp_[corners_[next_corner(k)]] = stamp_id_;
    stamp_[corners_[prev_corner(k)]] = stamp_id_;
  }
  for (uint32_t k : fan_b_) {
    for (uint32_t x : {corners_[next_corner(k)], corners_[prev_corner(k)]}) {
      if (x != vs && x != w0 && x != w1 && stamp_[x] == stamp_id_) {
        if (stats) {
          ++stats->rejected_link;
          ++stats->rejected_common;
        }
        return false;
      }
    }
  }
  // A wing must keep at least one face (open fan) or three (closed fan), or the surface
  // degenerates (this is the edge part of the link condition, e.g. a tetrahedron).
  if (wing_too_small(w0) || (w1 != kInvalidIndex && wing_too_small(w1))) {
    if (stats) {
      ++stats->rejected_link;
      ++stats->rejected_wing;
    }
    return false;
  }
  GeometryCheck check = geometry_ok(fan_a_, vs, vt, target);
  if (check == GeometryCheck::kOk) check = geometry_ok(fan_b_, vt, vs, target);
  if (check != GeometryCheck::kOk) {
    if (stats) {
      ++stats->rejected_geometry;
      if (check == GeometryCheck::kDegenerate) ++stats->rejected_degenerate;
      else if (check == GeometryCheck::kFoldover) ++stats->rejected_foldover;
      else ++stats->rejected_needle;
    }
    return false;
  }
  return true;
}

}  // namespace pm::pm_builder
