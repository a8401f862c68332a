// Quadric error metric (Garland & Heckbert, "Surface Simplification Using Quadric Error
// Metrics", SIGGRAPH 1997). A quadric is a symmetric 4x4 matrix [A b; b^T c] stored as its
// 10 distinct coefficients; Q(x) = x^T A x + 2 b^T x + c is a weighted sum of squared
// distances to planes. `weight` accumulates the area the quadric stands for (Chen & Hu's
// average quadric divides by it).
#pragma once

#include <array>
#include <cmath>

namespace pm {

using Vec3 = std::array<double, 3>;

inline Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline double length(const Vec3& a) { return std::sqrt(dot(a, a)); }

struct Quadric {
  // A = [a00 a01 a02; a01 a11 a12; a02 a12 a22], b = (b0, b1, b2), c.
  double a00 = 0, a01 = 0, a02 = 0, a11 = 0, a12 = 0, a22 = 0;
  double b0 = 0, b1 = 0, b2 = 0, c = 0;
  double weight = 0;

  // The quadric of the plane n.x + d = 0 (n of unit length), times w.
  static Quadric plane(const Vec3& n, double d, double w) {
    Quadric q;
    q.a00 = w * n[0] * n[0];
    q.a01 = w * n[0] * n[1];
    q.a02 = w * n[0] * n[2];
    q.a11 = w * n[1] * n[1];
    q.a12 = w * n[1] * n[2];
    q.a22 = w * n[2] * n[2];
    q.b0 = w * n[0] * d;
    q.b1 = w * n[1] * d;
    q.b2 = w * n[2] * d;
    q.c = w * d * d;
    return q;
  }

  Quadric& operator+=(const Quadric& o) {
    a00 += o.a00, a01 += o.a01, a02 += o.a02, a11 += o.a11, a12 += o.a12, a22 += o.a22;
    b0 += o.b0, b1 += o.b1, b2 += o.b2, c += o.c;
    weight += o.weight;
    return *this;
  }
  friend Quadric operator+(Quadric a, const Quadric& b) { return a += b; }

  // Q(x), clamped at 0 (rounding can make it slightly negative).
  double evaluate(const Vec3& x) const {
    const double ax = a00 * x[0] + a01 * x[1] + a02 * x[2];
    const double ay = a01 * x[0] + a11 * x[1] + a12 * x[2];
    const double az = a02 * x[0] + a12 * x[1] + a22 * x[2];
    const double v = x[0] * ax + x[1] * ay + x[2] * az + 2 * (b0 * x[0] + b1 * x[1] + b2 * x[2]) + c;
    return v > 0 ? v : 0;
  }

  // evaluate() at the 8 corners (x[0][i], x[1][j], x[2][k]) of a box, into out[i + 2 j + 4 k]:
  // the same operations in the same order as evaluate() (so the same doubles, bit for bit),
  // with each product and partial sum that corners share computed once.
  void evaluate_box(const double (&x)[3][2], double (&out)[8]) const {
    double p00[2], p01x[2], p02x[2], pb0[2], p01y[2], p11[2], p12y[2], pb1[2];
    double p02z[2], p12z[2], p22[2], pb2[2];
    for (int i = 0; i < 2; ++i) {
      p00[i] = a00 * x[0][i], p01x[i] = a01 * x[0][i], p02x[i] = a02 * x[0][i];
      pb0[i] = b0 * x[0][i];
      p01y[i] = a01 * x[1][i], p11[i] = a11 * x[1][i], p12y[i] = a12 * x[1][i];
      pb1[i] = b1 * x[1][i];
      p02z[i] = a02 * x[2][i], p12z[i] = a12 * x[2][i], p22[i] = a22 * x[2][i];
      pb2[i] = b2 * x[2][i];
    }
    for (int j = 0; j < 2; ++j) {
      for (int i = 0; i < 2; ++i) {
        const double sx = p00[i] + p01y[j], sy = p01x[i] + p11[j], sz = p02x[i] + p12y[j];
        const double sb = pb0[i] + pb1[j];
        for (int k = 0; k < 2; ++k) {
          const double ax = sx + p02z[k], ay = sy + p12z[k], az = sz + p22[k];
          const double v = x[0][i] * ax + x[1][j] * ay + x[2][k] * az + 2 * (sb + pb2[k]) + c;
          out[i + 2 * j + 4 * k] = v > 0 ? v : 0;
        }
      }
    }
  }

  // The minimiser of Q(x) + r |x - center|^2, i.e. the solution of (A + r I) x = r center - b.
  // A small r keeps the system solvable where A is rank-deficient (flat or straight regions)
  // and picks, among the near-optimal points, the one closest to `center`. Returns false if
  // the system is still singular.
  bool minimize(double r, const Vec3& center, Vec3* out) const {
    return solve(r, minimize_rhs(r, center), out);
  }

  // (A + r I)^-1 as cofactors over the determinant (Cramer's rule), for several solves with
  // one matrix: each solve gives the same doubles as Quadric::solve.
  struct Inverse {
    double c00 = 0, c01 = 0, c02 = 0, c11 = 0, c12 = 0, c22 = 0, inv = 0;
    bool ok = false;  // false if the matrix is (numerically) singular
    bool solve(const Vec3& rhs, Vec3* out) const {
      if (!ok) return false;
      const double r0 = rhs[0], r1 = rhs[1], r2 = rhs[2];
      (*out)[0] = (c00 * r0 + c01 * r1 + c02 * r2) * inv;
      (*out)[1] = (c01 * r0 + c11 * r1 + c12 * r2) * inv;
      (*out)[2] = (c02 * r0 + c12 * r1 + c22 * r2) * inv;
      return std::isfinite((*out)[0]) && std::isfinite((*out)[1]) && std::isfinite((*out)[2]);
    }
  };
  Inverse inverse(double r) const {
    Inverse m;
    const double m00 = a00 + r, m11 = a11 + r, m22 = a22 + r;
    // Cofactors of the symmetric matrix.
    m.c00 = m11 * m22 - a12 * a12;
    m.c01 = a02 * a12 - a01 * m22;
    m.c02 = a01 * a12 - a02 * m11;
    const double det = m00 * m.c00 + a01 * m.c01 + a02 * m.c02;
    const double scale = m00 + m11 + m22;
    if (!(std::fabs(det) > 1e-12 * scale * scale * scale)) return m;
    m.c11 = m00 * m22 - a02 * a02;
    m.c12 = a01 * a02 - m00 * a12;
    m.c22 = m00 * m11 - a01 * a01;
    m.inv = 1.0 / det;
    m.ok = true;
    return m;
  }
  // The rhs of minimize(r, center, ...).
  Vec3 minimize_rhs(double r, const Vec3& center) const {
    return {r * center[0] - b0, r * center[1] - b1, r * center[2] - b2};
  }

  // Solves (A + r I) x = rhs; false if the matrix is (numerically) singular.
  bool solve(double r, const Vec3& rhs, Vec3* out) const { return inverse(r).solve(rhs, out); }

  double trace() const { return a00 + a11 + a22; }
};

// The plane quadric of triangle (p0, p1, p2), weighted by its area. Zero for a degenerate
// triangle (it has no plane).
inline Quadric triangle_quadric(const Vec3& p0, const Vec3& p1, const Vec3& p2) {
  const Vec3 n = cross(sub(p1, p0), sub(p2, p0));
  const double len = length(n);
  if (len == 0) return {};
  const Vec3 unit{n[0] / len, n[1] / len, n[2] / len};
  Quadric q = Quadric::plane(unit, -dot(unit, p0), 0.5 * len);
  q.weight = 0.5 * len;
  return q;
}

}  // namespace pm
