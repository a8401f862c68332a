// Internal to the PM builder: the per-face placement terms it keeps summed over each vertex's
// star, so that costing an edge walks no fans (pm_builder_placement.cpp reads the sums,
// pm_builder_collapse.cpp keeps them up to date).
#pragma once

#include "common/quadric.h"

namespace pm::pm_builder {

// The terms one face contributes to the placement of a collapse whose star contains it: with n
// its doubled-area normal and p any of its corners, the plane quadric of n (weighted by
// area^2 = |n|^2 / 4) with its area in m.weight, and the volume terms n and n.p. Kept summed
// per vertex over its star, so an edge's star terms are two sums less its one or two wing
// faces, with no walk of the fans. On the integer grid n and n.p are exact, so a face's term
// does not depend on which corner it is computed from.
struct alignas(64) StarSum {
  Quadric m;
  double g0 = 0, g1 = 0, g2 = 0, h = 0;

  StarSum& operator+=(const StarSum& o) {
    m += o.m;
    g0 += o.g0, g1 += o.g1, g2 += o.g2, h += o.h;
    return *this;
  }
  StarSum& operator-=(const StarSum& o) {
    m.a00 -= o.m.a00, m.a01 -= o.m.a01, m.a02 -= o.m.a02, m.a11 -= o.m.a11;
    m.a12 -= o.m.a12, m.a22 -= o.m.a22, m.b0 -= o.m.b0, m.b1 -= o.m.b1, m.b2 -= o.m.b2;
    m.c -= o.m.c, m.weight -= o.m.weight;
    g0 -= o.g0, g1 -= o.g1, g2 -= o.g2, h -= o.h;
    return *this;
  }
};

inline StarSum face_term(const Vec3& p, const Vec3& py, const Vec3& pz) {
  const Vec3 n = cross(sub(py, p), sub(pz, p));
  StarSum t;
  const double d = dot(n, p);
  t.m = Quadric::plane(n, -d, 0.25);
  t.m.weight = 0.5 * length(n);
  t.g0 = n[0], t.g1 = n[1], t.g2 = n[2];
  t.h = d;
  return t;
}

}  // namespace pm::pm_builder
