// Builds a progressive mesh by quadric-error edge collapse (Garland & Heckbert 1997), recorded
// fine to coarse and reversed into vertex splits (Hoppe 1996).
#pragma once

#include <algorithm>
#include <array>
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

// The placement lattice of VSPL encoding 2 (proto/vsplit_coding.h, PROTOCOL.md 3.6), shared by
// the coder and the builder's lattice_placement. A split's coarse position vs(before) is coded
// as j, the segment point of (vs after, vt) nearest to it, plus an offset in whole steps of
// offset_step(vt - vs after, shift) and a remainder. The encoder codes a batch with the first
// shift of kOffsetStepShift .. kMaxLatticeShift whose lattice holds 9 in 10 of its offsets
// (those then have no remainders), else with shift 0.
// The step: max(1, |d|_1 >> shift) (shift 0: step 1, the offset as it is).
inline constexpr int kOffsetStepShift = 4;
inline constexpr int kMaxLatticeShift = kOffsetStepShift + 2;  // finer lattices the coder detects
inline int64_t offset_step(const std::array<int64_t, 3>& d, int shift) {
  if (shift == 0) return 1;
  const int64_t l1 = (d[0] < 0 ? -d[0] : d[0]) + (d[1] < 0 ? -d[1] : d[1]) + (d[2] < 0 ? -d[2] : d[2]);
  return std::max<int64_t>(1, l1 >> shift);
}
// The j the coder sends for coarse position p of the split of edge a (vs after) -> b (vt): the
// segment point nearest to p in L1, the smallest j on ties. (The orientation matters only on
// ties: the lattice itself is the same from either end.)
inline uint32_t nearest_segment_index(const int32_t* p, const int32_t* a, const int32_t* b) {
  int64_t best = INT64_MAX;
  uint32_t best_j = 0;
  for (int j = 0; j <= kSegmentSteps; ++j) {
    int64_t dist = 0;
    for (int k = 0; k < 3; ++k) {
      const int64_t e = int64_t(p[k]) - segment_point(a[k], b[k], j);
      dist += e < 0 ? -e : e;
    }
    if (dist < best) {
      best = dist;
      best_j = uint32_t(j);
    }
  }
  return best_j;
}
// Whether the coder codes coarse position p of the split of a -> b with no remainder at
// `shift`: p less its nearest segment point is a whole number of steps on each axis.
inline bool on_placement_lattice(const int32_t* p, const int32_t* a, const int32_t* b,
                                 int shift = kOffsetStepShift) {
  const std::array<int64_t, 3> d{int64_t(b[0]) - a[0], int64_t(b[1]) - a[1], int64_t(b[2]) - a[2]};
  const int64_t step = offset_step(d, shift);
  if (step == 1) return true;
  const int j = int(nearest_segment_index(p, a, b));
  for (int k = 0; k < 3; ++k) {
    if ((int64_t(p[k]) - segment_point(a[k], b[k], j)) % step != 0) return false;
  }
  return true;
}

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
  // lowers the RMS error of the LODs; 0 turns it off. 50 rather than 10 since 2026-12-16: 2-6 %
  // lower RMS on bunny and knot-1m, knot-1m's Hausdorff at 1 % of the faces from 1.20x to 1.04x
  // the best peer, streams 0.4-2.7 % larger (bench/RESULTS.md, "Options").
  double memoryless_weight = 50.0;
  // Full mode: snap the optimum to the best of its 8 surrounding grid points by quadric error
  // rather than to the nearest one.
  bool snap_search = true;
  // Full mode: place the merged vertex on the lattice VSPL encoding 2 codes without remainders
  // (a segment point of the edge plus whole steps of offset_step(edge, lattice_shift) per
  // axis, the coded j being the nearest segment point): of the segment points next to the
  // optimum's projection on the edge, the 2x2x2 lattice points around the optimum, the
  // cheapest by quadric error. Edges short enough that the step is 1 keep the grid search (the
  // lattice is then the grid). The placement then codes in well under half the bits (bunny
  // 20 -> 8.5 a split), at a fidelity cost: RMS +10-14 % on bunny, up to 2x on fandisk at 4 %
  // of the vertices (bench/RESULTS.md), so it is off by default.
  bool lattice_placement = false;
  // The lattice's step is |edge|_1 >> lattice_shift: kOffsetStepShift (about 1/10 of the edge
  // per axis) up to kMaxLatticeShift (finer: more accurate, larger), which the coder detects.
  int lattice_shift = kOffsetStepShift;
  // >= 0: the free point (as snap_search picks it) instead when the best lattice point costs
  // more than (1 + lattice_tolerance) times as much. The coder keeps its lattice for a batch while at
  // least 9 in 10 of its placements lie on it. Negative: always the lattice.
  double lattice_tolerance = -1;
  // Collapse in rounds of independent edges (no endpoint of one next to an endpoint of another
  // in the round), as Pajarola & Rossignac's compressed progressive meshes do: the splits of a
  // round commute, so a coder can send them in vertex order and code vs as a marking (about 4
  // bits instead of log2 V). Each round takes the cheapest such collapses, up to
  // round_fraction of the vertices, and ends early once the cheapest edge left costs more than
  // round_cost_ratio times the cheapest edge it had to put aside (so a round never trades a
  // cheap collapse for an expensive one), edges at one of the round's own vs excepted: their
  // costs are those its collapses made. False: the strict greedy order.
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

// What the builder did, and the counts that explain a base mesh larger than asked for.
// Rejections count each time an edge came to the top of the heap and was refused as planned
// (an edge can be refused many times); the retry at an endpoint is not counted.
struct BuildStats {
  uint32_t collapses = 0;
  uint32_t rejected_link = 0;      // refused by the link (manifold) condition: the sum of
                                   // rejected_border + rejected_common + rejected_wing +
                                   // rejected_valence
  uint32_t rejected_geometry = 0;  // refused by the geometry checks: rejected_degenerate +
                                   // rejected_foldover + rejected_needle
  // The link condition, by cause.
  uint32_t rejected_border = 0;   // interior edge between two border vertices (would pinch)
  uint32_t rejected_common = 0;   // the ends have a common neighbour other than the wings
  uint32_t rejected_wing = 0;     // a wing would be left with too few faces: the component is
                                  // a tetrahedron (closed) or a lone triangle (open) around it
  uint32_t rejected_valence = 0;  // an end has more than 1024 faces (waits for a later sweep)
  // The geometry checks, by cause.
  uint32_t rejected_degenerate = 0;  // a new triangle would have zero area on the grid
  uint32_t rejected_foldover = 0;    // a triangle would flip
  uint32_t rejected_needle = 0;      // a new triangle would be a needle, thinner than before
  // The input (the mesh given to the builder), counted once before the collapses.
  uint32_t zero_area_faces = 0;  // faces of zero area on the grid (slivers the cleaning kept)
  // Connected components, counted after the collapses. Collapses neither join, split nor
  // remove components, so they are also the input's.
  uint32_t components = 0;
  uint32_t closed_components = 0;        // with no border
  uint32_t closed_at_minimum = 0;        // closed and down to 4 faces (a tetrahedron)
  uint32_t open_at_minimum = 0;          // open and down to one triangle
  uint32_t unsimplified_components = 0;  // not one collapse happened in them
  uint32_t unsimplified_faces = 0;       // the faces of those
  // Components, not at their minimum, whose input spans at most kSmallComponentSteps grid
  // steps on every axis (the grid leaves few places to move a vertex to), and their faces in
  // the base mesh.
  uint32_t small_components = 0;
  uint32_t small_component_faces = 0;
};

// Grid steps (per axis) up to which a component counts as small (BuildStats::small_components).
inline constexpr int32_t kSmallComponentSteps = 16;

// Simplifies `mesh` (an oriented manifold on the grid of `quantizer`, see mesh_clean.h) as far
// as it can go, or down to options.base_faces, and returns the progressive mesh in PM order.
// Reconstructing every vertex split gives back `mesh` exactly, up to vertex and face order.
Result<ProgressiveMesh> build_progressive_mesh(const QuantizedMesh& mesh, const Quantizer& quantizer,
                                               const BuildOptions& options,
                                               BuildStats* stats = nullptr);

}  // namespace pm
