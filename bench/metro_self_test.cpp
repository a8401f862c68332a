#include "bench/metro_self_test.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "bench/metro.h"
#include "bench/triangle_grid.h"
#include "common/mesh.h"

namespace pm {
namespace {

// An n x n grid of squares (2 triangles each) over [x0, x1] x [0, 1] at height z, with
// optional bumps z += amp * sin(...) so that it is not flat.
Mesh grid_plane(int n, float x0, float x1, float z, float bump = 0) {
  Mesh m;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const float x = x0 + (x1 - x0) * float(i) / float(n), y = float(j) / float(n);
      m.positions.insert(m.positions.end(), {x, y, z + bump * std::sin(7 * x) * std::cos(5 * y)});
    }
  }
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const uint32_t a = uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n + 1), d = c + 1;
      m.indices.insert(m.indices.end(), {a, b, d, a, d, c});
    }
  }
  return m;
}

// A closed octahedron, radius 1.
Mesh octahedron() {
  Mesh m;
  m.positions = {1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1};
  m.indices = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
  return m;
}

int failures = 0;

void check(bool ok, const char* what, double got, double want) {
  std::printf("%s %-58s got %.9g want %.9g\n", ok ? "PASS" : "FAIL", what, got, want);
  if (!ok) ++failures;
}

void check_near(const char* what, double got, double want, double tol) {
  check(std::fabs(got - want) <= tol, what, got, want);
}

double brute_force_sq(const Mesh& m, const float p[3]) {
  double best = std::numeric_limits<double>::infinity();
  for (uint32_t f = 0; f < m.face_count(); ++f) {
    const float* a = &m.positions[3 * size_t(m.indices[3 * f])];
    const float* b = &m.positions[3 * size_t(m.indices[3 * f + 1])];
    const float* c = &m.positions[3 * size_t(m.indices[3 * f + 2])];
    const float ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const float ac[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    best = std::min(best, double(point_triangle_distance_sq(p, a, ab, ac)));
  }
  return best;
}

}  // namespace

int run_metro_self_test() {
  failures = 0;

  // Point-triangle distance in each Voronoi region of the triangle (0,0,0) (1,0,0) (0,1,0).
  {
    const float a[3] = {0, 0, 0}, ab[3] = {1, 0, 0}, ac[3] = {0, 1, 0};
    struct Case {
      float p[3];
      double want_sq;
      const char* what;
    };
    const Case cases[] = {
        {{0.2f, 0.2f, 0.5f}, 0.25, "point-triangle: above the face"},
        {{-1, -1, 0}, 2.0, "point-triangle: beyond corner a"},
        {{2, -1, 0}, 2.0, "point-triangle: beyond corner b"},
        {{0.5f, -2, 1}, 5.0, "point-triangle: beyond edge ab"},
        {{1, 1, 0}, 0.5, "point-triangle: beyond edge bc"},
        {{-3, 0.5f, 0}, 9.0, "point-triangle: beyond edge ca"},
    };
    for (const Case& c : cases) {
      check_near(c.what, point_triangle_distance_sq(c.p, a, ab, ac), c.want_sq, 1e-6);
    }
    const float deg_ab[3] = {1, 0, 0}, deg_ac[3] = {2, 0, 0};  // collinear corners
    const float p[3] = {3, 1, 0};
    check_near("point-triangle: degenerate (collinear) triangle",
               point_triangle_distance_sq(p, a, deg_ab, deg_ac), 2.0, 1e-6);
  }

  // The grid must give exactly the brute-force nearest distance, far points and bad hints too.
  {
    const Mesh m = grid_plane(24, 0, 1, 0, 0.15f);
    TriangleGrid grid;
    grid.build(m.positions.data(), m.vertex_count(), m.indices.data(), m.face_count());
    uint64_t state = 12345;
    auto rnd = [&] {  // LCG in [0, 1): plenty for test points
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      return float(double(state >> 11) * 0x1.0p-53);
    };
    int mismatches = 0;
    double worst = 0;
    for (int i = 0; i < 20000; ++i) {
      const float spread = i < 10000 ? 1.5f : 8.0f;  // near the surface, then far around it
      const float p[3] = {(rnd() - 0.5f) * spread + 0.5f, (rnd() - 0.5f) * spread + 0.5f,
                          (rnd() - 0.5f) * spread};
      uint32_t hint = i % 3 == 0 ? TriangleGrid::kNoHint : uint32_t(rnd() * m.face_count());
      const double got = grid.nearest_sq(p, &hint), want = brute_force_sq(m, p);
      const double err = std::fabs(got - want);
      worst = std::max(worst, err);
      if (err > 1e-7 * std::max(1.0, want)) ++mismatches;
    }
    check(mismatches == 0, "grid nearest == brute force (20000 points)", worst, 0);
  }

  // Identical meshes: zero both ways (up to float rounding of the sample points).
  {
    const Mesh m = grid_plane(40, 0, 1, 0, 0.2f);
    MetroReference ref(m, 0, 1);
    const MetroResult r = ref.compare(m);
    check(r.rms() < 1e-6 && r.hausdorff() < 1e-6, "identical bumpy grid: RMS and Hausdorff ~ 0",
          r.hausdorff(), 0);
    const Mesh o = octahedron();
    MetroReference ro(o, 100000, 1);
    const MetroResult s = ro.compare(o);
    check(s.rms() < 1e-6 && s.hausdorff() < 1e-6, "identical octahedron: ~ 0", s.hausdorff(), 0);
  }

  // The same flat square, triangulated differently: zero.
  {
    const Mesh fine = grid_plane(30, 0, 1, 0), coarse = grid_plane(1, 0, 1, 0);
    MetroReference ref(fine, 0, 1);
    const MetroResult r = ref.compare(coarse);
    check(r.hausdorff() < 1e-6, "flat square, 1800 vs 2 triangles: ~ 0", r.hausdorff(), 0);
  }

  // A square against the same square shifted by d along its normal: every distance is d.
  {
    const float d = 0.01f;
    const Mesh a = grid_plane(20, 0, 1, 0), b = grid_plane(7, 0, 1, d);
    MetroReference ref(a, 0, 7);
    const MetroResult r = ref.compare(b);
    const double want = d / std::sqrt(2.0);  // diagonal of the unit square
    check_near("plane shifted by d: RMS = d / diag", r.rms(), want, want * 1e-4);
    check_near("plane shifted by d: Hausdorff = d / diag", r.hausdorff(), want, want * 1e-4);
  }

  // One-sided and sampling uniformity: the unit square against its left half. From the half,
  // every distance is 0; from the full square, x - 0.5 for x > 0.5, so max 0.5 and
  // RMS sqrt(int_0^0.5 t^2 dt) = sqrt(1 / 24).
  {
    const Mesh full = grid_plane(32, 0, 1, 0), half = grid_plane(16, 0, 0.5f, 0);
    MetroReference ref(full, 200000, 3);
    const MetroResult r = ref.compare(half);
    check_near("half square: one-sided RMS full -> half = sqrt(1/24)", r.reference_to_mesh.rms,
               std::sqrt(1.0 / 24), 2e-3);
    check_near("half square: one-sided max full -> half = 0.5", r.reference_to_mesh.max, 0.5, 1e-3);
    check_near("half square: one-sided max half -> full = 0", r.mesh_to_reference.max, 0, 1e-6);
    check_near("half square: mean full -> half = 1/8", r.reference_to_mesh.mean, 0.125, 2e-3);
  }

  std::printf("%s: %d failed\n", failures ? "FAILED" : "ALL PASSED", failures);
  return failures;
}

}  // namespace pm
