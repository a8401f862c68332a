#include "bench/triangle_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace pm {
namespace {

// Cell edge = kCellFactor * sqrt(mean triangle area): a few triangles per non-empty cell.
constexpr float kCellFactor = 2.0f;
// Dense grid: cap the cell count relative to the triangle count (the surface only touches a
// thin layer of cells, so most cells are empty and cost 4 bytes each).
constexpr size_t kCellsPerTriangle = 16;
constexpr size_t kMinCells = 1 << 12;
constexpr size_t kMaxCells = size_t(1) << 27;
constexpr int kCoordClamp = 1 << 20;  // keeps cell coordinates of far points in int range

// Spreads the low 21 bits of v to every third bit (for a 63-bit Morton code).
inline uint64_t spread_bits(uint64_t v) {
  v &= 0x1FFFFF;
  v = (v | v << 32) & 0x1F00000000FFFFull;
  v = (v | v << 16) & 0x1F0000FF0000FFull;
  v = (v | v << 8) & 0x100F00F00F00F00Full;
  v = (v | v << 4) & 0x10C30C30C30C30C3ull;
  v = (v | v << 2) & 0x1249249249249249ull;
  return v;
}

inline float dot3(const float* a, const float* b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

inline float segment_distance_sq(const float* ap, const float* d) {
  const float dd = dot3(d, d);
  float t = dd > 0 ? dot3(ap, d) / dd : 0.0f;
  t = std::clamp(t, 0.0f, 1.0f);
  const float q[3] = {ap[0] - t * d[0], ap[1] - t * d[1], ap[2] - t * d[2]};
  return dot3(q, q);
}

// Normalizes n; leaves it zero if it is too short to have a direction.
inline void unit_or_zero(float* n) {
  const float len = std::sqrt(dot3(n, n));
  const float s = len > 0 && std::isfinite(1.0f / len) ? 1.0f / len : 0.0f;
  for (int k = 0; k < 3; ++k) n[k] *= s;
}

// n: the unit normal, or zero if the triangle is degenerate.
float distance_sq_with_normal(const float p[3], const float a[3], const float ab[3],
                              const float ac[3], const float n[3]) {
  // Voronoi regions of the corners, then of the edges, else the face (Ericson, Real-Time
  // Collision Detection, 5.1.5), written in terms of ap = p - a.
  const float ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
  const float d1 = dot3(ab, ap), d2 = dot3(ac, ap);
  if (d1 <= 0 && d2 <= 0) return dot3(ap, ap);
  const float bp[3] = {ap[0] - ab[0], ap[1] - ab[1], ap[2] - ab[2]};
  const float d3 = dot3(ab, bp), d4 = dot3(ac, bp);
  if (d3 >= 0 && d4 <= d3) return dot3(bp, bp);
  const float vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return segment_distance_sq(ap, ab);
  const float cp[3] = {ap[0] - ac[0], ap[1] - ac[1], ap[2] - ac[2]};
  const float d5 = dot3(ab, cp), d6 = dot3(ac, cp);
  if (d6 >= 0 && d5 <= d6) return dot3(cp, cp);
  const float vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return segment_distance_sq(ap, ac);
  const float va = d3 * d6 - d5 * d4;
  const float bc[3] = {ac[0] - ab[0], ac[1] - ab[1], ac[2] - ab[2]};
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) return segment_distance_sq(bp, bc);
  if (n[0] != 0 || n[1] != 0 || n[2] != 0) {
    // Inside the face: the plane distance is more accurate than p minus its projection.
    const float h = dot3(ap, n);
    return h * h;
  }
  // Degenerate (collinear) triangle: the nearest of its three segments.
  return std::min(
      {segment_distance_sq(ap, ab), segment_distance_sq(ap, ac), segment_distance_sq(bp, bc)});
}

}  // namespace

float point_triangle_distance_sq(const float p[3], const float a[3], const float ab[3],
                                 const float ac[3]) {
  float n[3] = {ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2],
                ab[0] * ac[1] - ab[1] * ac[0]};
  unit_or_zero(n);
  return distance_sq_with_normal(p, a, ab, ac, n);
}

void TriangleGrid::build(const float* positions, size_t vertex_count, const uint32_t* indices,
                         size_t face_count) {
  (void)vertex_count;
  tris_.resize(face_count);
  offsets_.clear();
  refs_.clear();
  if (face_count == 0) return;

  // Triangles, their bounding box and total area.
  float lo[3] = {std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
                 std::numeric_limits<float>::max()};
  float hi[3] = {-lo[0], -lo[1], -lo[2]};
  double area = 0;
  for (size_t f = 0; f < face_count; ++f) {
    const float* a = positions + 3 * size_t(indices[3 * f]);
    const float* b = positions + 3 * size_t(indices[3 * f + 1]);
    const float* c = positions + 3 * size_t(indices[3 * f + 2]);
    Tri& t = tris_[f];
    float* n = t.n;
    for (int k = 0; k < 3; ++k) {
      t.a[k] = a[k];
      t.ab[k] = b[k] - a[k];
      t.ac[k] = c[k] - a[k];
      lo[k] = std::min({lo[k], a[k], b[k], c[k]});
      hi[k] = std::max({hi[k], a[k], b[k], c[k]});
    }
    n[0] = t.ab[1] * t.ac[2] - t.ab[2] * t.ac[1];
    n[1] = t.ab[2] * t.ac[0] - t.ab[0] * t.ac[2];
    n[2] = t.ab[0] * t.ac[1] - t.ab[1] * t.ac[0];
    area += 0.5 * std::sqrt(double(dot3(n, n)));
    unit_or_zero(n);
    // Sphere around the box centre: not the smallest, but cheap and never too small.
    float r2 = 0;
    for (int k = 0; k < 3; ++k) {
      const float mn = std::min({0.0f, t.ab[k], t.ac[k]}), mx = std::max({0.0f, t.ab[k], t.ac[k]});
      t.c[k] = t.a[k] + 0.5f * (mn + mx);
      r2 += 0.25f * (mx - mn) * (mx - mn);
    }
    t.r = std::sqrt(r2) * 1.0001f;
  }

  // Cell size from the mean triangle area, grown until the dense grid fits the cell budget.
  const double ext[3] = {double(hi[0]) - lo[0], double(hi[1]) - lo[1], double(hi[2]) - lo[2]};
  const double diag = std::sqrt(ext[0] * ext[0] + ext[1] * ext[1] + ext[2] * ext[2]);
  double cell = kCellFactor * std::sqrt(area / double(face_count));
  if (!(cell > diag * 1e-6)) cell = diag > 0 ? diag * 1e-3 : 1.0;
  const size_t budget = std::clamp(face_count * kCellsPerTriangle, kMinCells, kMaxCells);
  size_t cells = 0;
  for (;;) {
    cells = 1;
    for (int k = 0; k < 3; ++k) {
      dims_[k] = std::max(1, int(std::ceil(ext[k] / cell)));
      cells *= size_t(dims_[k]);
    }
    if (cells <= budget) break;
    cell *= 1.1;
  }
  cell_ = float(cell);
  inv_cell_ = float(1.0 / cell);
  for (int k = 0; k < 3; ++k) gap_sq_[k].assign(size_t(dims_[k]), 0.0f);
  for (int k = 0; k < 3; ++k) origin_[k] = lo[k];

  // Store triangles in Morton order of their cells, so that neighbouring cells' triangles
  // share cache lines (the input order may be anything).
  {
    std::vector<std::pair<uint64_t, uint32_t>> keys(face_count);
    for (size_t f = 0; f < face_count; ++f) {
      uint64_t code = 0;
      for (int k = 0; k < 3; ++k) {
        const int ck = std::clamp(int((tris_[f].c[k] - origin_[k]) * inv_cell_), 0, dims_[k] - 1);
        code |= spread_bits(uint64_t(ck)) << k;
      }
      keys[f] = {code, uint32_t(f)};
    }
    std::sort(keys.begin(), keys.end());
    std::vector<Tri> sorted(face_count);
    for (size_t i = 0; i < face_count; ++i) sorted[i] = tris_[keys[i].second];
    tris_.swap(sorted);
  }

  // CSR: count the cells each triangle's box overlaps, prefix-sum, then fill.
  offsets_.assign(cells + 1, 0);
  auto cell_range = [&](size_t f, int* c0, int* c1) {
    const Tri& t = tris_[f];
    for (int k = 0; k < 3; ++k) {
      const float mn = t.a[k] + std::min({0.0f, t.ab[k], t.ac[k]});
      const float mx = t.a[k] + std::max({0.0f, t.ab[k], t.ac[k]});
      c0[k] = std::clamp(int((mn - origin_[k]) * inv_cell_), 0, dims_[k] - 1);
      c1[k] = std::clamp(int((mx - origin_[k]) * inv_cell_), 0, dims_[k] - 1);
    }
  };
  const size_t dx = size_t(dims_[0]), dxy = size_t(dims_[0]) * size_t(dims_[1]);
  for (int pass = 0; pass < 2; ++pass) {
    for (size_t f = 0; f < face_count; ++f) {
      int c0[3], c1[3];
      cell_range(f, c0, c1);
      for (int z = c0[2]; z <= c1[2]; ++z) {
        for (int y = c0[1]; y <= c1[1]; ++y) {
          for (int x = c0[0]; x <= c1[0]; ++x) {
            const size_t c = size_t(z) * dxy + size_t(y) * dx + size_t(x);
            if (pass == 0) {
              ++offsets_[c + 1];
            } else {
              refs_[offsets_[c]++] = uint32_t(f);
            }
          }
        }
      }
    }
    if (pass == 0) {
      for (size_t c = 0; c < cells; ++c) offsets_[c + 1] += offsets_[c];
      refs_.resize(offsets_[cells]);
    } else {
      // The fill advanced each offset to the start of the next cell: shift back.
      for (size_t c = cells; c > 0; --c) offsets_[c] = offsets_[c - 1];
      offsets_[0] = 0;
    }
  }
}

float TriangleGrid::tri_distance_sq(uint32_t t, const float p[3]) const {
  const Tri& tri = tris_[t];
  return distance_sq_with_normal(p, tri.a, tri.ab, tri.ac, tri.n);
}

void TriangleGrid::test_cell(uint32_t cell, const float p[3], float* best, float* best_dist,
                             uint32_t* best_tri) {
  for (uint32_t i = offsets_[cell], end = offsets_[cell + 1]; i < end; ++i) {
    const uint32_t t = refs_[i];
    const Tri& tri = tris_[t];
    const float pc[3] = {p[0] - tri.c[0], p[1] - tri.c[1], p[2] - tri.c[2]};
    const float reach = *best_dist + tri.r;
    if (dot3(pc, pc) > reach * reach) continue;  // its bounding sphere is out of reach
    const float h =
        (p[0] - tri.a[0]) * tri.n[0] + (p[1] - tri.a[1]) * tri.n[1] + (p[2] - tri.a[2]) * tri.n[2];
    if (h * h >= *best) continue;  // even its plane is farther than the best
    ++tests_;
    const float d = tri_distance_sq(t, p);
    if (d < *best) {
      *best = d;
      *best_dist = std::sqrt(d);
      *best_tri = t;
    }
  }
}

float TriangleGrid::nearest_sq(const float p[3], uint32_t* hint) {
  float best = std::numeric_limits<float>::infinity();
  if (tris_.empty()) return best;
  uint32_t best_tri = *hint;
  if (best_tri < tris_.size()) {
    best = tri_distance_sq(best_tri, p);
    ++tests_;
  } else {
    best_tri = kNoHint;
  }

  float best_dist = std::sqrt(best);

  // The point's cell (possibly outside the grid) and its distance to that cell's faces.
  int ci[3];
  float face_gap = std::numeric_limits<float>::max();
  int k_first = 0, k_last = 0;
  for (int k = 0; k < 3; ++k) {
    const float u = (p[k] - origin_[k]) * inv_cell_;
    const float fl = std::floor(u);
    ci[k] = int(std::clamp(fl, float(-kCoordClamp), float(dims_[k] + kCoordClamp)));
    const float in_cell = u - float(ci[k]);  // in [0, 1) unless clamped
    face_gap = std::min(face_gap, std::max(0.0f, std::min(in_cell, 1.0f - in_cell)) * cell_);
    const int below = -ci[k], above = ci[k] - (dims_[k] - 1);
    k_first = std::max(k_first, std::max(below, above));
    k_last = std::max(k_last, std::max(ci[k], dims_[k] - 1 - ci[k]));
  }

  const size_t dx = size_t(dims_[0]), dxy = size_t(dims_[0]) * size_t(dims_[1]);
  // Squared distance from p to the slab of cell i along axis k (0 inside it).
  auto axis_gap_sq = [&](int k, int i) {
    const float lo = origin_[k] + float(i) * cell_;
    const float g = std::max({0.0f, lo - p[k], p[k] - (lo + cell_)});
    return g * g;
  };

  // Shells of cells at Chebyshev distance k from the point's cell, nearest first.
  for (int k = std::max(0, k_first); k <= k_last; ++k) {
    if (k > 0) {
      const float gap = float(k - 1) * cell_ + face_gap;
      if (gap * gap >= best) break;
    }
    int lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::max(ci[a] - k, 0);
      hi[a] = std::min(ci[a] + k, dims_[a] - 1);
      for (int i = lo[a]; i <= hi[a]; ++i) gap_sq_[a][size_t(i)] = axis_gap_sq(a, i);
    }
    const float* gx = gap_sq_[0].data();
    // Visits cell (x, y, z) unless its box is already farther than the best triangle.
    auto visit = [&](int x, float gyz, size_t row) {
      if (gyz + gx[x] < best) test_cell(uint32_t(row + size_t(x)), p, &best, &best_dist, &best_tri);
    };
    for (int z = lo[2]; z <= hi[2]; ++z) {
      const float gz = gap_sq_[2][size_t(z)];
      if (gz >= best) continue;  // the whole slab is out of reach
      const bool z_face = z == ci[2] - k || z == ci[2] + k;
      for (int y = lo[1]; y <= hi[1]; ++y) {
        const float gyz = gz + gap_sq_[1][size_t(y)];
        if (gyz >= best) continue;
        const size_t row = size_t(z) * dxy + size_t(y) * dx;
        if (z_face || y == ci[1] - k || y == ci[1] + k) {
          for (int x = lo[0]; x <= hi[0]; ++x) visit(x, gyz, row);
        } else {
          // Inside the shell's x-extent only its two x faces belong to the shell.
          if (ci[0] - k >= 0) visit(ci[0] - k, gyz, row);
          if (k > 0 && ci[0] + k < dims_[0]) visit(ci[0] + k, gyz, row);
        }
      }
    }
  }
  *hint = best_tri;
  return best;
}

}  // namespace pm
