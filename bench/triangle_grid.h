// Nearest-triangle queries over a fixed triangle mesh, for the Metro error (metro.h).
//
// A uniform grid of cubic cells over the mesh's bounding box; each cell lists (CSR) the
// triangles whose bounding box overlaps it. A query tests a hint triangle first (the previous
// answer: samples arrive in surface order, so it is usually close), then searches shells of
// cells around the point, nearest first, until no unvisited cell can hold anything closer.
// Within a cell, a bounding-sphere and a plane test reject most triangles before the exact
// test. Triangles are stored in Morton order of their cells, for cache locality.
// The answer is exact: point-triangle distance, not a distance to sample points.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace pm {

class TriangleGrid {
 public:
  // Copies the triangles (3 floats per vertex, 3 indices per triangle; every index must be
  // < vertex_count). Degenerate triangles are fine. An empty mesh gives a grid whose queries
  // return infinity.
  void build(const float* positions, size_t vertex_count, const uint32_t* indices,
             size_t face_count);

  // Squared distance from p to the nearest triangle. *hint: in, a triangle to try first
  // (kNoHint or out of range: none); out, the nearest triangle found, as an id of the grid's
  // own (it stores triangles in its own order). Not thread-safe: it keeps scratch in
  // members (use one grid per thread).
  float nearest_sq(const float p[3], uint32_t* hint);

  size_t triangle_count() const { return tris_.size(); }
  size_t cell_count() const { return offsets_.empty() ? 0 : offsets_.size() - 1; }
  size_t reference_count() const { return refs_.size(); }
  float cell_size() const { return cell_; }
  // Triangles that passed the sphere and plane rejections and got the exact test, so far.
  uint64_t triangle_tests() const { return tests_; }

  static constexpr uint32_t kNoHint = UINT32_MAX;

 private:
  struct Tri {
    float a[3], ab[3], ac[3];  // corner a and the two edges from it
    float n[3];                // unit normal (zero for a degenerate triangle)
    float c[3], r;             // bounding sphere, for a cheap rejection before the exact test
  };
  float tri_distance_sq(uint32_t t, const float p[3]) const;
  void test_cell(uint32_t cell, const float p[3], float* best, float* best_dist,
                 uint32_t* best_tri);

  std::vector<Tri> tris_;
  float origin_[3] = {0, 0, 0};
  float cell_ = 1;  // cell edge length
  float inv_cell_ = 1;
  int dims_[3] = {0, 0, 0};
  std::vector<uint32_t> offsets_;  // cell c lists refs_[offsets_[c] .. offsets_[c + 1])
  std::vector<uint32_t> refs_;     // triangle indices
  std::vector<float> gap_sq_[3];   // per axis: squared distance from the query to each slab
  uint64_t tests_ = 0;
};

// Squared distance from p to triangle (a, a + ab, a + ac), exact up to float rounding.
// Handles degenerate triangles (zero-length edges, collinear corners).
float point_triangle_distance_sq(const float p[3], const float a[3], const float ab[3],
                                 const float ac[3]);

}  // namespace pm
