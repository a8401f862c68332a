// The PM builder's placement: for each edge, the cheapest collapse target among the endpoints,
// the segment points (kSegment), or the quadric optimum (kFull: regularised, moved to keep the
// volume, then snapped to the grid or the coder's lattice), costed by the quadric plus the
// star terms of the faces around the edge as they are now.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "common/pm_builder_internal.h"

namespace pm::pm_builder {

namespace {

// Collapse targets closer to an edge's midpoint than this many edge lengths are trusted; a
// quadric minimum farther away comes from an almost flat or straight patch.
constexpr double kMaxTargetDistance = 1.5;
// Tikhonov term of the placement solve, relative to the quadric's trace.
constexpr double kRegularization = 1e-7;
// Lattice placement: the segment points tried each side of the one nearest the optimum's
// projection, each with the 2x2x2 lattice box around the optimum. (Wider searches, 2 or 3
// segment points each side or 4x4x4 boxes, lowered the RMS by 3-10 % on bunny and fandisk at
// 2-4x the build time, and coded larger.)
constexpr int kLatticeSegmentReach = 1;

}  // namespace

double Builder::cost_of(const Quadric& q, const Int3& target) const {
  return cost_from_error(q, q.evaluate(point(target)));
}

Candidate Builder::best_candidate(uint32_t c, bool with_rounding) const {
  const uint32_t a = corners_[next_corner(c)], b = corners_[prev_corner(c)];
  Quadric q = vert_[a].q + vert_[b].q;
  Vec3 g{0, 0, 0};
  double h = 0;
  if (uses_stars()) {
    Quadric memoryless;
    star_terms(c, a, b, &memoryless, &g, &h);
    const double weight = q.weight;  // the memoryless term adds error, not area
    q += memoryless;
    q.weight = weight;
  }
  Candidate best = place(c, a, b, q, g, h);
  if (with_rounding) best.rounding = cost_from_error(q, rounding_floor(q, point(best.target)));
  return best;
}

// 64 ulps of the largest term of q.evaluate(x): below it, the value is rounding.
double Builder::rounding_floor(const Quadric& q, const Vec3& x) const {
  const double xax = std::abs(q.a00 * x[0] * x[0]) + std::abs(q.a11 * x[1] * x[1]) +
                     std::abs(q.a22 * x[2] * x[2]) +
                     2 * (std::abs(q.a01 * x[0] * x[1]) + std::abs(q.a02 * x[0] * x[2]) +
                          std::abs(q.a12 * x[1] * x[2]));
  const double bx = 2 * (std::abs(q.b0 * x[0]) + std::abs(q.b1 * x[1]) + std::abs(q.b2 * x[2]));
  return 64 * std::numeric_limits<double>::epsilon() * (xax + bx + std::abs(q.c));
}

// The cheapest target for edge c = (a, b) under q (the ends' quadrics plus the star terms) and
// the volume constraint g.x = h.
Candidate Builder::place(uint32_t c, uint32_t a, uint32_t b, const Quadric& q, const Vec3& g,
                         double h) const {
  const Int3 pa{vert_[a].p[0], vert_[a].p[1], vert_[a].p[2]};
  const Int3 pb{vert_[b].p[0], vert_[b].p[1], vert_[b].p[2]};
  const bool full = opt_.mode == CollapseMode::kFull;
  Candidate best;
  best.weight = q.weight;
  auto consider = [&](const Int3& t, bool keep_a) {
    const double cost = cost_of(q, t);
    if (cost < best.cost) {
      best.cost = cost;
      best.target = t;
      best.keep_a = keep_a;
    }
  };
  if (forced_[c] != kFree) {
    best.keep_a = forced_[c] == kKeepA;
    best.target = best.keep_a ? pa : pb;
    best.cost = cost_of(q, best.target);
    return best;
  }
  best.cost = cost_of(q, pa);
  best.target = pa;
  best.keep_a = true;
  consider(pb, false);
  if (opt_.mode == CollapseMode::kSegment) {
    for (int j = 1; j < kSegmentSteps; ++j) {
      Int3 t;
      for (int k = 0; k < 3; ++k) t[k] = segment_point(pa[k], pb[k], j);
      consider(t, true);
    }
    return best;
  }
  if (!full) return best;
  const Vec3 xa = point(pa), xb = point(pb);
  const Vec3 mid{(xa[0] + xb[0]) / 2, (xa[1] + xb[1]) / 2, (xa[2] + xb[2]) / 2};
  // The regularised optimum; the midpoint only when there is none worth trusting.
  Vec3 opt;
  const double r = kRegularization * q.trace();
  // One inverse for both solves (the optimum and the volume constraint), as q.minimize and
  // q.solve would compute.
  const Quadric::Inverse inverse = q.inverse(r);
  if (!inverse.solve(q.minimize_rhs(r, mid), &opt)) {
    consider(snap(mid), true);
    return best;
  }
  if (opt_.preserve_volume) keep_volume(inverse, g, h, &opt);
  if (length(sub(opt, mid)) > kMaxTargetDistance * length(sub(xb, xa))) {
    consider(snap(mid), true);
    return best;
  }
  if (opt_.lattice_placement) {
    const std::array<int64_t, 3> d{int64_t(pb[0]) - pa[0], int64_t(pb[1]) - pa[1],
                                   int64_t(pb[2]) - pa[2]};
    const int64_t step = offset_step(d, opt_.lattice_shift);
    if (step > 1) {
      if (opt_.lattice_tolerance < 0) {
        lattice_search(q, pa, pb, opt, step, &best);
        return best;
      }
      // The free point as below, kept when the lattice costs too much more.
      Candidate lattice = best;
      lattice_search(q, pa, pb, opt, step, &lattice);
      if (opt_.snap_search) {
        best = grid_search(q, opt, best);
      } else {
        consider(snap(opt), true);
      }
      return lattice.cost <= (1 + opt_.lattice_tolerance) * best.cost ? lattice : best;
    }
  }
  // The best of the 8 grid points around the optimum rather than the nearest one: at 14 bits
  // the rounding is a visible part of a fine LOD's error, and the quadric knows which way
  // the surface lies.
  if (!opt_.snap_search) {
    consider(snap(opt), true);
    return best;
  }
  return grid_search(q, opt, best);
}

// The best of `best` and the 8 grid points around x by quadric error.
Candidate Builder::grid_search(const Quadric& q, const Vec3& opt, Candidate best) const {
  const int32_t top = quantizer_.max_value();
  Int3 low;
  for (int k = 0; k < 3; ++k) {
    low[k] = int32_t(std::clamp(opt[k] + center_, 0.0, double(top)));  // floor: non-negative
  }
  // The 8 errors at once (evaluate_box: the same values as cost_of's, fewer products), then
  // taken in corner order as consider would.
  int32_t grid[3][2];
  double x[3][2];
  for (int k = 0; k < 3; ++k) {
    for (int bit = 0; bit < 2; ++bit) {
      grid[k][bit] = std::min(low[k] + bit, top);
      x[k][bit] = grid[k][bit] - center_;  // as point()
    }
  }
  double errors[8];
  q.evaluate_box(x, errors);
  // The first strictly cheaper corner wins, as in a run of consider(): the first corner at
  // the least cost, if that is below best's. Found without branches (which corner wins is a
  // coin toss, and the compare-and-branch per corner mispredicted often): the minimum, then
  // the mask of the corners that equal it. (Errors are never NaN: evaluate clamps at 0.)
  // cost_from_error's test of the metric is hoisted, or GCC threads it through the selects.
  if (opt_.metric == QuadricMetric::kAreaAverage && q.weight > 0) {
    for (double& e : errors) e /= q.weight;
  }
  double least = errors[0];
  for (int corner = 1; corner < 8; ++corner) {
    least = errors[corner] < least ? errors[corner] : least;
  }
  if (least < best.cost) {
    unsigned mask = 0;
    for (int corner = 0; corner < 8; ++corner) mask |= unsigned(errors[corner] == least) << corner;
    const int at = __builtin_ctz(mask);
    best.cost = least;
    best.target = {grid[0][at & 1], grid[1][(at >> 1) & 1], grid[2][at >> 2]};
    best.keep_a = true;
  }
  return best;
}

// Lattice placement: for each segment point j near the optimum's projection on the edge, the
// 2x2x2 box of whole steps around the optimum's offset from it, and of those the cheapest that
// the coder codes with no remainder. The coder's j is the nearest segment point, which need
// not be the j a point was generated from, so points are checked as the coder sees them (vs =
// a, keep_a; vt = b), cheapest first until one passes. The endpoints, already in `best`, are
// lattice points (offset 0), so the result always is one.
void Builder::lattice_search(const Quadric& q, const Int3& pa, const Int3& pb, const Vec3& x,
                             int64_t step, Candidate* best) const {
  const int32_t top = quantizer_.max_value();
  const Vec3 xa = point(pa), e = sub(point(pb), xa);
  const double ee = dot(e, e);
  const double t = ee > 0 ? std::clamp(dot(sub(x, xa), e) / ee, 0.0, 1.0) : 0.5;
  const int jc = int(t * kSegmentSteps + 0.5);
  const double inv_step = 1.0 / double(step);
  constexpr int kMax = 8 * (2 * kLatticeSegmentReach + 1);
  double costs[kMax];
  Int3 points[kMax];
  int n = 0;
  const int j_end = std::min(kSegmentSteps, jc + kLatticeSegmentReach);
  for (int j = std::max(0, jc - kLatticeSegmentReach); j <= j_end; ++j) {
    int32_t grid[3][2];
    double xs[3][2];
    for (int k = 0; k < 3; ++k) {
      const int32_t base = segment_point(pa[k], pb[k], j);
      const int64_t low = int64_t(std::floor((x[k] + center_ - base) * inv_step));
      for (int bit = 0; bit < 2; ++bit) {
        grid[k][bit] = int32_t(std::clamp<int64_t>(base + (low + bit) * step, 0, top));
        xs[k][bit] = grid[k][bit] - center_;  // as point()
      }
    }
    double errors[8];
    q.evaluate_box(xs, errors);  // the same values as cost_of's
    for (int corner = 0; corner < 8; ++corner, ++n) {
      costs[n] = cost_from_error(q, errors[corner]);
      points[n] = {grid[0][corner & 1], grid[1][(corner >> 1) & 1], grid[2][corner >> 2]};
    }
  }
  // The cheapest below `best` first (the first on ties), until one is on the coder's lattice.
  for (;;) {
    int at = -1;
    double least = best->cost;
    for (int i = 0; i < n; ++i) {
      if (costs[i] < least) least = costs[i], at = i;
    }
    if (at < 0) return;
    if (on_placement_lattice(points[at].data(), pa.data(), pb.data(), opt_.lattice_shift)) {
      best->cost = least;
      best->target = points[at];
      best->keep_a = true;
      return;
    }
    costs[at] = INFINITY;
  }
}

// What the placement of edge c = (a, b) needs from the mesh as it is now, over the union of
// the two stars (from the star sums, no walk): the memoryless quadric (faces weighted by
// area^2 / star area, scaled by the option's weight) and the volume constraint g.x = h under
// which the collapse leaves the enclosed volume unchanged (face t sweeps a tetrahedron of
// signed volume n_t.(x - p_t)/6, with n_t its doubled-area normal).
void Builder::star_terms(uint32_t c, uint32_t a, uint32_t b, Quadric* memoryless, Vec3* g,
                         double* h) const {
  // The union of the two stars is both sums less the faces they share: the wing faces of c.
  StarSum u = star_[a];
  u += star_[b];
  u -= face_term_of(c / 3);
  const uint32_t o = opposite_[c];
  if (o != kInvalidIndex) u -= face_term_of(o / 3);
  *g = {u.g0, u.g1, u.g2};
  *h = u.h;
  *memoryless = Quadric{};
  // The union holds the larger star, so its area is no smaller than half the sum: anything
  // below that is rounding left over from faces of zero area.
  const double area = u.m.weight;
  if (area > 1e-9 * (star_[a].m.weight + star_[b].m.weight) && opt_.memoryless_weight > 0) {
    const Quadric& m = u.m;
    const double f = opt_.memoryless_weight / area;
    memoryless->a00 = f * m.a00, memoryless->a01 = f * m.a01, memoryless->a02 = f * m.a02;
    memoryless->a11 = f * m.a11, memoryless->a12 = f * m.a12, memoryless->a22 = f * m.a22;
    memoryless->b0 = f * m.b0, memoryless->b1 = f * m.b1, memoryless->b2 = f * m.b2;
    memoryless->c = f * m.c;
  }
}

// Moves x, within the valley of q, onto the plane g.x = h: minimising q subject to that
// constraint (a Lagrange multiplier) gives x' = x - A^-1 g (g.x - h) / (g.A^-1 g).
void Builder::keep_volume(const Quadric::Inverse& inverse, const Vec3& g, double h,
                          Vec3* x) const {
  Vec3 ag;
  if (!inverse.solve(g, &ag)) return;
  const double denom = dot(g, ag);
  if (!(denom > 0)) return;
  const double t = (dot(g, *x) - h) / denom;
  *x = {(*x)[0] - t * ag[0], (*x)[1] - t * ag[1], (*x)[2] - t * ag[2]};
}

}  // namespace pm::pm_builder
