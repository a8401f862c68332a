// The coded vertex-split encoding (VSPL encoding 1, proto/PROTOCOL.md section 3.6): the parts the
// encoder (vsplit_encoder.cpp) and the decoder (vsplit_decoder.cpp) share, i.e. the context
// model, the canonical fan of a vertex and the position prediction. Both sides run the same
// code over the same current mesh (a LodMesh), which is what keeps them in step.
//
// A split is coded relative to the mesh it applies to: vs as a gap in a round of independent
// splits (vertices in increasing order, skipping the neighbours of the round's earlier vs),
// vl and vr as positions in vs's fan, the positions as residuals from a prediction made from
// vs's position and the two rings the split will give vs and vt.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "common/lod_mesh.h"
#include "common/mesh.h"
#include "common/pm_builder.h"
#include "proto/range_coder.h"

namespace pm {

// Bytes of the coded payload before the range-coder bytes (after the 28-byte VSPL prefix).
inline constexpr size_t kCodedHeaderSize = 4;
// A gap may reach at most this many vertex indices past the previous vs of its round; the
// encoder starts a new round instead. Bounds the decoder's work per record.
inline constexpr uint32_t kMaxGapScan = 1024;
// Fans with more neighbours get a zero prediction (keeps the integer arithmetic in 64 bits).
inline constexpr uint32_t kMaxPredictedFan = 4096;
// Scale contexts of the position residuals: bit length of the largest predicted component.
inline constexpr int kScaleContexts = 18;

// Every adaptive context of one batch (all start at probability 1/2 for each batch).
struct VsplitContexts {
  UIntModel round_size;
  UIntModel vs_first;
  UIntModel vs_gap;
  BitModel wings_both;      // open fan: both wings present?
  BitModel wing_l_present;  // open fan, one wing: is it vl?
  IndexTreeModel vl_index;
  IndexTreeModel vr_offset;
  SIntModel edge[kScaleContexts][3];      // D = vt - vs(after), per scale and axis
  IndexTreeModel placement;               // j of the nearest segment point to vs(before)
  SIntModel offset[kScaleContexts][3];    // vs(before) - that segment point
  SIntModel error_delta;
  SIntModel error_model_delta;
};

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

// round(weight * x / 256) as floor((weight * x + 128) / 256), exactly as PROTOCOL.md 3.6.5 says.
inline int64_t apply_weight(int32_t weight, int64_t x) { return (int64_t(weight) * x + 128) >> 8; }

}  // namespace pm
