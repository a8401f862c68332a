// VSPL encoding 3's placement prediction, exactly as PROTOCOL.md 3.6.6 writes it: every
// operation below is one binary64 operation of the document, in its order (this file is
// compiled with -ffp-contract=off).
#include "proto/placement_predict.h"

#include <cmath>
#include <cstring>

namespace pm {

namespace {

constexpr int kSteps = 3;                // fixed-point steps
constexpr double kRegularization = 1e-7;  // of the trace, toward the edge's midpoint
constexpr double kMinFlatness = 1e-8;     // det(A) / (trace(A) / 3)^3 below this: too flat

// One split's values (double), or four splits' (Lanes, one split a lane: predict_placements).
// GCC and Clang lower Lanes to AVX2 registers in the avx2 version and to pairs of SSE2
// registers otherwise; each lane is the scalar operation, correctly rounded, so every build
// gives the same bits. (The helpers taking and returning vectors are inlined: no call passes
// one, so GCC's note that such calls would change the ABI without AVX does not apply.)
#pragma GCC diagnostic ignored "-Wpsabi"
typedef double Lanes __attribute__((vector_size(32)));
typedef int64_t Mask __attribute__((vector_size(32)));  // per lane: all ones or zero

template <class T>
struct PlaneSums {
  T a00{}, a01{}, a02{}, a11{}, a12{}, a22{};
  T b0{}, b1{}, b2{};
  T g0{}, g1{}, g2{}, h{};

  // The plane of face (a, b, c): n = (b - a) x (c - a), d = n.a; adds n n^T, d n, n and d.
  [[gnu::always_inline]] void add_face(const T* a, const T* b, const T* c) {
    const T e0 = b[0] - a[0], e1 = b[1] - a[1], e2 = b[2] - a[2];
    const T f0 = c[0] - a[0], f1 = c[1] - a[1], f2 = c[2] - a[2];
    const T n0 = e1 * f2 - e2 * f1;
    const T n1 = e2 * f0 - e0 * f2;
    const T n2 = e0 * f1 - e1 * f0;
    const T d = n0 * a[0] + n1 * a[1] + n2 * a[2];
    a00 += n0 * n0, a01 += n0 * n1, a02 += n0 * n2;
    a11 += n1 * n1, a12 += n1 * n2, a22 += n2 * n2;
    b0 += d * n0, b1 += d * n1, b2 += d * n2;
    g0 += n0, g1 += n1, g2 += n2;
    h += d;
  }
};

// x = M^-1 v for the symmetric M given by its entries and cofactors, det its determinant.
template <class T>
struct Cofactors {
  T c00, c01, c02, c11, c12, c22, det;
  [[gnu::always_inline]] Cofactors(T m00, T m01, T m02, T m11, T m12, T m22) {
    c00 = m11 * m22 - m12 * m12;
    c01 = m02 * m12 - m01 * m22;
    c02 = m01 * m12 - m02 * m11;
    c11 = m00 * m22 - m02 * m02;
    c12 = m01 * m02 - m00 * m12;
    c22 = m00 * m11 - m01 * m01;
    det = m00 * c00 + m01 * c01 + m02 * c02;
  }
  [[gnu::always_inline]] void solve(const T* v, T* x) const {
    x[0] = (c00 * v[0] + c01 * v[1] + c02 * v[2]) / det;
    x[1] = (c01 * v[0] + c11 * v[1] + c12 * v[2]) / det;
    x[2] = (c02 * v[0] + c12 * v[1] + c22 * v[2]) / det;
  }
};

// The optimum x of the sums' quadric, pulled toward the edge's midpoint by r, and what moves
// it along A^-1 g onto the plane g.x = h that keeps the enclosed volume (the builder's
// keep_volume): ag = A^-1 g, den = g.ag and u = (g.x - h) / den; x - u ag is on the plane
// when den > 0 (the caller's test: u is garbage otherwise).
template <class T>
[[gnu::always_inline]] inline void volume_optimum(const PlaneSums<T>& s, const Cofactors<T>& inv,
                                                  T r, const T* y, const T* dd, T half, T* x,
                                                  T* ag, T* den, T* u) {
  const T rhs[3] = {s.b0 + r * (y[0] + dd[0] * half), s.b1 + r * (y[1] + dd[1] * half),
                    s.b2 + r * (y[2] + dd[2] * half)};
  inv.solve(rhs, x);
  const T g[3] = {s.g0, s.g1, s.g2};
  inv.solve(g, ag);
  *den = g[0] * ag[0] + g[1] * ag[1] + g[2] * ag[2];
  *u = (g[0] * x[0] + g[1] * x[1] + g[2] * x[2] - s.h) / *den;
}

// vs(after) = p + y rounded to the nearest grid point (ties up), if it lies in [0, max_value]
// on every axis; `out` is written only then. Shared by the scalar and the lane predictions, so
// that both round alike.
bool round_onto_grid(const int32_t* p, const double* y, int32_t max_value,
                     std::array<int64_t, 3>* out) {
  constexpr double kLimit = 1 << 30;  // far beyond any grid; keeps the rounding in range
  std::array<int64_t, 3> q;
  for (int a = 0; a < 3; ++a) {
    if (!(std::fabs(y[a]) < kLimit)) return false;
    q[size_t(a)] = int64_t(p[a]) + int64_t(std::floor(y[a] + 0.5));
    if (q[size_t(a)] < 0 || q[size_t(a)] > max_value) return false;
  }
  *out = q;
  return true;
}

}  // namespace

bool predict_placement(const int32_t* p, const std::array<int64_t, 3>& d,
                       const int32_t* positions, const std::vector<uint32_t>& nb, uint32_t il,
                       uint32_t ir, int32_t max_value, std::array<int64_t, 3>* out) {
  const uint32_t k = uint32_t(nb.size());
  if (k < 3 || k > kMaxPlacementFan || il >= k || ir >= k || il == ir) return false;
  // Everything relative to p: the ring, and y = vs(after) - p, first guess -D / 2.
  double ring[kMaxPlacementFan][3];
  for (uint32_t i = 0; i < k; ++i) {
    const int32_t* q = &positions[3 * size_t(nb[i])];
    for (int a = 0; a < 3; ++a) ring[i][a] = double(int64_t(q[a]) - p[a]);
  }
  const double dd[3] = {double(d[0]), double(d[1]), double(d[2])};
  double y[3] = {-dd[0] * 0.5, -dd[1] * 0.5, -dd[2] * 0.5};
  // Fan face i is (vn, nb[i + 1], nb[i]) with vn = vt for i in the run il, il + 1, .., ir - 1
  // (mod k), else vs.
  const uint32_t run = ir > il ? ir - il : ir + k - il;
  double flatness = 0;
  for (int step = 0; step < kSteps; ++step) {
    const double t[3] = {y[0] + dd[0], y[1] + dd[1], y[2] + dd[2]};  // vt
    PlaneSums<double> s;
    for (uint32_t i = 0; i < k; ++i) {
      const uint32_t from_l = i >= il ? i - il : i + k - il;
      s.add_face(from_l < run ? t : y, ring[i + 1 < k ? i + 1 : 0], ring[i]);
    }
    s.add_face(y, t, ring[il]);  // fl = (vs, vt, vl)
    s.add_face(t, y, ring[ir]);  // fr = (vt, vs, vr)
    const double trace = s.a00 + s.a11 + s.a22;
    if (!(trace > 0) || !std::isfinite(trace)) return false;
    const double r = trace * kRegularization;
    const Cofactors<double> plain(s.a00, s.a01, s.a02, s.a11, s.a12, s.a22);
    const double third = trace / 3;
    flatness = plain.det / (third * third * third);
    const Cofactors<double> inv(s.a00 + r, s.a01, s.a02, s.a11 + r, s.a12, s.a22 + r);
    if (!(inv.det > 0) || !std::isfinite(inv.det)) return false;
    // The optimum, pulled toward the edge's midpoint by r, then moved along A^-1 g onto the
    // plane g.x = h that keeps the enclosed volume (the builder's keep_volume).
    double x[3], ag[3], den, u;
    volume_optimum(s, inv, r, y, dd, 0.5, x, ag, &den, &u);
    if (den > 0) {
      for (int a = 0; a < 3; ++a) x[a] = x[a] - u * ag[a];
    }
    // p (here 0) should be the optimum: move vs(after) by the miss.
    for (int a = 0; a < 3; ++a) y[a] = y[a] - x[a];
  }
  if (!(flatness > kMinFlatness)) return false;
  return round_onto_grid(p, y, max_value, out);
}

namespace {

// predict_placements(): four lanes of binary64, one split each (Lanes, above).
[[gnu::always_inline]] inline Lanes select(Mask m, Lanes a, Lanes b) {
  return (Lanes)(((Mask)a & m) | ((Mask)b & ~m));
}
[[gnu::always_inline]] inline Mask select(Mask m, Mask a, Mask b) { return (a & m) | (b & ~m); }
[[gnu::always_inline]] inline Lanes splat(double x) { return Lanes{x, x, x, x}; }
[[gnu::always_inline]] inline Mask is_finite(Lanes x) {
  return (x < splat(INFINITY)) & (x > splat(-INFINITY));
}

// The largest fan the lanes take (their arrays are on the stack); larger ones go one by one.
constexpr uint32_t kLaneFan = 32;

// Whether predict_placement() goes past its first test for this query.
bool admissible(const PlacementQuery& q) {
  const uint32_t k = uint32_t(q.nb->size());
  return k >= 3 && k <= kMaxPlacementFan && q.il < k && q.ir < k && q.il != q.ir;
}

// The body of predict_placements(), inlined into each target's clone.
[[gnu::always_inline]] inline void predict_lanes(const PlacementQuery* queries, uint32_t count,
                                                 const int32_t* positions, int32_t max_value,
                                                 bool* ok, std::array<int64_t, 3>* out) {
  constexpr uint32_t W = kPlacementLanes;
  // Lanes without an admissible query repeat the first admissible one (their results are
  // dropped), so that every lane computes on real, finite data.
  uint32_t lane_query[W];
  uint32_t first = W;
  for (uint32_t l = 0; l < W; ++l) {
    const bool live = l < count && admissible(queries[l]);
    if (l < count) ok[l] = false;
    if (live && first == W) first = l;
    lane_query[l] = live ? l : W;
  }
  if (first == W) return;
  uint32_t kmax = 0, kmin = kMaxPlacementFan;
  for (uint32_t l = 0; l < W; ++l) {
    if (lane_query[l] == W) lane_query[l] = first;
    const uint32_t k = uint32_t(queries[lane_query[l]].nb->size());
    kmax = k > kmax ? k : kmax;
    kmin = k < kmin ? k : kmin;
  }
  if (kmax > kLaneFan) {
    // A rare large fan: each query alone (the same results), so the lanes' arrays stay small.
    for (uint32_t l = 0; l < count; ++l) {
      const PlacementQuery& q = queries[l];
      ok[l] = predict_placement(q.p, q.d, positions, *q.nb, q.il, q.ir, max_value, &out[l]);
    }
    return;
  }
  // The rings relative to p: rel[l][i] is nb[i] - p of lane l, rel[l][k] = rel[l][0], zeros
  // past that up to kmax; then ring[i][a] is coordinate a of rel[.][i] in each lane, so fan
  // face i of a lane is (vn, ring[i + 1], ring[i]) for i < k. Past its k a lane's face is
  // made (vn, vn, vn), which adds exact zeros to its sums (they start at +0, so they are never
  // -0, and x + +-0 = x). Lanes are gathered from scalars already in memory, not stored one
  // element at a time into a vector (a load of a vector written that way waits for all four
  // stores).
  double rel[W][kLaneFan + 1][3];
  Lanes ring[kLaneFan + 1][3];
  Mask kv, ilv, runv;
  Lanes dd[3], y[3], wl[3], wr[3];
  for (uint32_t l = 0; l < W; ++l) {
    const PlacementQuery& q = queries[lane_query[l]];
    const uint32_t k = uint32_t(q.nb->size());
    const uint32_t* nb = q.nb->data();
    for (uint32_t i = 0; i < k; ++i) {
      const int32_t* v = &positions[3 * size_t(nb[i])];
      for (int a = 0; a < 3; ++a) rel[l][i][a] = double(int64_t(v[a]) - q.p[a]);
    }
    for (int a = 0; a < 3; ++a) rel[l][k][a] = rel[l][0][a];
    for (uint32_t i = k + 1; i <= kmax; ++i) rel[l][i][0] = rel[l][i][1] = rel[l][i][2] = 0;
    kv[l] = k;
    ilv[l] = q.il;
    runv[l] = q.ir > q.il ? q.ir - q.il : q.ir + k - q.il;
  }
  for (uint32_t i = 0; i <= kmax; ++i) {
    for (int a = 0; a < 3; ++a) ring[i][a] = Lanes{rel[0][i][a], rel[1][i][a], rel[2][i][a], rel[3][i][a]};
  }
  for (int a = 0; a < 3; ++a) {
    const PlacementQuery* q[W] = {&queries[lane_query[0]], &queries[lane_query[1]],
                                  &queries[lane_query[2]], &queries[lane_query[3]]};
    dd[a] = Lanes{double(q[0]->d[size_t(a)]), double(q[1]->d[size_t(a)]),
                  double(q[2]->d[size_t(a)]), double(q[3]->d[size_t(a)])};
    y[a] = -dd[a] * splat(0.5);
    wl[a] = Lanes{rel[0][q[0]->il][a], rel[1][q[1]->il][a], rel[2][q[2]->il][a], rel[3][q[3]->il][a]};
    wr[a] = Lanes{rel[0][q[0]->ir][a], rel[1][q[1]->ir][a], rel[2][q[2]->ir][a], rel[3][q[3]->ir][a]};
  }
  // Per face: whether it goes to vt (its position from il, mod k, is below the run) and
  // whether it is in the lane's fan at all.
  Mask to_t[kLaneFan], in_fan[kLaneFan];
  for (uint32_t i = 0; i < kmax; ++i) {
    const Mask iv = Mask{i, i, i, i};
    const Mask from_l = select(iv >= ilv, iv - ilv, iv + kv - ilv);
    to_t[i] = from_l < runv;
    in_fan[i] = iv < kv;
  }
  Mask bad = Mask{0, 0, 0, 0};
  Lanes flatness = splat(0);
  const Lanes zero = splat(0);
  for (int step = 0; step < kSteps; ++step) {
    const Lanes t[3] = {y[0] + dd[0], y[1] + dd[1], y[2] + dd[2]};  // vt
    PlaneSums<Lanes> s;
    for (uint32_t i = 0; i < kmin; ++i) {
      const Lanes vn[3] = {select(to_t[i], t[0], y[0]), select(to_t[i], t[1], y[1]),
                           select(to_t[i], t[2], y[2])};
      s.add_face(vn, ring[i + 1], ring[i]);
    }
    for (uint32_t i = kmin; i < kmax; ++i) {
      const Mask m = in_fan[i];
      const Lanes vn[3] = {select(to_t[i], t[0], y[0]), select(to_t[i], t[1], y[1]),
                           select(to_t[i], t[2], y[2])};
      const Lanes b[3] = {select(m, ring[i + 1][0], vn[0]), select(m, ring[i + 1][1], vn[1]),
                          select(m, ring[i + 1][2], vn[2])};
      const Lanes c[3] = {select(m, ring[i][0], vn[0]), select(m, ring[i][1], vn[1]),
                          select(m, ring[i][2], vn[2])};
      s.add_face(vn, b, c);
    }
    s.add_face(y, t, wl);  // fl = (vs, vt, vl)
    s.add_face(t, y, wr);  // fr = (vt, vs, vr)
    const Lanes trace = s.a00 + s.a11 + s.a22;
    bad |= ~(trace > zero) | ~is_finite(trace);
    const Lanes r = trace * splat(kRegularization);
    const Cofactors<Lanes> plain(s.a00, s.a01, s.a02, s.a11, s.a12, s.a22);
    const Lanes third = trace / splat(3);
    flatness = plain.det / (third * third * third);
    const Cofactors<Lanes> inv(s.a00 + r, s.a01, s.a02, s.a11 + r, s.a12, s.a22 + r);
    bad |= ~(inv.det > zero) | ~is_finite(inv.det);
    Lanes x[3], ag[3], den, u;
    volume_optimum(s, inv, r, y, dd, splat(0.5), x, ag, &den, &u);
    const Mask project = den > zero;
    for (int a = 0; a < 3; ++a) x[a] = select(project, x[a] - u * ag[a], x[a]);
    for (int a = 0; a < 3; ++a) y[a] = y[a] - x[a];
  }
  bad |= ~(flatness > splat(kMinFlatness));
  for (uint32_t l = 0; l < count; ++l) {
    if (lane_query[l] != l || bad[l] != 0) continue;
    const double lane_y[3] = {y[0][l], y[1][l], y[2][l]};
    ok[l] = round_onto_grid(queries[l].p, lane_y, max_value, &out[l]);
  }
}

#if defined(__x86_64__) || defined(__i386__)
[[gnu::target("avx2")]] void predict_placements_avx2(const PlacementQuery* queries,
                                                    uint32_t count, const int32_t* positions,
                                                    int32_t max_value, bool* ok,
                                                    std::array<int64_t, 3>* out) {
  predict_lanes(queries, count, positions, max_value, ok, out);
}
#endif

void predict_placements_portable(const PlacementQuery* queries, uint32_t count,
                             const int32_t* positions, int32_t max_value, bool* ok,
                             std::array<int64_t, 3>* out) {
  predict_lanes(queries, count, positions, max_value, ok, out);
}

}  // namespace

void predict_placements(const PlacementQuery* queries, uint32_t count, const int32_t* positions,
                        int32_t max_value, bool* ok, std::array<int64_t, 3>* out) {
#if defined(__x86_64__) || defined(__i386__)
  static const bool avx2 = __builtin_cpu_supports("avx2");
  if (avx2) {
    predict_placements_avx2(queries, count, positions, max_value, ok, out);
    return;
  }
#endif
  predict_placements_portable(queries, count, positions, max_value, ok, out);
}

}  // namespace pm
