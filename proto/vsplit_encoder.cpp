// Coding vertex-split batches (PROTOCOL.md section 3.6). Two passes per batch: the first walks
// the splits over the tracked mesh and records every symbol and prediction, the second picks
// the batch's prediction weights (least squares) and range-codes the symbols. When the
// encoding asked for predicts placements (4 or 3), a batch is coded in it and in the plain one
// (5 or 2) and the smaller kept; after clear wins of one of them, in that one alone for the
// next few batches.
#include "proto/vsplit_encoder.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <string>

#include "proto/byte_writer.h"
#include "proto/placement_predict.h"
#include "proto/pm_format.h"

namespace pm {

struct VsplitEncoder::Record {
  uint32_t round_size = 0;  // > 0 on the first record of a round
  uint64_t vs_symbol = 0;   // vs (first of a round) or the gap
  uint32_t flags_begin = 0, flags_end = 0;  // encoding 2: its vs flags in flag_context_
  bool closed = false, has_l = false, has_r = false;
  uint32_t fan = 0, l_symbol = 0, r_symbol = 0;
  uint32_t wing_rank = 0;  // encoding 4, closed fan with vl before vr: il's wing_start rank
  SplitPrediction prediction;
  LocalFrame frame;
  std::array<int64_t, 3> edge{}, offset{};
  uint32_t placement = 0;
  bool predicted = false;             // encoding 3: vs(after) as a residual of its prediction
  std::array<int64_t, 3> residual{};
  int64_t error_drop = 0, model_drop = 0;
};

VsplitEncoder::VsplitEncoder() : ctx_(std::make_unique<VsplitContexts>()) {}
VsplitEncoder::~VsplitEncoder() = default;

Status VsplitEncoder::reset(const QuantizedMesh& base, int bits) {
  mesh_.set_coarsenable(false);  // the codec's mesh only grows
  broken_ = mesh_.reset(base);
  if (bits < 1 || bits > 30) {
    broken_ = Status::invalid_argument("grid of " + std::to_string(bits) + " bits");
  }
  max_value_ = int32_t((int64_t(1) << std::clamp(bits, 1, 30)) - 1);
  *ctx_ = VsplitContexts{};
  trials_to_skip_ = skipped_last_ = trials_skipped_ = 0;
  count_faces(base.indices, base.vertex_count(), faces_);
  stamp_.assign(base.vertex_count(), 0);
  round_id_ = 0;
  return broken_;
}

Status VsplitEncoder::apply_raw(const std::vector<VertexSplit>& splits, uint32_t first,
                                uint32_t count) {
  for (uint32_t i = first; i < first + count && broken_.is_ok(); ++i) {
    broken_ = mesh_.refine(splits[i]);
    if (broken_.is_ok()) update_face_counts(mesh_, splits[i], faces_);
  }
  return broken_;
}

namespace {

// Trailing zero bits common to the float patterns, at most 31.
int common_shift(const std::vector<VertexSplit>& splits, uint32_t first, uint32_t count,
                 bool model) {
  uint32_t all = 0;
  for (uint32_t i = first; i < first + count; ++i) {
    all |= std::bit_cast<uint32_t>(model ? splits[i].error_model : splits[i].error);
  }
  return all == 0 ? 31 : std::min(31, std::countr_zero(all));
}

// 256 * (sum x y / sum y y), the least-squares weight of prediction y for value x, as an i16.
int32_t fit_weight(double xy, double yy, int32_t fallback) {
  if (!(yy > 0)) return fallback;
  return int32_t(std::clamp(std::lround(256.0 * xy / yy), -32768L, 32767L));
}

}  // namespace

Status VsplitEncoder::encode_batch(const std::vector<VertexSplit>& splits, uint32_t first,
                                   uint32_t count, float prev_error, float prev_error_model,
                                   std::vector<uint8_t>* out) {
  PM_RETURN_IF_ERROR(broken_);
  const int error_shift = common_shift(splits, first, count, false);
  const int model_shift = common_shift(splits, first, count, true);
  uint64_t prev_e = std::bit_cast<uint32_t>(prev_error) >> error_shift;
  uint64_t prev_m = std::bit_cast<uint32_t>(prev_error_model) >> model_shift;

  // Pass 1: rounds, symbols and predictions, applying each split.
  // Memory hints, as RenderMesh::refine gives them (common/fan_prefetch.h): vs's corner and
  // position kFar splits ahead, then its fan kNear splits ahead, a face per split, with the
  // position and face count of each ring vertex the walk reaches. Only on a mesh too big for
  // the cache; they change nothing else.
  constexpr uint32_t kFar = 16, kNear = 10;
  const size_t total = splits.size();
  const bool walk = mesh_.face_count() >= kPrefetchFaces;
  const auto prefetch_vertex = [&](uint32_t v) {
    if (v < faces_.size()) {
      __builtin_prefetch(&mesh_.positions()[3 * size_t(v)]);
      __builtin_prefetch(&faces_[v]);
    }
  };
  prefetch_.clear();
  if (walk) {
    for (size_t i = first; i < total && i < size_t(first) + kNear; ++i) {
      prefetch_.start(mesh_, splits[i].vs);
    }
  }
  records_.assign(count, Record{});
  flag_context_.clear();
  double edge_xy = 0, edge_yy = 0;
  bool any_predicted = false;
  bool canonical_wings = true;  // every closed fan has vl before vr: encoding 4 can code it
  uint32_t round_start = 0, n0 = 0, prev_vs = 0;
  for (uint32_t k = 0; k < count; ++k) {
    const VertexSplit& s = splits[first + k];
    Record& rec = records_[k];
    if (walk) {
      const size_t i = size_t(first) + k;
      if (i + kFar < total) mesh_.prefetch_vertex(splits[i + kFar].vs);
      if (i + kNear < total) prefetch_.start(mesh_, splits[i + kNear].vs);
      prefetch_.step(mesh_, prefetch_vertex);
    }
    // A split joins the open round if the decoder's gap scan can reach it: above the previous
    // vs, within the scan bound, an existing vertex at the round's start and not next to an
    // earlier vs of the round.
    const bool joins = k > 0 && s.vs > prev_vs && s.vs < n0 &&
                       s.vs - prev_vs <= kMaxGapScan && stamp_[s.vs] != round_id_;
    if (joins) {
      uint64_t gap = 0;
      rec.flags_begin = uint32_t(flag_context_.size());
      for (uint32_t v = prev_vs + 1; v <= s.vs; ++v) {
        if (stamp_[v] == round_id_) continue;
        flag_context_.push_back(uint8_t(face_count_context(faces_[v])));
        gap += v != s.vs;
      }
      rec.flags_end = uint32_t(flag_context_.size());
      rec.vs_symbol = gap;
    } else {
      if (k > 0) records_[round_start].round_size = k - round_start;
      round_start = k;
      n0 = mesh_.vertex_count();
      if (stamp_.size() < size_t(n0) + count) stamp_.resize(size_t(n0) + count, 0);
      if (++round_id_ == 0) {
        std::fill(stamp_.begin(), stamp_.end(), 0);
        round_id_ = 1;
      }
      if (s.vs >= n0) {
        broken_ = Status::invalid_argument("vsplit " + std::to_string(first + k) + ": vs " +
                                           std::to_string(s.vs) + " does not exist yet");
        return broken_;
      }
      rec.vs_symbol = s.vs;
    }
    prev_vs = s.vs;
    rec.closed = canonical_fan(mesh_, s.vs, corners_, nb_);
    rec.fan = uint32_t(nb_.size());
    rec.has_l = s.vl != kInvalidIndex;
    rec.has_r = s.vr != kInvalidIndex;
    const auto position_of = [&](uint32_t v) -> uint32_t {
      const auto it = std::find(nb_.begin(), nb_.end(), v);
      return it == nb_.end() ? kInvalidIndex : uint32_t(it - nb_.begin());
    };
    const uint32_t il = rec.has_l ? position_of(s.vl) : kInvalidIndex;
    const uint32_t ir = rec.has_r ? position_of(s.vr) : kInvalidIndex;
    if ((rec.has_l && il == kInvalidIndex) || (rec.has_r && ir == kInvalidIndex) ||
        (rec.closed && !(rec.has_l && rec.has_r)) || rec.fan < 2) {
      broken_ = Status::invalid_argument("vsplit " + std::to_string(first + k) +
                                         ": a wing is not in the fan of vs");
      return broken_;
    }
    rec.l_symbol = rec.has_l ? il : ir;
    rec.r_symbol = rec.has_l && rec.has_r ? (ir + rec.fan - il) % rec.fan - 1 : 0;
    if (rec.closed && il > ir) canonical_wings = false;
    if (rec.closed && il < ir) {
      const uint32_t gap = ir - il;
      rec.wing_rank = il;
      if (ranks_wing_starts(rec.fan, gap)) {
        uint32_t order[kMaxTreeSize];
        wing_start_order(mesh_, s.vs, nb_, gap, order);
        rec.wing_rank = uint32_t(std::find(order, order + rec.fan - gap, il) - order);
      }
    }

    rec.prediction = predict_split(mesh_, s.vs, nb_, il, ir);
    if (encoding_ != kVsplitEncodingCoded) rec.frame = fan_frame(mesh_, s.vs, nb_, rec.closed);
    const int32_t* before = &mesh_.positions()[3 * size_t(s.vs)];
    rec.placement = nearest_segment_index(before, s.vs_position.data(), s.vt_position.data());
    for (int a = 0; a < 3; ++a) {
      const int64_t d = int64_t(s.vt_position[a]) - s.vs_position[a];
      rec.edge[a] = d;
      rec.offset[a] = int64_t(before[a]) -
                      segment_point(s.vs_position[a], s.vt_position[a], int(rec.placement));
      const double pe = double(rec.prediction.edge[a]);
      edge_xy += double(d) * pe;
      edge_yy += pe * pe;
    }
    std::array<int64_t, 3> guess;
    if (predicts_placements(encoding_) && rec.closed &&
        predict_placement(before, rec.edge, mesh_.positions().data(), nb_, il, ir, max_value_,
                          &guess)) {
      rec.predicted = true;
      for (int a = 0; a < 3; ++a) rec.residual[a] = int64_t(s.vs_position[a]) - guess[a];
      any_predicted = true;
    }
    const uint64_t e = std::bit_cast<uint32_t>(s.error) >> error_shift;
    const uint64_t m = std::bit_cast<uint32_t>(s.error_model) >> model_shift;
    rec.error_drop = int64_t(prev_e) - int64_t(e);
    rec.model_drop = int64_t(prev_m) - int64_t(m);
    prev_e = e;
    prev_m = m;

    stamp_[s.vs] = round_id_;
    for (uint32_t v : nb_) stamp_[v] = round_id_;
    broken_ = mesh_.refine(s);
    PM_RETURN_IF_ERROR(broken_);
    update_face_counts(mesh_, s, faces_);
  }
  records_[round_start].round_size = count - round_start;

  // Pass 2: the header, then the range-coded symbols in the order the decoder reads them.
  const int32_t weight_edge = fit_weight(edge_xy, edge_yy, 256);
  // Steps of the placement lattice when nearly every offset lies on it (a PM built with
  // BuildOptions::lattice_placement, or snapped): the first of the shifts the builder may use
  // (kOffsetStepShift, then finer ones) whose lattice holds 9 in 10 of the batch's offsets.
  int offset_shift = 0;
  const bool frame = encoding_ != kVsplitEncodingCoded;  // encodings 2 to 6
  const int last_shift = frame ? kMaxLatticeShift : 0;
  for (int shift = kOffsetStepShift; offset_shift == 0 && shift <= last_shift; ++shift) {
    uint32_t on_lattice = 0;
    for (const Record& rec : records_) {
      const int64_t step = offset_step(rec.edge, shift);
      bool zero = true;
      for (int a = 0; a < 3; ++a) zero = zero && rec.offset[a] % step == 0;
      on_lattice += zero;
    }
    if (uint64_t(on_lattice) * 10 >= uint64_t(count) * 9) offset_shift = shift;
  }
  // The header and the range-coded symbols of the batch in encoding `enc`, in the order the
  // decoder reads them, appended to *dst; the contexts move on as the decoder's will.
  VsplitContexts& ctx = *ctx_;
  auto code = [&](uint8_t enc, std::vector<uint8_t>* dst, bool measure) {
    const bool frame_enc = enc != kVsplitEncodingCoded;
    ByteWriter w(dst);
    w.write_u8(uint8_t(error_shift));
    w.write_u8(uint8_t(model_shift));
    w.write_u16(uint16_t(int16_t(weight_edge)));
    if (frame_enc) w.write_u8(uint8_t(offset_shift));
    RangeEncoder rc(dst);
    // The front of record k: the round's size, vs, the wings and the edge vector.
    // (Inlined: a call would keep the range coder's state in memory, a store and a load a bit.)
    auto code_front = [&](uint32_t k) __attribute__((always_inline)) {
      const Record& rec = records_[k];
      const bool starts_round = rec.round_size > 0;
      rc.set_cost_sink(measure ? &field_bits_.vs : nullptr);
      if (starts_round) encode_uint(rc, ctx.round_size, rec.round_size - 1);
      if (starts_round) {
        encode_uint(rc, ctx.vs_first, rec.vs_symbol);
      } else if (frame_enc) {
        for (uint32_t i = rec.flags_begin; i < rec.flags_end; ++i) {
          rc.encode(ctx.vs_flag[flag_context_[i]], i + 1 == rec.flags_end);
        }
      } else {
        encode_uint(rc, ctx.vs_gap, rec.vs_symbol);
      }
      rc.set_cost_sink(measure ? &field_bits_.wings : nullptr);
      if (!rec.closed) {
        rc.encode(ctx.wings_both, rec.has_l && rec.has_r);
        if (!(rec.has_l && rec.has_r)) rc.encode(ctx.wing_l_present, rec.has_l);
      }
      if (rec.closed && codes_canonical_wings(enc)) {
        // vl before vr (canonical_wings): their distance, then vl's rank.
        encode_index(rc, ctx.wing_gap, rec.fan - 1, rec.r_symbol);
        encode_index(rc, ctx.wing_start, rec.fan - 1 - rec.r_symbol, rec.wing_rank);
      } else if (rec.has_l) {
        encode_index(rc, ctx.vl_index, rec.fan, rec.l_symbol);
        if (rec.has_r) encode_index(rc, ctx.vr_offset, rec.fan - 1, rec.r_symbol);
      } else {
        encode_index(rc, ctx.vr_offset, rec.fan, rec.l_symbol);
      }
      rc.set_cost_sink(measure ? &field_bits_.edge : nullptr);
      const SplitPrediction& p = rec.prediction;
      std::array<int64_t, 3> r;
      for (int a = 0; a < 3; ++a) r[a] = rec.edge[a] - apply_weight(weight_edge, p.edge[a]);
      if (frame_enc) {
        // Tangent axes first; the normal axis as its deviation from the tangent plane.
        const LocalFrame& f = rec.frame;
        encode_sint(rc, ctx.edge[p.scale][0], r[f.t1]);
        encode_sint(rc, ctx.edge[p.scale][1], r[f.t2]);
        encode_sint(rc, ctx.edge[p.scale][2], r[f.axis] - tangent_complete(f, r[f.t1], r[f.t2]));
      } else {
        for (int a = 0; a < 3; ++a) encode_sint(rc, ctx.edge[p.scale][a], r[a]);
      }
    };
    // The rest of record k: the placement and the errors.
    auto code_back = [&](uint32_t k) __attribute__((always_inline)) {
      const Record& rec = records_[k];
      const SplitPrediction& p = rec.prediction;
      rc.set_cost_sink(measure ? &field_bits_.placement : nullptr);
      if (predicts_placements(enc) && rec.predicted) {
        // In the frame, as D: the residual lies nearly in the tangent plane.
        const int es = edge_scale(rec.edge);
        const LocalFrame& f = rec.frame;
        const std::array<int64_t, 3>& q = rec.residual;
        encode_sint(rc, ctx.place_residual[es][0], q[f.t1]);
        encode_sint(rc, ctx.place_residual[es][1], q[f.t2]);
        encode_sint(rc, ctx.place_residual[es][2], q[f.axis] - tangent_complete(f, q[f.t1], q[f.t2]));
      } else {
        encode_index(rc, ctx.placement, kPlacementSymbols, rec.placement);
        // Encodings 2 and 3 scale the offset contexts by the edge (the optimum's distance from
        // the edge follows the edge length), encoding 1 by the ring.
        const int os = frame_enc ? edge_scale(rec.edge) : p.scale;
        if (frame_enc) {
          // k steps plus the remainder (none after snap_placements).
          const int64_t step = offset_step(rec.edge, offset_shift);
          const int rs = std::min(bit_length(uint64_t(step)), kScaleContexts - 1);
          for (int a = 0; a < 3; ++a) {
            const int64_t steps = div_round(rec.offset[a], step);
            encode_sint(rc, ctx.offset[os][a], steps);
            if (step > 1) encode_sint(rc, ctx.offset_rest[rs][a], rec.offset[a] - steps * step);
          }
        } else {
          for (int a = 0; a < 3; ++a) encode_sint(rc, ctx.offset[os][a], rec.offset[a]);
        }
      }
      rc.set_cost_sink(measure ? &field_bits_.errors : nullptr);
      encode_sint(rc, ctx.error_delta, rec.error_drop);
      encode_sint(rc, ctx.error_model_delta, rec.model_drop);
    };
    // Record by record, or (encoding 6) in groups of up to kPlacementLanes records of a round:
    // their fronts, then their backs.
    const uint32_t group_size = groups_placements(enc) ? kPlacementLanes : 1;
    for (uint32_t k = 0; k < count;) {
      const uint32_t round_end = k + records_[k].round_size;
      while (k < round_end) {
        const uint32_t group = std::min(group_size, round_end - k);
        for (uint32_t m = 0; m < group; ++m) code_front(k + m);
        for (uint32_t m = 0; m < group; ++m) code_back(k + m);
        k += group;
      }
    }
    rc.set_cost_sink(nullptr);
    rc.flush();
  };
  const size_t batch_start = out->size();  // the payload's header, then the range coder's bytes
  // The contexts carry over from batch to batch; kept to undo this batch if it goes out raw.
  if (!saved_) saved_ = std::make_unique<VsplitContexts>();
  *saved_ = ctx;
  // Canonical wings (encodings 4 and 5) when asked for and every closed fan of the batch has
  // them (a PM prepared by prepare_for_encoding); else encodings 3 and 2.
  const bool wings = codes_canonical_wings(encoding_) && canonical_wings;
  const uint8_t predicting = !wings                             ? kVsplitEncodingPredicted
                             : encoding_ == kVsplitEncodingWings ? kVsplitEncodingWings
                                                                 : kVsplitEncodingGrouped;
  const uint8_t plain = wings ? kVsplitEncodingFrameWings : kVsplitEncodingFrame;
  batch_encoding_ = encoding_ == kVsplitEncodingCoded ? encoding_ : plain;
  bool coded = false;
  if (predicts_placements(encoding_)) {
    // The predicting encoding where it codes smaller, else the plain one: the prediction
    // follows the builder's memoryless placement, and some batches (flat ones, or of a PM
    // built --fast) code smaller without it. Which one wins follows the share of records the
    // prediction covers (here in 1/1024).
    uint32_t predicted = 0;
    for (const Record& rec : records_) predicted += rec.predicted;
    const uint32_t share = uint32_t(uint64_t(predicted) * 1024 / count);
    const uint32_t drift = share > trial_share_ ? share - trial_share_ : trial_share_ - share;
    if (any_predicted && trial_skipping_ && trials_to_skip_ > 0 && drift <= kMaxShareDrift) {
      // The last trials were won by a wide margin, on batches with about as many predicted
      // records: code in the winner's encoding only.
      --trials_to_skip_;
      ++trials_skipped_;
      batch_encoding_ = predicts_placements(trial_winner_) ? predicting : plain;
    } else if (any_predicted) {
      code(predicting, out, false);
      if (!alternative_) alternative_ = std::make_unique<VsplitContexts>();
      *alternative_ = ctx;  // after encoding 3 or 4
      ctx = *saved_;
      scratch_.clear();
      code(plain, &scratch_, false);
      const size_t predicting_size = out->size() - batch_start, plain_size = scratch_.size();
      if (plain_size < predicting_size) {
        out->resize(batch_start);
        out->insert(out->end(), scratch_.begin(), scratch_.end());
      } else {
        batch_encoding_ = predicting;
        ctx = *alternative_;
      }
      coded = true;
      // Trying both costs a quarter of the encoding time, and the winner rarely changes from
      // one batch to the next (the builder's options decide it): after a clear win, skip
      // trials for a while, for longer after each clear win in a row.
      const size_t winner = std::min(plain_size, predicting_size);
      const size_t loser = std::max(plain_size, predicting_size);
      if (loser * kTrialMarginDen > winner * kTrialMarginNum) {
        trial_winner_ = batch_encoding_;
        trial_share_ = share;
        trials_to_skip_ = std::min(2 * skipped_last_ + 1, kMaxSkippedTrials);
        skipped_last_ = trials_to_skip_;
      } else {
        skipped_last_ = 0;
      }
    }
  }
  if (!coded || measure_) {
    // Coded once, or again for the field sizes (the same bytes and contexts).
    out->resize(batch_start);
    ctx = *saved_;
    code(batch_encoding_, out, measure_);
  }
  field_bits_.positions = field_bits_.edge + field_bits_.placement;
  if (out->size() - batch_start >= size_t(count) * kRawVsplitSize) {
    // Not smaller than raw: the caller writes raw records, which the decoder does not model.
    // Nothing of this batch may stay in *out, the header included (the caller tells a batch
    // to write raw by an empty payload).
    ctx = *saved_;
    out->resize(batch_start);
  }
  return Status::ok();
}

}  // namespace pm
