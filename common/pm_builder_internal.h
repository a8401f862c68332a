// Internal to the PM builder (build_progressive_mesh, pm_builder.h): the Builder's state and
// the small helpers every part uses. Its members are defined by job, one file each:
//   pm_builder.cpp            setup (quadrics, star sums) and the vsplits from the records
//   pm_builder_placement.cpp  each edge's cheapest collapse: candidate targets and their cost
//   pm_builder_legality.cpp   whether a collapse may go ahead: link condition, foldover, needle
//   pm_builder_loop.cpp       the heap-driven collapse loop, in independent rounds
//   pm_builder_collapse.cpp   one collapse: its record, the mesh update, re-costing its ring
// Members declared inline here have one caller and are defined in its file, so that they are
// inlined into it as when the builder was one file (GCC inlines a function that is called
// once only if no other file can call it; plain inline did not do for the two large ones,
// hence always_inline).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "common/corner_table.h"
#include "common/edge_heap.h"
#include "common/huge_pages.h"
#include "common/mesh.h"
#include "common/pm_builder.h"
#include "common/quadric.h"
#include "common/star_sum.h"

namespace pm::pm_builder {

// A cost or an error stored as a float: saturated at FLT_MAX, never inf (huge coordinates can
// make the double larger than a float holds, and a .pm error must be finite). NaN -> FLT_MAX.
inline float finite_float(double x) {
  return x < double(std::numeric_limits<float>::max()) ? float(x)
                                                        : std::numeric_limits<float>::max();
}

struct Collapse {
  uint32_t vs, vt, vl, vr;
  Int3 vs_position, vt_position;  // before the collapse
  float cost, error_model;
};

// Per vertex, what costing an edge reads of each end: its grid position and its accumulated
// quadric, on one 128-byte-aligned pair of cache lines (the pair the L2 fetches together).
// Kept apart, the 12-byte position and the 88-byte quadric took three lines or four.
struct alignas(128) VertexData {
  int32_t p[3];
  Quadric q;
};

// What geometry_ok found: the first face of a fan that the move would spoil, and how.
enum class GeometryCheck : uint8_t { kOk, kDegenerate, kFoldover, kNeedle };

struct Candidate {
  Int3 target{};
  bool keep_a = true;  // the surviving vertex: a = vertex(next(c)) or b = vertex(prev(c))
  double cost = 0;
  double weight = 0;
  // The rounding of cost's evaluation: the quadric sums terms far larger than the error it
  // measures (the star terms' constants are about area^2 |p|^2), so on a plane the cost is
  // rounding, which the clamp at 0 in evaluate() hides only when it comes out negative. The
  // heap orders by cost as it is (any order of such ties is as good), but the error recorded
  // for the split is 0 when cost <= rounding, so that flat regions report no error whatever
  // the weights.
  double rounding = 0;
};

class Builder {
 public:
  Builder(const QuantizedMesh& mesh, const Quantizer& q, const BuildOptions& opt)
      : opt_(opt),
        quantizer_(q),
        nv_(mesh.vertex_count()),
        nf_(mesh.face_count()),
        heap_(3 * mesh.face_count()) {
    center_ = double(int64_t(1) << (q.bits - 1));
    // Transparent huge pages (common/huge_pages.h) for every array the collapses read at
    // random: with 4 KiB pages nearly each access of a big mesh also misses the TLB.
    reserve_huge(vert_, nv_);
    vert_.resize(nv_);  // zero quadrics
    for (uint32_t v = 0; v < nv_; ++v) {
      for (int k = 0; k < 3; ++k) vert_[v].p[k] = mesh.positions[3 * size_t(v) + k];
    }
    reserve_huge(corners_, mesh.indices.size());
    corners_.assign(mesh.indices.begin(), mesh.indices.end());
    reserve_huge(forced_, 3 * size_t(nf_));
    forced_.assign(3 * size_t(nf_), kFree);
    reserve_huge(stamp_, nv_);
    stamp_.assign(nv_, 0);
  }

  Status init();
  void run(BuildStats* stats);
  ProgressiveMesh finish() const;
  // Fills the input and component counts of `stats` (zero_area_faces onwards) after run(),
  // from the mesh left and the input `mesh` the builder was made from. Uses stamp_ as scratch.
  void count_components(const QuantizedMesh& mesh, BuildStats* stats);

 private:
  Vec3 point(const int32_t* p) const { return {p[0] - center_, p[1] - center_, p[2] - center_}; }
  Vec3 point(uint32_t v) const { return point(vert_[v].p); }
  // Fetches the position and quadric of v.
  [[gnu::always_inline]] void prefetch_vertex(uint32_t v) const {
    const char* d = reinterpret_cast<const char*>(&vert_[v]);
    __builtin_prefetch(d);
    __builtin_prefetch(d + 64);
  }
  Vec3 point(const Int3& p) const { return point(p.data()); }
  uint32_t canonical(uint32_t c) const {
    const uint32_t o = opposite_[c];
    return (o == kInvalidIndex || c < o) ? c : o;
  }
  Int3 snap(const Vec3& x) const {
    Int3 g;
    for (int k = 0; k < 3; ++k) {
      // Clamped first, so truncating x + 0.5 rounds to nearest without a libm call.
      g[k] = int32_t(std::clamp(x[k] + center_, 0.0, double(quantizer_.max_value())) + 0.5);
    }
    return g;
  }

  // --- Placement and costing (pm_builder_placement.cpp) ---
  // The cheapest collapse of the edge opposite corner c, between a = vertex(next(c)) and
  // b = vertex(prev(c)).
  // with_rounding: also Candidate::rounding (for the plan of a collapse; the heap needs none).
  Candidate best_candidate(uint32_t c, bool with_rounding = false) const;
  Candidate place(uint32_t c, uint32_t a, uint32_t b, const Quadric& q, const Vec3& g,
                  double h) const;
  double rounding_floor(const Quadric& q, const Vec3& x) const;
  Candidate grid_search(const Quadric& q, const Vec3& x, Candidate best) const;
  void lattice_search(const Quadric& q, const Int3& pa, const Int3& pb, const Vec3& x,
                      int64_t step, Candidate* best) const;
  double cost_of(const Quadric& q, const Int3& target) const;
  // The cost of a collapse whose quadric error q.evaluate(...) is e.
  double cost_from_error(const Quadric& q, double e) const {
    if (opt_.metric == QuadricMetric::kAreaAverage) return q.weight > 0 ? e / q.weight : e;
    return e;
  }
  // Whether the placement looks at the faces around an edge as they are now (star_terms).
  bool uses_stars() const {
    return opt_.mode != CollapseMode::kHalfEdge &&
           (opt_.preserve_volume || opt_.memoryless_weight > 0);
  }
  inline void star_terms(uint32_t c, uint32_t a, uint32_t b, Quadric* memoryless, Vec3* g,
                         double* h) const;
  StarSum face_term_of(uint32_t f) const {
    const uint32_t* v = &corners_[3 * f];
    return face_term(point(v[0]), point(v[1]), point(v[2]));
  }
  inline void keep_volume(const Quadric::Inverse& inverse, const Vec3& g, double h,
                          Vec3* x) const;

  // --- Legality (pm_builder_legality.cpp) ---
  // fans_ready: fan_a_ / fan_b_ already hold the fans of the surviving and the removed vertex.
  bool is_legal(uint32_t c, bool keep_a, const Int3& target, BuildStats* stats,
                bool fans_ready = false);
  GeometryCheck geometry_ok(const std::vector<uint32_t>& fan, uint32_t moving, uint32_t other,
                            const Int3& target) const;
  // True if wing vertex w would be left degenerate by losing one face: it has one face only on
  // a border, or three faces around it inside (edge link condition: the tetrahedron case).
  bool wing_too_small(uint32_t w) const {
    const uint32_t c0 = vertex_corner_[w];
    uint32_t c = c0, count = 0;
    do {
      ++count;
      c = turn_next(opposite_.data(), c);
    } while (c != kInvalidIndex && c != c0 && count < 4);
    if (c == c0) return count <= 3;
    if (c != kInvalidIndex) return false;  // four or more faces
    return count == 1 && turn_prev(opposite_.data(), c0) == kInvalidIndex;
  }

  // --- The collapse loop (pm_builder_loop.cpp) ---
  void recost(uint32_t c) {
    forced_[c] = kFree;
    heap_.update(c, float(best_candidate(c).cost));
  }
  void recost_all();
  void end_round();
  // Puts the fan of vertices[i] in fans[i], for i < n, as fan_of would. The walks take turns a
  // step at a time, so their cache misses overlap rather than wait for one another.
  // A walk stops once its fan has more than `limit` corners.
  inline void gather_fans(const uint32_t* vertices, uint32_t n,
                          std::vector<std::vector<uint32_t>>& fans, size_t limit = SIZE_MAX);

  // --- One collapse (pm_builder_collapse.cpp) ---
  void collapse(uint32_t c, bool keep_a, const Int3& target, double cost);
  // Brings the star sums up to date for collapsing vt into vs at target (fans of vs and vt in
  // fan_a_ / fan_b_, faces fl / fr about to go), before the mesh changes.
  [[gnu::always_inline]] inline void update_stars(uint32_t vs, uint32_t vt, uint32_t fl,
                                                 uint32_t fr, const Int3& target);
  [[gnu::always_inline]] inline void recost_around(uint32_t v);

  // Replaces `out` with the corners around v, in no particular order. Returns true if the fan
  // is closed; for an open fan, *start (if given) is its first corner in turn_next order.
  bool fan_of(uint32_t v, std::vector<uint32_t>& out, uint32_t* start = nullptr) const {
    out.clear();
    const uint32_t c0 = vertex_corner_[v];
    uint32_t c = c0;
    do {
      out.push_back(c);
      c = turn_next(opposite_.data(), c);
    } while (c != kInvalidIndex && c != c0);
    if (c == c0) return true;
    uint32_t first = c0;
    for (c = turn_prev(opposite_.data(), c0); c != kInvalidIndex; c = turn_prev(opposite_.data(), c)) {
      out.push_back(c);
      first = c;
    }
    if (start) *start = first;
    return false;
  }

  const BuildOptions& opt_;
  Quantizer quantizer_;
  uint32_t nv_, nf_;
  double center_ = 0;
  std::vector<VertexData> vert_;
  std::vector<uint32_t> corners_, opposite_, vertex_corner_;
  // Per vertex, the sum of face_term over its star (only when uses_stars()).
  std::vector<StarSum> star_;
  EdgeHeap heap_;
  // Per corner: whether its edge's plan is pinned to an endpoint after the free plan failed.
  // Cleared whenever the edge is re-costed, since its neighbourhood has changed.
  enum : uint8_t { kFree = 0, kKeepA = 1, kKeepB = 2 };
  std::vector<uint8_t> forced_;
  std::vector<Collapse> collapses_;
  std::vector<uint32_t> stamp_;
  uint32_t stamp_id_ = 0;
  // Independent rounds: the round that last locked each vertex (a collapsed vertex and its
  // neighbours), the edges popped while locked (re-costed when the round ends), and counts.
  std::vector<uint32_t> locked_;
  std::vector<uint32_t> vs_round_;  // the round in which each vertex was last a vs
  uint32_t round_ = 1;
  uint32_t round_collapses_ = 0;
  std::vector<uint32_t> deferred_;
  float deferred_cost_ = INFINITY;  // cheapest edge put aside in this round
  uint32_t live_faces_ = 0;
  uint32_t zero_area_faces_ = 0;  // of the input, counted by init()
  // Scratch fans, reused so the collapse loop does not allocate.
  std::vector<uint32_t> fan_a_, fan_b_;
  // recost_around: the edges around the centre and their far ends; run: the fans of an edge's
  // two ends, walked side by side.
  std::vector<uint32_t> ring_edges_, ring_;
  std::vector<float> ring_costs_;
  std::vector<std::vector<uint32_t>> ring_fans_;
  struct Walk {
    uint32_t fan, first, at;
    bool backward;
  };
  std::vector<Walk> walks_;
};

}  // namespace pm::pm_builder
