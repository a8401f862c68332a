// VSPL encoding 3's placement prediction, exactly as PROTOCOL.md 3.6.6 writes it: every
// operation below is one binary64 operation of the document, in its order (this file is
// compiled with -ffp-contract=off).
#include "proto/placement_predict.h"

#include <cmath>

namespace pm {

namespace {

constexpr int kSteps = 3;                // fixed-point steps
constexpr double kRegularization = 1e-7;  // of the trace, toward the edge's midpoint
constexpr double kMinFlatness = 1e-8;     // det(A) / (trace(A) / 3)^3 below this: too flat

struct Sums {
  double a00 = 0, a01 = 0, a02 = 0, a11 = 0, a12 = 0, a22 = 0;
  double b0 = 0, b1 = 0, b2 = 0;
  double g0 = 0, g1 = 0, g2 = 0, h = 0;

  // The plane of face (a, b, c): n = (b - a) x (c - a), d = n.a; adds n n^T, d n, n and d.
  void add_face(const double* a, const double* b, const double* c) {
    const double e0 = b[0] - a[0], e1 = b[1] - a[1], e2 = b[2] - a[2];
    const double f0 = c[0] - a[0], f1 = c[1] - a[1], f2 = c[2] - a[2];
    const double n0 = e1 * f2 - e2 * f1;
    const double n1 = e2 * f0 - e0 * f2;
    const double n2 = e0 * f1 - e1 * f0;
    const double d = n0 * a[0] + n1 * a[1] + n2 * a[2];
    a00 += n0 * n0, a01 += n0 * n1, a02 += n0 * n2;
    a11 += n1 * n1, a12 += n1 * n2, a22 += n2 * n2;
    b0 += d * n0, b1 += d * n1, b2 += d * n2;
    g0 += n0, g1 += n1, g2 += n2;
    h += d;
  }
};

// x = M^-1 v for the symmetric M given by its entries and cofactors, det its determinant.
struct Cofactors {
  double c00, c01, c02, c11, c12, c22, det;
  Cofactors(double m00, double m01, double m02, double m11, double m12, double m22) {
    c00 = m11 * m22 - m12 * m12;
    c01 = m02 * m12 - m01 * m22;
    c02 = m01 * m12 - m02 * m11;
    c11 = m00 * m22 - m02 * m02;
    c12 = m01 * m02 - m00 * m12;
    c22 = m00 * m11 - m01 * m01;
    det = m00 * c00 + m01 * c01 + m02 * c02;
  }
  void solve(const double* v, double* x) const {
    x[0] = (c00 * v[0] + c01 * v[1] + c02 * v[2]) / det;
    x[1] = (c01 * v[0] + c11 * v[1] + c12 * v[2]) / det;
    x[2] = (c02 * v[0] + c12 * v[1] + c22 * v[2]) / det;
  }
};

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
    Sums s;
    for (uint32_t i = 0; i < k; ++i) {
      const uint32_t from_l = i >= il ? i - il : i + k - il;
      s.add_face(from_l < run ? t : y, ring[i + 1 < k ? i + 1 : 0], ring[i]);
    }
    s.add_face(y, t, ring[il]);  // fl = (vs, vt, vl)
    s.add_face(t, y, ring[ir]);  // fr = (vt, vs, vr)
    const double trace = s.a00 + s.a11 + s.a22;
    if (!(trace > 0) || !std::isfinite(trace)) return false;
    const double r = trace * kRegularization;
    const Cofactors plain(s.a00, s.a01, s.a02, s.a11, s.a12, s.a22);
    const double third = trace / 3;
    flatness = plain.det / (third * third * third);
    const Cofactors inv(s.a00 + r, s.a01, s.a02, s.a11 + r, s.a12, s.a22 + r);
    if (!(inv.det > 0) || !std::isfinite(inv.det)) return false;
    // The optimum, pulled toward the edge's midpoint by r, then moved along A^-1 g onto the
    // plane g.x = h that keeps the enclosed volume (the builder's keep_volume).
    const double rhs[3] = {s.b0 + r * (y[0] + dd[0] * 0.5), s.b1 + r * (y[1] + dd[1] * 0.5),
                           s.b2 + r * (y[2] + dd[2] * 0.5)};
    double x[3];
    inv.solve(rhs, x);
    const double g[3] = {s.g0, s.g1, s.g2};
    double ag[3];
    inv.solve(g, ag);
    const double den = g[0] * ag[0] + g[1] * ag[1] + g[2] * ag[2];
    if (den > 0) {
      const double u = (g[0] * x[0] + g[1] * x[1] + g[2] * x[2] - s.h) / den;
      for (int a = 0; a < 3; ++a) x[a] = x[a] - u * ag[a];
    }
    // p (here 0) should be the optimum: move vs(after) by the miss.
    for (int a = 0; a < 3; ++a) y[a] = y[a] - x[a];
  }
  if (!(flatness > kMinFlatness)) return false;
  constexpr double kLimit = 1 << 30;  // far beyond any grid; keeps the rounding in range
  for (int a = 0; a < 3; ++a) {
    if (!(std::fabs(y[a]) < kLimit)) return false;
    const int64_t q = int64_t(p[a]) + int64_t(std::floor(y[a] + 0.5));
    if (q < 0 || q > max_value) return false;
    (*out)[a] = q;
  }
  return true;
}

}  // namespace pm
