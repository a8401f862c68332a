// Metro-style distance between two triangle meshes (Cignoni, Rocchini & Scopigno, "Metro:
// measuring error on simplified surfaces", Computer Graphics Forum 1998).
//
// Each direction samples points uniformly by area on one surface and takes each point's exact
// distance to the other surface (TriangleGrid). Sampling is stratified along the cumulative
// area: sample k falls at area fraction (k + U_k) / N with U_k uniform, which picks a triangle
// and a position within its share; that position walks down a 4-way midpoint subdivision of
// the triangle (equal-area children) to a sub-triangle about one sample in size, and the
// sample is a uniform barycentric point of it. Every sample is area-uniform, samples come out
// in surface order (so the nearest-triangle hint of the previous sample usually holds) and no
// region is missed by chance. The seed is fixed, so runs repeat exactly.
//
// Symmetric values (what the benchmark reports), both divided by the reference's
// bounding-box diagonal:
//   Hausdorff = max of the two one-sided maxima,
//   RMS       = max of the two one-sided RMS (as Metro reports the worse direction).
// A sampled Hausdorff distance is a lower bound of the true one.
#pragma once

#include <cstdint>

#include "bench/triangle_grid.h"
#include "common/mesh.h"

namespace pm {

struct OneSidedDistance {
  uint64_t samples = 0;
  double mean = 0;  // model units
  double rms = 0;
  double max = 0;
};

struct MetroResult {
  OneSidedDistance reference_to_mesh;  // samples on the reference, distances to the mesh
  OneSidedDistance mesh_to_reference;  // samples on the mesh, distances to the reference
  double diagonal = 0;                 // of the reference's bounding box

  double rms() const;        // symmetric, relative to the diagonal (see above)
  double hausdorff() const;  // symmetric, relative to the diagonal
};

// Distances from one reference mesh (typically the original) to many meshes: the reference's
// spatial index is built once, and the reference samples repeat identically for every mesh.
class MetroReference {
 public:
  // `reference` must outlive this object. samples_per_direction == 0 means 10 per face of
  // the denser of the two meshes.
  MetroReference(const Mesh& reference, uint64_t samples_per_direction, uint64_t seed);

  // Samples both directions. An empty `mesh` gives infinite distances from the reference.
  MetroResult compare(const Mesh& mesh);

  double diagonal() const { return diagonal_; }

 private:
  const Mesh& reference_;
  TriangleGrid grid_;
  uint64_t samples_;
  uint64_t seed_;
  double diagonal_ = 0;
};

// Samples `count` points on `from` (as above) and measures their distance to `to`.
OneSidedDistance one_sided_distance(const Mesh& from, uint64_t count, uint64_t seed,
                                    TriangleGrid& to);

// Bounding-box diagonal of the vertices that faces use.
double bounding_diagonal(const Mesh& mesh);

}  // namespace pm
