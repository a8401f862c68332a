#include "bench/metro.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace pm {
namespace {

// splitmix64 (Steele, Lea & Flood 2014): tiny, fast, and good enough for sample placement.
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return double(next() >> 11) * 0x1.0p-53; }  // [0, 1)

 private:
  uint64_t state_;
};

}  // namespace

double MetroResult::rms() const {
  return std::max(reference_to_mesh.rms, mesh_to_reference.rms) / diagonal;
}

double MetroResult::hausdorff() const {
  return std::max(reference_to_mesh.max, mesh_to_reference.max) / diagonal;
}

double bounding_diagonal(const Mesh& mesh) {
  double lo[3] = {std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
                  std::numeric_limits<double>::max()};
  double hi[3] = {-lo[0], -lo[1], -lo[2]};
  for (uint32_t v : mesh.indices) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], double(mesh.positions[3 * size_t(v) + k]));
      hi[k] = std::max(hi[k], double(mesh.positions[3 * size_t(v) + k]));
    }
  }
  if (mesh.indices.empty()) return 0;
  return std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                   (hi[2] - lo[2]) * (hi[2] - lo[2]));
}

OneSidedDistance one_sided_distance(const Mesh& from, uint64_t count, uint64_t seed,
                                    TriangleGrid& to) {
  OneSidedDistance out;
  const size_t faces = from.face_count();
  if (faces == 0 || count == 0) return out;

  // Cumulative area, the inverse CDF for area-weighted triangle choice.
  std::vector<double> cdf(faces + 1);
  cdf[0] = 0;
  const float* pos = from.positions.data();
  for (size_t f = 0; f < faces; ++f) {
    const float* a = pos + 3 * size_t(from.indices[3 * f]);
    const float* b = pos + 3 * size_t(from.indices[3 * f + 1]);
    const float* c = pos + 3 * size_t(from.indices[3 * f + 2]);
    const double u[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
    const double v[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
    const double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                         u[0] * v[1] - u[1] * v[0]};
    cdf[f + 1] = cdf[f] + 0.5 * std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  }
  const double total = cdf[faces];
  if (!(total > 0)) return out;  // all triangles degenerate: nothing to sample

  Rng rng(seed);
  double sum = 0, sum_sq = 0, max_d = 0;
  uint32_t hint = TriangleGrid::kNoHint;
  size_t f = 0;
  const double stratum = total / double(count);
  for (uint64_t k = 0; k < count; ++k) {
    // Stratum k of the cumulative area, then the triangle it lands in.
    const double s = (double(k) + rng.uniform()) * stratum;
    while (f + 1 < faces && cdf[f + 1] <= s) ++f;
    const double area_f = cdf[f + 1] - cdf[f];
    // Expected samples in this triangle: how deep the subdivision below must go.
    const double expected = area_f / stratum;
    double t = std::clamp((s - cdf[f]) / area_f, 0.0, std::nextafter(1.0, 0.0));
    const float* pa = pos + 3 * size_t(from.indices[3 * f]);
    const float* pb = pos + 3 * size_t(from.indices[3 * f + 1]);
    const float* pc = pos + 3 * size_t(from.indices[3 * f + 2]);
    // Corners of the current sub-triangle, then its edge midpoints: a b c, ab bc ca.
    double v[6][3];
    for (int j = 0; j < 3; ++j) {
      v[0][j] = pa[j];
      v[1][j] = pb[j];
      v[2][j] = pc[j];
    }
    // Walk down the 4-way midpoint subdivision, one base-4 digit of t per level: the four
    // children have equal areas, so t uniform gives a uniform point, and consecutive strata
    // land in nearby sub-triangles (samples stay in surface order, good for the hint).
    // Child order: corner a, centre, corner b, corner c (each touches the next).
    static constexpr int kChild[4][3] = {{0, 3, 5}, {4, 5, 3}, {3, 1, 4}, {5, 4, 2}};
    for (double cells = 1; cells < expected; cells *= 4) {
      const int digit = std::min(int(t * 4), 3);
      t = t * 4 - digit;
      for (int j = 0; j < 3; ++j) {
        v[3][j] = 0.5 * (v[0][j] + v[1][j]);
        v[4][j] = 0.5 * (v[1][j] + v[2][j]);
        v[5][j] = 0.5 * (v[2][j] + v[0][j]);
      }
      double next[3][3];
      for (int k = 0; k < 3; ++k) {
        for (int j = 0; j < 3; ++j) next[k][j] = v[kChild[digit][k]][j];
      }
      for (int k = 0; k < 3; ++k) {
        for (int j = 0; j < 3; ++j) v[k][j] = next[k][j];
      }
    }
    // A uniform point of the last sub-triangle.
    double r1 = rng.uniform(), r2 = rng.uniform();
    if (r1 + r2 > 1) {  // fold the far half of the parallelogram back onto the triangle
      r1 = 1 - r1;
      r2 = 1 - r2;
    }
    float p[3];
    for (int j = 0; j < 3; ++j) {
      p[j] = float(v[0][j] + r1 * (v[1][j] - v[0][j]) + r2 * (v[2][j] - v[0][j]));
    }
    const double d = std::sqrt(double(to.nearest_sq(p, &hint)));
    sum += d;
    sum_sq += d * d;
    max_d = std::max(max_d, d);
  }
  out.samples = count;
  out.mean = sum / double(count);
  out.rms = std::sqrt(sum_sq / double(count));
  out.max = max_d;
  return out;
}

MetroReference::MetroReference(const Mesh& reference, uint64_t samples_per_direction, uint64_t seed)
    : reference_(reference), samples_(samples_per_direction), seed_(seed) {
  grid_.build(reference.positions.data(), reference.vertex_count(), reference.indices.data(),
              reference.face_count());
  diagonal_ = bounding_diagonal(reference);
}

MetroResult MetroReference::compare(const Mesh& mesh) {
  MetroResult r;
  r.diagonal = diagonal_;
  const uint64_t n =
      samples_ ? samples_ : 10 * uint64_t(std::max(reference_.face_count(), mesh.face_count()));
  if (mesh.face_count() == 0) {
    r.reference_to_mesh.samples = n;
    r.reference_to_mesh.mean = r.reference_to_mesh.rms = r.reference_to_mesh.max =
        std::numeric_limits<double>::infinity();
    return r;
  }
  TriangleGrid mesh_grid;
  mesh_grid.build(mesh.positions.data(), mesh.vertex_count(), mesh.indices.data(),
                  mesh.face_count());
  // Different seeds per direction so the two sample sets are independent.
  r.reference_to_mesh = one_sided_distance(reference_, n, seed_, mesh_grid);
  r.mesh_to_reference = one_sided_distance(mesh, n, seed_ ^ 0x5DEECE66Dull, grid_);
  return r;
}

}  // namespace pm
