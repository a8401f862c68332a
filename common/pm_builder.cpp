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
// arrays read at random sit on transparent huge pages (fewer TLB misses), and the heap is
// 4-ary with cache-line-aligned sibling groups (half the levels of a binary heap).
#include "common/pm_builder.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/corner_table.h"
#include "common/edge_heap.h"
#include "common/huge_pages.h"
#include "common/quadric.h"

namespace pm {

namespace {

// Collapse targets closer to an edge's midpoint than this many edge lengths are trusted; a
// quadric minimum farther away comes from an almost flat or straight patch.
constexpr double kMaxTargetDistance = 1.5;
// Tikhonov term of the placement solve, relative to the quadric's trace.
constexpr double kRegularization = 1e-7;
// A new triangle whose compactness (1 for equilateral) falls below this is a needle.
constexpr double kMinCompactness = 1e-3;
// Faces around a vertex beyond which its edges are not collapsed (see run()).
constexpr size_t kMaxValence = 1024;
// Lattice placement: the segment points tried each side of the one nearest the optimum's
// projection, each with the 2x2x2 lattice box around the optimum. (Wider searches, 2 or 3
// segment points each side or 4x4x4 boxes, lowered the RMS by 3-10 % on bunny and fandisk at
// 2-4x the build time, and coded larger.)
constexpr int kLatticeSegmentReach = 1;

struct Collapse {
  uint32_t vs, vt, vl, vr;
  Int3 vs_position, vt_position;  // before the collapse
  float cost, error_model;
};

struct Candidate {
  Int3 target{};
  bool keep_a = true;  // the surviving vertex: a = vertex(next(c)) or b = vertex(prev(c))
  double cost = 0;
  double weight = 0;
};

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

class Builder {
 public:
  Builder(const QuantizedMesh& mesh, const Quantizer& q, const BuildOptions& opt)
      : opt_(opt),
        quantizer_(q),
        nv_(mesh.vertex_count()),
        nf_(mesh.face_count()),
        heap_(3 * mesh.face_count()) {
    center_ = double(int64_t(1) << (q.bits - 1));
    // Transparent huge pages (common/huge_pages.h) for every array the collapses read at
    // random: with 4 KiB pages nearly each access of a big mesh also misses the TLB.
    reserve_huge(pos_, mesh.positions.size());
    pos_.assign(mesh.positions.begin(), mesh.positions.end());
    reserve_huge(corners_, mesh.indices.size());
    corners_.assign(mesh.indices.begin(), mesh.indices.end());
    reserve_huge(forced_, 3 * size_t(nf_));
    forced_.assign(3 * size_t(nf_), kFree);
    reserve_huge(stamp_, nv_);
    stamp_.assign(nv_, 0);
  }

  Status init();
  void run(BuildStats* stats);
  ProgressiveMesh finish() const;

 private:
  Vec3 point(const int32_t* p) const { return {p[0] - center_, p[1] - center_, p[2] - center_}; }
  Vec3 point(uint32_t v) const { return point(&pos_[3 * v]); }
  Vec3 point(const Int3& p) const { return point(p.data()); }
  uint32_t canonical(uint32_t c) const {
    const uint32_t o = opposite_[c];
    return (o == kInvalidIndex || c < o) ? c : o;
  }
  Int3 snap(const Vec3& x) const {
    Int3 g;
    for (int k = 0; k < 3; ++k) {
      // Clamped first, so truncating x + 0.5 rounds to nearest without a libm call.
      g[k] = int32_t(std::clamp(x[k] + center_, 0.0, double(quantizer_.max_value())) + 0.5);
    }
    return g;
  }

  // The cheapest collapse of the edge opposite corner c, between a = vertex(next(c)) and
  // b = vertex(prev(c)).
  Candidate best_candidate(uint32_t c) const;
  Candidate grid_search(const Quadric& q, const Vec3& x, Candidate best) const;
  void lattice_search(const Quadric& q, const Int3& pa, const Int3& pb, const Vec3& x,
                      int64_t step, Candidate* best) const;
  double cost_of(const Quadric& q, const Int3& target) const;
  // The cost of a collapse whose quadric error q.evaluate(...) is e.
  double cost_from_error(const Quadric& q, double e) const {
    if (opt_.metric == QuadricMetric::kAreaAverage) return q.weight > 0 ? e / q.weight : e;
    return e;
  }
  // Whether the placement looks at the faces around an edge as they are now (star_terms).
  bool uses_stars() const {
    return opt_.mode != CollapseMode::kHalfEdge &&
           (opt_.preserve_volume || opt_.memoryless_weight > 0);
  }
  void star_terms(uint32_t c, uint32_t a, uint32_t b, Quadric* memoryless, Vec3* g,
                  double* h) const;
  StarSum face_term_of(uint32_t f) const {
    const uint32_t* v = &corners_[3 * f];
    return face_term(point(v[0]), point(v[1]), point(v[2]));
  }
  // Brings the star sums up to date for collapsing vt into vs at target (fans of vs and vt in
  // fan_a_ / fan_b_, faces fl / fr about to go), before the mesh changes.
  void update_stars(uint32_t vs, uint32_t vt, uint32_t fl, uint32_t fr, const Int3& target);
  void keep_volume(const Quadric& q, double r, const Vec3& g, double h, Vec3* x) const;
  void recost(uint32_t c) {
    forced_[c] = kFree;
    heap_.update(c, float(best_candidate(c).cost));
  }
  void recost_all();
  // fans_ready: fan_a_ / fan_b_ already hold the fans of the surviving and the removed vertex.
  bool is_legal(uint32_t c, bool keep_a, const Int3& target, BuildStats* stats,
                bool fans_ready = false);
  bool geometry_ok(const std::vector<uint32_t>& fan, uint32_t moving, uint32_t other,
                   const Int3& target) const;
  void collapse(uint32_t c, bool keep_a, const Int3& target, double cost);
  void recost_around(uint32_t v);
  // Replaces `out` with the corners around v, in no particular order. Returns true if the fan
  // is closed; for an open fan, *start (if given) is its first corner in turn_next order.
  bool fan_of(uint32_t v, std::vector<uint32_t>& out, uint32_t* start = nullptr) const {
    out.clear();
    const uint32_t c0 = vertex_corner_[v];
    uint32_t c = c0;
    do {
      out.push_back(c);
      c = turn_next(opposite_.data(), c);
    } while (c != kInvalidIndex && c != c0);
    if (c == c0) return true;
    uint32_t first = c0;
    for (c = turn_prev(opposite_.data(), c0); c != kInvalidIndex; c = turn_prev(opposite_.data(), c)) {
      out.push_back(c);
      first = c;
    }
    if (start) *start = first;
    return false;
  }
  // Puts the fan of vertices[i] in fans[i], for i < n, as fan_of would. The walks take turns a
  // step at a time, so their cache misses overlap rather than wait for one another.
  // A walk stops once its fan has more than `limit` corners.
  void gather_fans(const uint32_t* vertices, uint32_t n,
                   std::vector<std::vector<uint32_t>>& fans, size_t limit = SIZE_MAX);
  // True if wing vertex w would be left degenerate by losing one face: it has one face only on
  // a border, or three faces around it inside (edge link condition: the tetrahedron case).
  bool wing_too_small(uint32_t w) const {
    const uint32_t c0 = vertex_corner_[w];
    uint32_t c = c0, count = 0;
    do {
      ++count;
      c = turn_next(opposite_.data(), c);
    } while (c != kInvalidIndex && c != c0 && count < 4);
    if (c == c0) return count <= 3;
    if (c != kInvalidIndex) return false;  // four or more faces
    return count == 1 && turn_prev(opposite_.data(), c0) == kInvalidIndex;
  }

  const BuildOptions& opt_;
  Quantizer quantizer_;
  uint32_t nv_, nf_;
  double center_ = 0;
  std::vector<int32_t> pos_;
  std::vector<uint32_t> corners_, opposite_, vertex_corner_;
  std::vector<Quadric> quadric_;
  // Per vertex, the sum of face_term over its star (only when uses_stars()).
  std::vector<StarSum> star_;
  EdgeHeap heap_;
  // Per corner: whether its edge's plan is pinned to an endpoint after the free plan failed.
  // Cleared whenever the edge is re-costed, since its neighbourhood has changed.
  enum : uint8_t { kFree = 0, kKeepA = 1, kKeepB = 2 };
  std::vector<uint8_t> forced_;
  std::vector<Collapse> collapses_;
  std::vector<uint32_t> stamp_;
  uint32_t stamp_id_ = 0;
  // Independent rounds: the round that last locked each vertex (a collapsed vertex and its
  // neighbours), the edges popped while locked (re-costed when the round ends), and counts.
  std::vector<uint32_t> locked_;
  uint32_t round_ = 1;
  uint32_t round_collapses_ = 0;
  std::vector<uint32_t> deferred_;
  float deferred_cost_ = INFINITY;  // cheapest edge put aside in this round
  void end_round();
  uint32_t live_faces_ = 0;
  // Scratch fans, reused so the collapse loop does not allocate.
  std::vector<uint32_t> fan_a_, fan_b_;
  // recost_around: the edges around the centre and their far ends; run: the fans of an edge's
  // two ends, walked side by side.
  std::vector<uint32_t> ring_edges_, ring_;
  std::vector<float> ring_costs_;
  std::vector<std::vector<uint32_t>> ring_fans_;
  struct Walk {
    uint32_t fan, first, at;
    bool backward;
  };
  std::vector<Walk> walks_;
};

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
  reserve_huge(quadric_, nv_);
  quadric_.assign(nv_, Quadric{});
  for (uint32_t f = 0; f < nf_; ++f) {
    const uint32_t* v = &corners_[3 * f];
    const Vec3 p0 = point(v[0]), p1 = point(v[1]), p2 = point(v[2]);
    const Quadric q = triangle_quadric(p0, p1, p2);
    for (int k = 0; k < 3; ++k) quadric_[v[k]] += q;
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
      quadric_[a] += bq;
      quadric_[b] += bq;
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
  collapses_.reserve(nv_);
  recost_all();
  return Status::ok();
}

double Builder::cost_of(const Quadric& q, const Int3& target) const {
  return cost_from_error(q, q.evaluate(point(target)));
}

Candidate Builder::best_candidate(uint32_t c) const {
  const uint32_t a = corners_[next_corner(c)], b = corners_[prev_corner(c)];
  const Int3 pa{pos_[3 * a], pos_[3 * a + 1], pos_[3 * a + 2]};
  const Int3 pb{pos_[3 * b], pos_[3 * b + 1], pos_[3 * b + 2]};
  Quadric q = quadric_[a] + quadric_[b];
  Vec3 g{0, 0, 0};
  double h = 0;
  const bool full = opt_.mode == CollapseMode::kFull;
  if (uses_stars()) {
    Quadric memoryless;
    star_terms(c, a, b, &memoryless, &g, &h);
    const double weight = q.weight;  // the memoryless term adds error, not area
    q += memoryless;
    q.weight = weight;
  }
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
  if (!q.minimize(r, mid, &opt)) {
    consider(snap(mid), true);
    return best;
  }
  if (opt_.preserve_volume) keep_volume(q, r, g, h, &opt);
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
  for (int corner = 0; corner < 8; ++corner) {
    const double cost = cost_from_error(q, errors[corner]);
    if (cost < best.cost) {
      best.cost = cost;
      best.target = {grid[0][corner & 1], grid[1][(corner >> 1) & 1], grid[2][corner >> 2]};
      best.keep_a = true;
    }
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
// the two stars (from the star sums, no walk): the memoryless quadric (faces weighted by area^2 / star area, scaled by the
// option's weight) and the volume constraint g.x = h under which the collapse leaves the
// enclosed volume unchanged (face t sweeps a tetrahedron of signed volume n_t.(x - p_t)/6,
// with n_t its doubled-area normal).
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

// Moves x, within the valley of q, onto the plane g.x = h: minimising q subject to that
// constraint (a Lagrange multiplier) gives x' = x - A^-1 g (g.x - h) / (g.A^-1 g).
void Builder::keep_volume(const Quadric& q, double r, const Vec3& g, double h, Vec3* x) const {
  Vec3 ag;
  if (!q.solve(r, g, &ag)) return;
  const double denom = dot(g, ag);
  if (!(denom > 0)) return;
  const double t = (dot(g, *x) - h) / denom;
  *x = {(*x)[0] - t * ag[0], (*x)[1] - t * ag[1], (*x)[2] - t * ag[2]};
}

// All live edges at once: cheaper than inserting them one by one.
void Builder::recost_all() {
  std::vector<uint32_t> ids;
  std::vector<float> costs;
  ids.reserve(3 * size_t(live_faces_) / 2 + 16);
  costs.reserve(ids.capacity());
  for (uint32_t c = 0; c < 3 * nf_; ++c) {
    if (corners_[c] == kInvalidIndex || canonical(c) != c) continue;
    forced_[c] = kFree;
    ids.push_back(c);
    costs.push_back(float(best_candidate(c).cost));
  }
  heap_.build(ids, costs);
}

// True if moving vertex `moving` to `target` keeps every face of `fan` (except those that also
// contain `other`, which the collapse removes) non-degenerate and facing the same way.
bool Builder::geometry_ok(const std::vector<uint32_t>& fan, uint32_t moving, uint32_t other,
                          const Int3& target) const {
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
    if (area2 == 0) return false;  // exact in the integer grid: a degenerate triangle
    if (dot(n0, n0) > 0 && dot(n0, n1) <= 0) return false;  // foldover
    // Needle: compactness 4 sqrt(3) area / sum of squared edge lengths, below the threshold
    // and below the face's own before the move. (Slivers in the input may become no worse:
    // else a fan of thousands of thin triangles round one vertex could not simplify at all.)
    const Vec3 ab = sub(pb, pa);
    const double perim2 = dot(ea, ea) + dot(eb, eb) + dot(ab, ab);
    const double area = std::sqrt(area2);
    if (2 * std::sqrt(3.0) * area < kMinCompactness * perim2) {
      const Vec3 pa0 = sub(pa, p), pb0 = sub(pb, p);
      const double perim2_before = dot(pa0, pa0) + dot(pb0, pb0) + dot(ab, ab);
      if (area * perim2_before < std::sqrt(dot(n0, n0)) * perim2) return false;
    }
  }
  return true;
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
    if (stats) ++stats->rejected_link;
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
        if (stats) ++stats->rejected_link;
        return false;
      }
    }
  }
  // A wing must keep at least one face (open fan) or three (closed fan), or the surface
  // degenerates (this is the edge part of the link condition, e.g. a tetrahedron).
  if (wing_too_small(w0) || (w1 != kInvalidIndex && wing_too_small(w1))) {
    if (stats) ++stats->rejected_link;
    return false;
  }
  if (!geometry_ok(fan_a_, vs, vt, target) || !geometry_ok(fan_b_, vt, vs, target)) {
    if (stats) ++stats->rejected_geometry;
    return false;
  }
  return true;
}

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
  const Quadric merged = quadric_[vs] + quadric_[vt];
  Collapse rec;
  rec.vs = vs, rec.vt = vt, rec.vl = vl, rec.vr = vr;
  rec.vs_position = {pos_[3 * vs], pos_[3 * vs + 1], pos_[3 * vs + 2]};
  rec.vt_position = {pos_[3 * vt], pos_[3 * vt + 1], pos_[3 * vt + 2]};
  rec.cost = float(cost);
  // The model-unit estimate comes from the accumulated quadric alone (the area-weighted mean
  // squared distance to the original planes), not from the planning terms added to the cost.
  const double accumulated = merged.evaluate(point(target));
  const double mean_sq = merged.weight > 0 ? accumulated / merged.weight : 0;
  rec.error_model = float(std::sqrt(mean_sq) * quantizer_.step);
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
  std::copy(target.begin(), target.end(), pos_.begin() + 3 * vs);
  quadric_[vs] = merged;
  recost_around(vs);
}

void Builder::gather_fans(const uint32_t* vertices, uint32_t n,
                          std::vector<std::vector<uint32_t>>& fans, size_t limit) {
  if (fans.size() < n) fans.resize(n);
  walks_.clear();
  for (uint32_t i = 0; i < n; ++i) {
    fans[i].clear();
    const uint32_t c0 = vertex_corner_[vertices[i]];
    walks_.push_back({i, c0, c0, false});
  }
  // Each walk goes as fan_of does: forward (turn_next) until back at its first corner or at a
  // border, then backward (turn_prev) from its first corner to the other border.
  while (!walks_.empty()) {
    for (size_t j = 0; j < walks_.size();) {
      Walk& w = walks_[j];
      fans[w.fan].push_back(w.at);
      __builtin_prefetch(&corners_[w.at]);
      uint32_t next;
      if (w.backward) {
        next = turn_prev(opposite_.data(), w.at);
      } else {
        next = turn_next(opposite_.data(), w.at);
        if (next == w.first) {
          next = kInvalidIndex;
        } else if (next == kInvalidIndex) {
          w.backward = true;
          next = turn_prev(opposite_.data(), w.first);
        }
      }
      if (next == kInvalidIndex || fans[w.fan].size() > limit) {
        w = walks_.back();
        walks_.pop_back();
        continue;
      }
      w.at = next;
      ++j;
    }
  }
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
  // The far ends' quadrics and the edges' heap positions (either corner may hold the entry).
  for (uint32_t i = 0; i < n; ++i) {
    const char* q = reinterpret_cast<const char*>(&quadric_[ring_[i]]);
    __builtin_prefetch(q);
    __builtin_prefetch(q + sizeof(Quadric) - 1);
    const uint32_t e = ring_edges_[i], o = opposite_[e];
    heap_.prefetch_position(e);
    if (o != kInvalidIndex) heap_.prefetch_position(o);
  }
  // The far ends' star sums (update_stars has just written them) and positions.
  if (!star_.empty()) {
    for (uint32_t i = 0; i < n; ++i) {
      const char* t = reinterpret_cast<const char*>(&star_[ring_[i]]);
      __builtin_prefetch(t);
      __builtin_prefetch(t + 64);
      __builtin_prefetch(&pos_[3 * ring_[i]]);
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

// Ends a round of independent collapses: its locks lapse and the edges it put aside come back.
void Builder::end_round() {
  ++round_;
  round_collapses_ = 0;
  deferred_cost_ = INFINITY;
  // In batches, each in three passes (as in recost_around): fetch the edges' corners, then
  // their ends' quadrics, star sums and positions, then cost them all, then insert them.
  constexpr size_t kBatch = 32;
  for (size_t i0 = 0; i0 < deferred_.size(); i0 += kBatch) {
    const size_t i1 = std::min(deferred_.size(), i0 + kBatch);
    for (size_t i = i0; i < i1; ++i) {
      __builtin_prefetch(&corners_[deferred_[i]]);
      __builtin_prefetch(&opposite_[deferred_[i]]);
    }
    ring_edges_.clear();
    for (size_t i = i0; i < i1; ++i) {
      const uint32_t c = deferred_[i];
      if (corners_[c] == kInvalidIndex) continue;  // its face was collapsed since
      const uint32_t k = canonical(c);
      if (heap_.contains(k)) continue;  // re-costed since it was put aside
      ring_edges_.push_back(k);
      for (uint32_t v : {corners_[next_corner(k)], corners_[prev_corner(k)]}) {
        const char* q = reinterpret_cast<const char*>(&quadric_[v]);
        __builtin_prefetch(q);
        __builtin_prefetch(q + sizeof(Quadric) - 1);
        __builtin_prefetch(&pos_[3 * v]);
        if (!star_.empty()) {
          const char* t = reinterpret_cast<const char*>(&star_[v]);
          __builtin_prefetch(t);
          __builtin_prefetch(t + 64);
        }
      }
    }
    const size_t n = ring_edges_.size();
    ring_costs_.resize(n);
    for (size_t i = 0; i < n; ++i) {
      forced_[ring_edges_[i]] = kFree;
      ring_costs_[i] = float(best_candidate(ring_edges_[i]).cost);
    }
    for (size_t i = 0; i < n; ++i) {
      // An edge listed twice goes in once (the heap's order does not depend on when).
      if (!heap_.contains(ring_edges_[i])) heap_.update(ring_edges_[i], ring_costs_[i]);
    }
  }
  deferred_.clear();
}

void Builder::run(BuildStats* stats) {
  const double total = double(nf_);
  double next_report = 0.01;
  const bool rounds = opt_.independent_rounds;
  if (rounds) {
    reserve_huge(locked_, nv_);
    locked_.assign(nv_, 0);
  }
  for (;;) {
    uint32_t sweep_collapses = 0;
    while (live_faces_ > opt_.base_faces) {
      if (heap_.empty()) {
        if (deferred_.empty()) break;
        end_round();
        continue;
      }
      const uint32_t c = heap_.top();
      // The next top is most likely one of this one's children (positions 1 .. 4 of the 4-ary
      // heap): start fetching their faces.
      for (uint32_t pos = 1; pos < 5 && pos < heap_.size(); ++pos) {
        const uint32_t next = heap_.id_at(pos);
        __builtin_prefetch(&corners_[next]);
        __builtin_prefetch(&opposite_[next]);
      }
      const uint32_t a = corners_[next_corner(c)], b = corners_[prev_corner(c)];
      // In a round, an edge next to a collapse of the same round waits for the next round.
      if (rounds && (locked_[a] == round_ || locked_[b] == round_)) {
        deferred_cost_ = std::min(deferred_cost_, heap_.top_cost());
        heap_.remove(c);
        deferred_.push_back(c);
        continue;
      }
      if (rounds && !deferred_.empty() && heap_.top_cost() > opt_.round_cost_ratio * deferred_cost_) {
        end_round();
        continue;
      }
      // The plan is recomputed rather than stored: it is deterministic and cheap, and storing
      // it per corner would cost 16 bytes a corner of memory traffic. The two fans are walked
      // side by side, as the edge is seldom in the cache.
      const uint32_t ends[2] = {a, b};
      gather_fans(ends, 2, ring_fans_, kMaxValence);
      // An end of very high valence waits until the collapses around it bring it down (or for
      // the next sweep): else each pop of one of its edges, legal or not, walks its whole fan,
      // and a fan of 20000 faces took minutes.
      if (ring_fans_[0].size() > kMaxValence || ring_fans_[1].size() > kMaxValence) {
        heap_.remove(c);
        if (stats) ++stats->rejected_link;
        continue;
      }
      // What the legality checks, the collapse and the re-costing will read of the ring,
      // fetched while the plan is computed: positions, quadrics and star sums, and the heap
      // slots and plan pins of the fan faces' corners (a line per face), since the edges at
      // vs after the collapse are edges of these faces. Also the ring's link stamps and the
      // wings' first corners, where is_legal starts its walks round them.
      const uint32_t o = opposite_[c];
      const uint32_t wings[2] = {corners_[c], o != kInvalidIndex ? corners_[o] : corners_[c]};
      for (uint32_t w : wings) __builtin_prefetch(&vertex_corner_[w]);
      for (int e = 0; e < 2; ++e) {
        for (uint32_t k : ring_fans_[e]) {
          heap_.prefetch_position(k - k % 3);
          __builtin_prefetch(&forced_[k]);
          const uint32_t y = corners_[next_corner(k)];
          __builtin_prefetch(&stamp_[y]);
          __builtin_prefetch(&pos_[3 * y]);
          const char* q = reinterpret_cast<const char*>(&quadric_[y]);
          __builtin_prefetch(q);
          __builtin_prefetch(q + sizeof(Quadric) - 1);
          if (!star_.empty()) {
            const char* t = reinterpret_cast<const char*>(&star_[y]);
            __builtin_prefetch(t);
            __builtin_prefetch(t + 64);
          }
        }
      }
      // The children's faces have arrived during the fan walks: fetch what their pop reads
      // next, their ends' locks and first corners (where their fan walks start).
      for (uint32_t pos = 1; pos < 5 && pos < heap_.size(); ++pos) {
        const uint32_t next = heap_.id_at(pos);
        for (uint32_t v : {corners_[next_corner(next)], corners_[prev_corner(next)]}) {
          if (rounds) __builtin_prefetch(&locked_[v]);
          __builtin_prefetch(&vertex_corner_[v]);
        }
      }
      // The wings' first faces (their corners have arrived).
      for (uint32_t w : wings) {
        const uint32_t k = vertex_corner_[w];
        __builtin_prefetch(&opposite_[k - k % 3]);
      }
      const Candidate plan = best_candidate(c);
      std::swap(fan_a_, ring_fans_[plan.keep_a ? 0 : 1]);
      std::swap(fan_b_, ring_fans_[plan.keep_a ? 1 : 0]);
      if (is_legal(c, plan.keep_a, plan.target, stats, true)) {
        const uint32_t vs = plan.keep_a ? a : b;
        collapse(c, plan.keep_a, plan.target, plan.cost);
        ++sweep_collapses;
        if (rounds) {
          // collapse() left the fan of vs in fan_a_: lock vs and its ring for this round.
          locked_[vs] = round_;
          for (uint32_t k : fan_a_) {
            locked_[corners_[next_corner(k)]] = round_;
            locked_[corners_[prev_corner(k)]] = round_;
          }
          const double live = double(nv_ - collapses_.size());
          if (++round_collapses_ >= std::max(1.0, opt_.round_fraction * live)) end_round();
        }
        if (opt_.progress && 1.0 - live_faces_ / total >= next_report) {
          opt_.progress(1.0 - live_faces_ / total);
          next_report += 0.01;
        }
        continue;
      }
      // Illegal as planned: in full mode retry at an endpoint, which the next pop collapses if
      // it is still the cheapest; otherwise drop the edge until a change next to it re-costs it.
      heap_.remove(c);
      if (opt_.mode == CollapseMode::kFull && forced_[c] == kFree) {
        double best = -1;
        uint8_t best_pin = kFree;
        for (uint8_t pin : {kKeepA, kKeepB}) {
          forced_[c] = pin;
          const Candidate alt = best_candidate(c);
          if (alt.target == plan.target) continue;
          if ((best < 0 || alt.cost < best) && is_legal(c, alt.keep_a, alt.target, nullptr)) {
            best = alt.cost;
            best_pin = pin;
          }
        }
        forced_[c] = best_pin;
        if (best >= 0) heap_.update(c, float(best));
      }
    }
    if (stats) stats->collapses += sweep_collapses;
    if (rounds) end_round();
    if (sweep_collapses == 0 || live_faces_ <= opt_.base_faces) break;
    recost_all();
    if (heap_.empty()) break;
  }
  if (opt_.progress) opt_.progress(1.0);
}

ProgressiveMesh Builder::finish() const {
  ProgressiveMesh pm;
  pm.quantizer = quantizer_;
  std::vector<uint32_t> id(nv_, kInvalidIndex);
  uint32_t next = 0;
  for (uint32_t v = 0; v < nv_; ++v) {
    if (vertex_corner_[v] == kInvalidIndex) continue;
    id[v] = next++;
    pm.base.positions.insert(pm.base.positions.end(), &pos_[3 * v], &pos_[3 * v] + 3);
  }
  const size_t m = collapses_.size();
  for (size_t i = 0; i < m; ++i) id[collapses_[m - 1 - i].vt] = next++;
  for (uint32_t c = 0; c < 3 * nf_; ++c) {
    if (corners_[c] != kInvalidIndex) pm.base.indices.push_back(id[corners_[c]]);
  }
  auto map = [&](uint32_t v) { return v == kInvalidIndex ? kInvalidIndex : id[v]; };
  // error after split i = largest cost among collapses 0 .. m-2-i (still applied).
  std::vector<float> max_cost(m + 1, 0), max_model(m + 1, 0);
  for (size_t k = 0; k < m; ++k) {
    max_cost[k + 1] = std::max(max_cost[k], collapses_[k].cost);
    max_model[k + 1] = std::max(max_model[k], collapses_[k].error_model);
  }
  pm.base_error = max_cost[m];
  pm.base_error_model = max_model[m];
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

}  // namespace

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
  Builder builder(mesh, quantizer, options);
  PM_RETURN_IF_ERROR(builder.init());
  BuildStats local;
  builder.run(stats ? stats : &local);
  return builder.finish();
}

}  // namespace pm
