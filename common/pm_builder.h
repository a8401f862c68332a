// Builds a progressive mesh by quadric-error edge collapse (Garland & Heckbert 1997), recorded
// fine to coarse and reversed into vertex splits (Hoppe 1996).
#pragma once

#include <cstdint>
#include <functional>

#include "common/mesh.h"
#include "common/pm.h"
#include "common/quantize.h"
#include "common/status.h"

namespace pm {

enum class QuadricMetric {
  kArea,         // sum of plane quadrics, each weighted by its triangle's area
  kAreaAverage,  // Chen & Hu: area-weighted average, Q_v = sum(a_i Q_i) / sum(a_i)
};

enum class CollapseMode {
  kFull,      // the merged vertex moves to the optimal (quadric-minimising) grid point
  kHalfEdge,  // the merged vertex stays at one endpoint (cheaper to encode)
  // The merged vertex at the best of the 17 grid points round(a + j (b - a) / 16), j = 0..16,
  // on the edge: the coded encoding then needs j (about 3 bits) instead of a free point's
  // offset from the edge (about 18 bits a split on bunny, docs/codec-notes.md).
  kSegment,
};

// The grid point of kSegment placement j (0..16) on the edge from a to b, per coordinate:
// floor((16 a + j (b - a) + 8) / 16). The same point from b with 16 - j. PROTOCOL.md 5.5
// inverts it.
inline int32_t segment_point(int32_t a, int32_t b, int j) {
  return int32_t((16 * int64_t(a) + j * (int64_t(b) - a) + 8) >> 4);
}
inline constexpr int kSegmentSteps = 16;

struct BuildOptions {
  QuadricMetric metric = QuadricMetric::kArea;
  CollapseMode mode = CollapseMode::kFull;
  uint32_t base_faces = 0;         // stop when the mesh has at most this many faces (0: coarsest)
  double boundary_weight = 100.0;  // weight of the perpendicular planes along open borders
  // Full mode: among the quadric-optimal points, take the one that keeps the enclosed volume
  // (Lindstrom & Turk's volume constraint on top of the quadric).
  bool preserve_volume = true;
  // Weight of a memoryless term (Lindstrom & Turk 1999): the plane quadric of the faces around
  // the edge as they are now, each weighted by its area squared over the star's area. It
  // lowers the RMS error of coarse LODs; 0 turns it off. See bench/RESULTS.md.
  double memoryless_weight = 10.0;
  // Full mode: snap the optimum to the best of its 8 surrounding grid points by quadric error
  // rather than to the nearest one.
  bool snap_search = true;
  // Collapse in rounds of independent edges (no endpoint of one next to an endpoint of another
  // in the round), as Pajarola & Rossignac's compressed progressive meshes do: the splits of a
  // round commute, so a coder can send them in vertex order and code vs as a marking (about 4
  // bits instead of log2 V). Each round takes the cheapest such collapses, up to
  // round_fraction of the vertices, and ends early once the cheapest edge left costs more than
  // round_cost_ratio times the cheapest edge it had to put aside (so a round never trades a
  // cheap collapse for an expensive one). False: the strict greedy order.
  bool independent_rounds = true;
  double round_fraction = 0.125;
  double round_cost_ratio = 2.0;
  // Called now and then with the fraction of work done, for progress bars.
  std::function<void(double)> progress;
};

// The quality options above, off: plain area-weighted QEM, for speed (see bench/RESULTS.md).
inline BuildOptions fast_build_options() {
  BuildOptions o;
  o.preserve_volume = false;
  o.memoryless_weight = 0;
  o.snap_search = false;
  return o;
}

struct BuildStats {
  uint32_t collapses = 0;
  uint32_t rejected_link = 0;      // collapses refused by the link (manifold) condition
  uint32_t rejected_geometry = 0;  // refused by the foldover / degenerate-triangle checks
};

// Simplifies `mesh` (an oriented manifold on the grid of `quantizer`, see mesh_clean.h) as far
// as it can go, or down to options.base_faces, and returns the progressive mesh in PM order.
// Reconstructing every vertex split gives back `mesh` exactly, up to vertex and face order.
Result<ProgressiveMesh> build_progressive_mesh(const QuantizedMesh& mesh, const Quantizer& quantizer,
                                               const BuildOptions& options,
                                               BuildStats* stats = nullptr);

}  // namespace pm
