// The coded vertex-split encodings (VSPL encodings 1-3, proto/PROTOCOL.md section 3.6): the
// parts the encoder (vsplit_encoder.cpp) and the decoder (vsplit_decoder.cpp) share, i.e. the
// context model, the canonical fan of a vertex, the position prediction and encoding 2's local
// frame. Both sides run the same code over the same current mesh (a LodMesh), which is what
// keeps them in step.
//
// A split is coded relative to the mesh it applies to: vs as a gap (encoding 2: flags in
// face-count contexts) in a round of independent splits (vertices in increasing order,
// skipping the neighbours of the round's earlier vs), vl and vr as positions in vs's fan, the
// positions as residuals from a prediction made from vs's position and the two rings the split
// will give vs and vt.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include "common/lod_mesh.h"
#include "common/mesh.h"
#include "common/pm_builder.h"
#include "proto/range_coder.h"

namespace pm {

// Bytes of the coded payload before the range-coder bytes (after the 28-byte VSPL prefix):
// encoding 1, then encoding 2 (which adds offset_shift).
inline constexpr size_t kCodedHeaderSize = 4;
inline constexpr size_t kFrameCodedHeaderSize = 5;
// A gap may reach at most this many vertex indices past the previous vs of its round; the
// encoder starts a new round instead. Bounds the decoder's work per record.
inline constexpr uint32_t kMaxGapScan = 1024;
// Fans with more neighbours get a zero prediction (keeps the integer arithmetic in 64 bits).
inline constexpr uint32_t kMaxPredictedFan = 4096;
// Scale contexts of the position residuals: bit length of the largest predicted component.
inline constexpr int kScaleContexts = 18;
// Encoding 2 codes each vs after the first of a round as flags over the unmarked vertices,
// in the context of the vertex's face count (clamped): high-valence vertices split more often.
inline constexpr uint32_t kFaceCountContexts = 16;

// Every adaptive context of one batch (all start at probability 1/2 for each batch).
struct VsplitContexts {
  UIntModel round_size;
  UIntModel vs_first;
  UIntModel vs_gap;                           // encoding 1
  BitModel vs_flag[kFaceCountContexts];       // encoding 2: "this unmarked vertex is the next vs"
  BitModel wings_both;      // open fan: both wings present?
  BitModel wing_l_present;  // open fan, one wing: is it vl?
  IndexTreeModel vl_index;
  IndexTreeModel vr_offset;
  IndexTreeModel wing_gap;    // encoding 4, closed fan: ir - il - 1
  IndexTreeModel wing_start;  // encoding 4, closed fan: il's rank (wing_start_order)
  SIntModel edge[kScaleContexts][3];      // D = vt - vs(after), per scale and axis
  IndexTreeModel placement;               // j of the nearest segment point to vs(before)
  SIntModel offset[kScaleContexts][3];    // vs(before) - that segment point (encoding 2: / step)
  SIntModel offset_rest[kScaleContexts][3];  // encoding 2: the offset's remainder modulo step
  SIntModel place_residual[kScaleContexts][3];  // encoding 3: vs(after) - its prediction
  SIntModel error_delta;
  SIntModel error_model_delta;
};

// Face counts per vertex (how many faces have v as a corner), kept for encoding 2's vs
// contexts. count_faces starts them from a mesh's index array; update_face_counts follows a
// split that `mesh` has just applied (LodMesh::refine succeeded, so last_fan() is the fan of
// vs before it, whose moved corners now hold vt).
void count_faces(const std::vector<uint32_t>& indices, uint32_t vertex_count,
                 std::vector<uint32_t>& counts);
void update_face_counts(const LodMesh& mesh, const VertexSplit& s, std::vector<uint32_t>& counts);
inline uint32_t face_count_context(uint32_t faces) {
  return faces < kFaceCountContexts ? faces : kFaceCountContexts - 1;
}

// The neighbours of v in canonical fan order (PROTOCOL.md 3.6.4): around an open fan from its
// start (n + 1 neighbours for n faces), around a closed fan from the smallest vertex index (n
// neighbours). `corners` is scratch. Returns true if the fan is closed.
bool canonical_fan(const LodMesh& mesh, uint32_t v, std::vector<uint32_t>& corners,
                   std::vector<uint32_t>& neighbours);

// Placement: vs's position before the split is segment_point(vs(after), vt, j) (common/
// pm_builder.h) plus an offset, j in [0, 16]; zero offsets for kSegment PMs, small ones (the
// quadric optimum's distance from the edge) for kFull.
inline constexpr uint32_t kPlacementSymbols = kSegmentSteps + 1;

// The vs(after) coordinate that segment placement j of edge vector d puts at p: the one
// integer a with segment_point(a, a + d, j) == p, i.e. floor((16 p - j d + 7) / 16).
inline int64_t segment_start(int64_t p, int64_t d, int j) { return (16 * p - j * d + 7) >> 4; }

// What the decoder predicts for a split before reading its residuals.
struct SplitPrediction {
  std::array<int64_t, 3> edge{};      // predicted D = vt - vs(after), before the batch weight
  int scale = 0;                      // context: bit length of max |edge component|, clamped
};

// Prediction from vs's position before the split and the canonical fan `nb` of vs, with the
// wings at fan positions il and ir (kInvalidIndex when absent).
SplitPrediction predict_split(const LodMesh& mesh, uint32_t vs,
                              const std::vector<uint32_t>& nb, uint32_t il, uint32_t ir);

// Encoding 4 codes the wings of a closed fan (vl before vr in the canonical fan `nb` of vs)
// as their distance gap = ir - il, then il's rank among the possible starts a in [0, K - gap):
// the wing pairs (nb[a], nb[a + gap]) nearer vs's position come first (squared distances
// summed, ties by a), since the wings of a split are the ring's narrow sides. Writes the
// starts in that order to order[0 .. K - gap); only for K - gap <= kMaxTreeSize (larger
// ranges code il itself).
void wing_start_order(const LodMesh& mesh, uint32_t vs, const std::vector<uint32_t>& nb,
                      uint32_t gap, uint32_t* order);
// order[rank] of wing_start_order() without the sort (what a decoder needs): the start whose
// rank is `rank` (< K - gap). Each start's rank is the number of starts before it in the
// order, counted without a branch; the ring's squared distances are computed once.
uint32_t wing_start_at(const LodMesh& mesh, uint32_t vs, const std::vector<uint32_t>& nb,
                       uint32_t gap, uint32_t rank);
inline bool ranks_wing_starts(uint32_t fan, uint32_t gap) { return fan - gap <= kMaxTreeSize; }

// The local frame of encoding 2 (PROTOCOL.md 3.6.6): the normal of vs's fan, scaled down to at
// most kFrameNormalBits bits, and its dominant axis. On a smooth surface the edge vector lies
// nearly in the tangent plane, so its normal-axis coordinate follows from the two others.
// (The placement offset is not along the normal: mostly across the edge, in the tangent
// plane, so coding it in this frame gained nothing.)
inline constexpr uint32_t kMaxFrameFan = 256;  // larger fans get no frame (keeps sums in 64 bits)
inline constexpr int kFrameNormalBits = 16;
struct LocalFrame {
  std::array<int64_t, 3> normal{};  // zero when the fan has no usable normal
  int axis = 2;                     // the normal axis: largest |normal[a]|, the first on ties
  int t1 = 0, t2 = 1;               // the two other axes, in increasing order
};

// The frame of vs's fan `nb` (closed or open, as canonical_fan said).
LocalFrame fan_frame(const LodMesh& mesh, uint32_t vs, const std::vector<uint32_t>& nb,
                     bool closed);

// predict_split() and, if `frame` is not null, fan_frame() into *frame, in one pass over the
// ring (the decoder's per-record path; the same values as the two calls).
SplitPrediction predict_split_and_frame(const LodMesh& mesh, uint32_t vs,
                                        const std::vector<uint32_t>& nb, uint32_t il,
                                        uint32_t ir, bool closed, LocalFrame* frame);

// round(num / den) for den > 0, halves rounded up: floor((2 num + den) / (2 den)).
inline int64_t div_round(int64_t num, int64_t den) {
  const int64_t n = 2 * num + den, d = 2 * den;
  return n >= 0 ? n / d : -((-n + d - 1) / d);
}

// The normal-axis component that puts (u along t1, v along t2, result along axis) in the
// tangent plane: round(-(n_t1 u + n_t2 v) / n_axis); 0 without a frame.
inline int64_t tangent_complete(const LocalFrame& f, int64_t u, int64_t v) {
  const int64_t nz = f.normal[size_t(f.axis)];
  if (nz == 0) return 0;
  const int64_t num = -(f.normal[size_t(f.t1)] * u + f.normal[size_t(f.t2)] * v);
  return nz > 0 ? div_round(num, nz) : div_round(-num, -nz);
}

// Scale context of the placement offsets in encoding 2: bit length of |D|_1 / 3, clamped.
inline int edge_scale(const std::array<int64_t, 3>& d) {
  const int64_t l1 = (d[0] < 0 ? -d[0] : d[0]) + (d[1] < 0 ? -d[1] : d[1]) + (d[2] < 0 ? -d[2] : d[2]);
  return std::min(bit_length(uint64_t(l1 / 3)), kScaleContexts - 1);
}

// Encoding 2 can code the placement offset as k steps plus a remainder, the step following
// the edge length: offset_step(D, offset_shift) with the batch's `offset_shift` (common/
// pm_builder.h, shared with the builder's lattice_placement). A PM built with lattice_placement
// or snapped to the lattice of shift kOffsetStepShift (about 1/10 of the edge;
// proto/placement_snap.h) has no remainders.
inline constexpr int kMaxOffsetShift = 31;

// The placement the encoder codes: j of the segment point nearest (L1) to `before` on the
// edge from a (vs after) to b (vt), the smallest j on ties. The same as common/pm_builder.h's
// nearest_segment_index (which the encoder and the builder use).
uint32_t nearest_segment_point(const int32_t* before, const std::array<int32_t, 3>& a,
                               const std::array<int32_t, 3>& b);

// round(weight * x / 256) as floor((weight * x + 128) / 256), exactly as PROTOCOL.md 3.6.5 says.
inline int64_t apply_weight(int32_t weight, int64_t x) { return (int64_t(weight) * x + 128) >> 8; }

}  // namespace pm
