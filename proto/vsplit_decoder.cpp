// Decoding coded vertex-split batches (PROTOCOL.md section 3.6) against the tracked mesh.
#include "proto/vsplit_decoder.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <new>
#include <string>

#include "proto/byte_reader.h"
#include "proto/placement_predict.h"

namespace pm {

namespace {
[[gnu::cold, gnu::noinline]] Status bad_record(uint32_t index, uint32_t record, uint64_t byte,
                                               const std::string& why) {
  return Status::corrupt("coded vsplit " + std::to_string(index) + " (record " +
                         std::to_string(record) + ", near byte " + std::to_string(byte) +
                         "): " + why);
}
}  // namespace

VsplitDecoder::VsplitDecoder() : ctx_(1) {}

Status VsplitDecoder::reset(const QuantizedMesh& base) {
  mesh_.set_coarsenable(false);  // the codec's mesh only grows
  broken_ = mesh_.reset(base).with_context("base mesh");
  ctx_[0] = VsplitContexts{};
  count_faces(base.indices, base.vertex_count(), faces_);
  stamp_.assign(base.vertex_count(), 0);
  round_id_ = 0;
  return broken_;
}

void VsplitDecoder::reserve(uint32_t vertices, uint32_t faces) {
  // A hint: if the memory is not there, the arrays grow as the splits arrive instead (reserve
  // leaves a vector as it was when it throws).
  try {
    mesh_.reserve(vertices, faces);
    faces_.reserve(vertices);
    stamp_.reserve(vertices);
  } catch (const std::bad_alloc&) {
  }
}

Status VsplitDecoder::apply_raw(const std::vector<VertexSplit>& splits, uint32_t first_index) {
  if (!broken_.is_ok()) return broken_;
  for (size_t k = 0; k < splits.size(); ++k) {
    const VertexSplit& s = splits[k];
    if (Status st = mesh_.refine(s); !st.is_ok()) {
      broken_ = Status::corrupt("vertex split " + std::to_string(first_index + k) + ": " + st.message());
      return broken_;
    }
    update_face_counts(mesh_, s, faces_);
  }
  return Status::ok();
}

namespace {

// Out of cache (large meshes), a record's time is the chain of misses of vs's fan walk, which
// cannot start before vs is decoded. But vs is the next flagged vertex of an increasing scan,
// so the scan warms the first face of the vertex kFar ahead of it (and its position): most of
// them are never split this round, but the loads are independent and overlap. Knot-1m decode
// about -10 %; warming the faces beside it too (demand loads of the opposite table) was slower.
constexpr uint32_t kPrefetchFromFaces = 32768;
constexpr uint32_t kFar = 24;

[[gnu::always_inline]] inline void prefetch_candidate(const LodMesh& mesh, uint32_t v) {
  const uint32_t ahead = v + kFar;
  if (ahead < mesh.vertex_count()) {
    mesh.prefetch_fan(ahead);
    __builtin_prefetch(&mesh.positions()[3 * size_t(ahead)]);
  }
}

}  // namespace

Status VsplitDecoder::decode_batch(uint8_t encoding, const uint8_t* data, size_t size, uint64_t offset,
                                   uint32_t first_index, uint32_t count, const PmHeader& header,
                                   float prev_error, float prev_error_model,
                                   std::vector<VertexSplit>* out) {
  if (encoding != kVsplitEncodingCoded && encoding != kVsplitEncodingFrame &&
      encoding != kVsplitEncodingPredicted && encoding != kVsplitEncodingWings &&
      encoding != kVsplitEncodingFrameWings && encoding != kVsplitEncodingGrouped) {
    return Status::unsupported("vsplit encoding " + std::to_string(encoding) + " is not coded");
  }
  // Encoding 3 is encoding 2 with predicted placements; encodings 4 and 5 are 3 and 2 with
  // canonical wings; encoding 6 is encoding 4 with the records coded in groups.
  const bool predicted = predicts_placements(encoding);
  const bool canonical = codes_canonical_wings(encoding);
  const bool frame = encoding != kVsplitEncodingCoded;
  if (!broken_.is_ok()) {
    return Status::corrupt("a coded batch needs the current mesh, which is not available: " +
                           broken_.message());
  }
  ByteReader r(data, size, offset);
  // At least a bit a record on average (real ones take tens): bounds what a few bytes can make
  // the decoder build.
  if (uint64_t(count) > uint64_t(size) * 8) {
    return Status::corrupt(std::to_string(count) + " coded vsplits cannot fit in " +
                           std::to_string(size) + " bytes (at most 8 a byte)");
  }
  uint8_t error_shift, model_shift;
  uint16_t weight_edge_bits;
  PM_RETURN_IF_ERROR(r.read_u8(&error_shift, "error shift"));
  PM_RETURN_IF_ERROR(r.read_u8(&model_shift, "model error shift"));
  PM_RETURN_IF_ERROR(r.read_u16(&weight_edge_bits, "edge prediction weight"));
  if (error_shift > 31 || model_shift > 31) {
    return Status::corrupt("error shifts " + std::to_string(error_shift) + " and " +
                           std::to_string(model_shift) + " must be <= 31");
  }
  const int32_t weight_edge = int16_t(weight_edge_bits);
  uint8_t offset_shift = 0;
  if (frame) {
    PM_RETURN_IF_ERROR(r.read_u8(&offset_shift, "placement offset shift"));
    if (offset_shift > kMaxOffsetShift) {
      return Status::corrupt("placement offset shift " + std::to_string(offset_shift) +
                             " must be <= " + std::to_string(kMaxOffsetShift));
    }
  }
  const uint64_t coder_offset = r.offset();
  RangeDecoder rc(r.current(), r.remaining());
  if (!rc.init_ok()) {
    return Status::corrupt("range-coded records at byte " + std::to_string(coder_offset) +
                           " do not start with a 0 byte followed by 4 bytes");
  }
  VsplitContexts& ctx = ctx_[0];  // carried over from the previous coded batch
  const bool prefetch_candidates = mesh_.face_count() >= kPrefetchFromFaces;
  out->reserve(out->size() + count);
  const int32_t max_value = header.quantizer.max_value();
  uint64_t prev_e = std::bit_cast<uint32_t>(prev_error) >> error_shift;
  uint64_t prev_m = std::bit_cast<uint32_t>(prev_error_model) >> model_shift;

  // Encoding 6 codes the records of a round in groups: the fronts of up to 4 records, then
  // their placements (PROTOCOL.md 3.6.5), so that their predictions run side by side.
  const uint32_t group_size = groups_placements(encoding) ? kPlacementLanes : 1;
  for (uint32_t done = 0; done < count;) {
    const uint64_t k = decode_uint(rc, ctx.round_size) + 1;
    if (k > count - done) {
      return Status::corrupt("record " + std::to_string(done) + ": round of " +
                             std::to_string(k) + " vsplits, only " +
                             std::to_string(count - done) + " remain in the batch");
    }
    const uint32_t n0 = mesh_.vertex_count();
    if (stamp_.size() < n0 + k) stamp_.resize(n0 + k, 0);
    if (++round_id_ == 0) {  // wrapped: old stamps could collide
      std::fill(stamp_.begin(), stamp_.end(), 0);
      round_id_ = 1;
    }
    uint32_t prev_vs = kInvalidIndex;
    for (uint64_t j = 0; j < k;) {
      const uint32_t group = uint32_t(std::min<uint64_t>(group_size, k - j));
      // By value, and the position passed in: a lambda holding `rc` by reference would make
      // the compiler keep the coder's state in memory across every call of the loop.
      const uint64_t at = coder_offset;
      const auto bad = [first_index, done, at](uint32_t m, size_t position, const std::string& why) {
        return bad_record(first_index + done + m, done + m, at + position, why);
      };
      // 1. The fronts: vs, its fan, the wings, the edge vector D. The splits of a round touch
      // disjoint fans, so each front reads the mesh as the group found it.
      for (uint32_t m = 0; m < group; ++m) {
        Pending& r = pending_[m];
        VertexSplit& s = r.split;
        s = VertexSplit{};
        // vs: the first of a round directly, then the number of eligible vertices skipped.
        if (j + m == 0) {
          const uint64_t vs = decode_uint(rc, ctx.vs_first);
          if (vs >= n0) return bad(m, rc.position(), "vs " + std::to_string(vs) + " >= vertex count " + std::to_string(n0));
          s.vs = uint32_t(vs);
        } else if (frame) {
          // Flags over the unmarked vertices after the previous vs, the first 1 is the next vs;
          // bounded like the gaps of encoding 1.
          const uint32_t end = uint32_t(std::min<uint64_t>(n0, uint64_t(prev_vs) + 1 + kMaxGapScan));
          uint32_t v = prev_vs + 1;
          for (; v < end; ++v) {
            if (prefetch_candidates) prefetch_candidate(mesh_, v);
            if (stamp_[v] == round_id_) continue;
            if (rc.decode(ctx.vs_flag[face_count_context(faces_[v])]) != 0) break;
          }
          if (v >= end) {
            return bad(m, rc.position(), "no vs flag within " + std::to_string(kMaxGapScan) + " vertices after " +
                       std::to_string(prev_vs) + " (vertex count " + std::to_string(n0) + ")");
          }
          s.vs = v;
        } else {
          const uint64_t coded_gap = decode_uint(rc, ctx.vs_gap);
          uint64_t gap = coded_gap;
          // The scan is bounded so that no stream makes it quadratic (PROTOCOL.md 3.6.5).
          const uint32_t end = uint32_t(std::min<uint64_t>(n0, uint64_t(prev_vs) + 1 + kMaxGapScan));
          uint32_t v = prev_vs + 1;
          for (; v < end; ++v) {
            if (stamp_[v] == round_id_) continue;
            if (gap == 0) break;
            --gap;
          }
          if (v >= end) {
            return bad(m, rc.position(), "vs gap " + std::to_string(coded_gap) + " does not end within " +
                       std::to_string(kMaxGapScan) + " vertices after " + std::to_string(prev_vs) +
                       " (vertex count " + std::to_string(n0) + ")");
          }
          s.vs = v;
        }
        prev_vs = s.vs;
        std::vector<uint32_t>& nb = r.nb;
        r.closed = canonical_fan(mesh_, s.vs, r.corners, nb);
        const bool closed = r.closed;
        const uint32_t fan = uint32_t(nb.size());
        if (fan < 2) return bad(m, rc.position(), "vs " + std::to_string(s.vs) + " has no face");
        if (prefetch_candidates) {
          // The ring's stamps and face counts are written after the record is decoded.
          for (uint32_t w : nb) {
            __builtin_prefetch(&stamp_[w]);
            __builtin_prefetch(&faces_[w]);
            __builtin_prefetch(&mesh_.positions()[3 * size_t(w)]);
          }
        }
        bool has_l = true, has_r = true;
        if (!closed && rc.decode(ctx.wings_both) == 0) {
          has_l = rc.decode(ctx.wing_l_present) != 0;
          has_r = !has_l;
        }
        uint32_t il = kInvalidIndex, ir = kInvalidIndex;
        if (closed && canonical) {
          // vl before vr in the canonical fan: their distance, then vl's rank.
          const uint32_t gap = decode_index(rc, ctx.wing_gap, fan - 1) + 1;
          if (gap >= fan) return bad(m, rc.position(), "wing distance " + std::to_string(gap) + " >= fan size " + std::to_string(fan));
          const uint32_t rank = decode_index(rc, ctx.wing_start, fan - gap);
          if (rank >= fan - gap) return bad(m, rc.position(), "vl rank " + std::to_string(rank) + " leaves no room for vr " + std::to_string(gap) + " further in a fan of " + std::to_string(fan));
          il = ranks_wing_starts(fan, gap) ? wing_start_at(mesh_, s.vs, nb, gap, rank) : rank;
          ir = il + gap;
        } else if (has_l) {
          il = decode_index(rc, ctx.vl_index, fan);
          if (il >= fan) return bad(m, rc.position(), "vl fan position " + std::to_string(il) + " >= fan size " + std::to_string(fan));
          if (has_r) {
            const uint32_t o = decode_index(rc, ctx.vr_offset, fan - 1) + 1;
            if (o >= fan) return bad(m, rc.position(), "vr fan offset " + std::to_string(o) + " >= fan size " + std::to_string(fan));
            ir = il + o >= fan ? il + o - fan : il + o;  // (il + o) mod fan, both below fan
          }
        } else {
          ir = decode_index(rc, ctx.vr_offset, fan);
          if (ir >= fan) return bad(m, rc.position(), "vr fan position " + std::to_string(ir) + " >= fan size " + std::to_string(fan));
        }
        s.vl = has_l ? nb[il] : kInvalidIndex;
        s.vr = has_r ? nb[ir] : kInvalidIndex;
        r.il = il;
        r.ir = ir;

        // D = vt - vs(after) as a residual of its prediction.
        LocalFrame& f = r.frame;
        const SplitPrediction p = predict_split_and_frame(mesh_, s.vs, nb, il, ir, closed,
                                                          frame ? &f : nullptr);
        r.ring_scale = p.scale;
        std::memcpy(r.before, &mesh_.positions()[3 * size_t(s.vs)], sizeof r.before);
        std::array<int64_t, 3>& d = r.d;
        if (frame) {
          // Tangent axes first; the normal axis as its deviation from the tangent plane.
          const int64_t u = decode_sint(rc, ctx.edge[p.scale][0]);
          const int64_t v = decode_sint(rc, ctx.edge[p.scale][1]);
          d[size_t(f.t1)] = u;
          d[size_t(f.t2)] = v;
          d[size_t(f.axis)] = decode_sint(rc, ctx.edge[p.scale][2]) + tangent_complete(f, u, v);
        } else {
          for (int a = 0; a < 3; ++a) d[size_t(a)] = decode_sint(rc, ctx.edge[p.scale][a]);
        }
        for (int a = 0; a < 3; ++a) {
          d[size_t(a)] += apply_weight(weight_edge, p.edge[a]);
          // vt - vs must fit the grid; also keeps the products below far from overflow.
          if (d[size_t(a)] < -max_value || d[size_t(a)] > max_value) {
            return bad(m, rc.position(), "decoded edge vector coordinate " + std::to_string(a) + " (" +
                       std::to_string(d[size_t(a)]) + ") is larger than the grid");
          }
        }
        // The neighbours of vs cannot split in this round: they are skipped by later gaps.
        stamp_[s.vs] = round_id_;
        for (uint32_t v : nb) stamp_[v] = round_id_;
      }

      // 2. The placement predictions of the closed fans (encodings 3, 4 and 6).
      bool has_guess[kPlacementLanes] = {false, false, false, false};
      std::array<int64_t, 3> guesses[kPlacementLanes];
      if (predicted) {
        PlacementQuery queries[kPlacementLanes];
        uint32_t asked = 0, slot_of[kPlacementLanes];
        for (uint32_t m = 0; m < group; ++m) {
          const Pending& r = pending_[m];
          if (!r.closed) continue;
          queries[asked] = {r.before, r.d, &r.nb, r.il, r.ir};
          slot_of[asked++] = m;
        }
        bool ok[kPlacementLanes];
        std::array<int64_t, 3> found[kPlacementLanes];
        if (asked == 1) {
          const PlacementQuery& q = queries[0];
          ok[0] = predict_placement(q.p, q.d, mesh_.positions().data(), *q.nb, q.il, q.ir,
                                    max_value, &found[0]);
        } else if (asked > 1) {
          predict_placements(queries, asked, mesh_.positions().data(), max_value, ok, found);
        }
        for (uint32_t i = 0; i < asked; ++i) {
          has_guess[slot_of[i]] = ok[i];
          guesses[slot_of[i]] = found[i];
        }
      }

      // 3. The placements and errors, in record order.
      for (uint32_t m = 0; m < group; ++m) {
        Pending& r = pending_[m];
        VertexSplit& s = r.split;
        const LocalFrame& f = r.frame;
        const std::array<int64_t, 3>& d = r.d;
        const int32_t* before = r.before;
        std::array<int64_t, 3> vs_after;
        if (has_guess[m]) {
          // vs(after) as its residual from the prediction, in the frame as D.
          const std::array<int64_t, 3>& guess = guesses[m];
          const int scale = edge_scale(d);
          std::array<int64_t, 3> res;
          const int64_t u = decode_sint(rc, ctx.place_residual[scale][0]);
          const int64_t v = decode_sint(rc, ctx.place_residual[scale][1]);
          const int64_t w = decode_sint(rc, ctx.place_residual[scale][2]);
          if (std::max({u, v, -u, -v}) > max_value) {  // (w is checked as r[z] below)
            return bad(m, rc.position(), "decoded placement residual is larger than the grid");
          }
          res[size_t(f.t1)] = u;
          res[size_t(f.t2)] = v;
          res[size_t(f.axis)] = w + tangent_complete(f, u, v);
          for (int a = 0; a < 3; ++a) {
            if (res[size_t(a)] < -int64_t(max_value) || res[size_t(a)] > max_value) {
              return bad(m, rc.position(), "decoded placement residual " + std::to_string(res[size_t(a)]) +
                         " is larger than the grid");
            }
            vs_after[size_t(a)] = guess[size_t(a)] + res[size_t(a)];
          }
        } else {
          const uint32_t placement = decode_index(rc, ctx.placement, kPlacementSymbols);
          if (placement >= kPlacementSymbols) {
            return bad(m, rc.position(), "placement " + std::to_string(placement) + " > " + std::to_string(kSegmentSteps));
          }
          const int offset_scale = frame ? edge_scale(d) : r.ring_scale;
          const int64_t step = offset_step(d, offset_shift);
          const int rest_scale = std::min(bit_length(uint64_t(step)), kScaleContexts - 1);
          for (int a = 0; a < 3; ++a) {
            // vs(before) = segment_point(vs(after), vt, j) + offset: invert the segment point.
            int64_t offset = decode_sint(rc, ctx.offset[offset_scale][a]);
            if (step > 1) {
              // Encoding 2: offset = k steps + remainder; |k| beyond the grid cannot be valid.
              if (offset < -max_value || offset > max_value) {
                return bad(m, rc.position(), "decoded placement offset " + std::to_string(offset) + " steps is larger than the grid");
              }
              offset = offset * step + decode_sint(rc, ctx.offset_rest[rest_scale][a]);
            }
            const int64_t on_edge = int64_t(before[a]) - offset;
            vs_after[size_t(a)] = segment_start(on_edge, d[a], int(placement));
          }
        }
        for (int a = 0; a < 3; ++a) {
          const int64_t vs = vs_after[size_t(a)], vt = vs + d[size_t(a)];
          if (vs < 0 || vs > max_value || vt < 0 || vt > max_value) {
            return bad(m, rc.position(), "decoded position coordinate " + std::to_string(a) + " (vs " +
                       std::to_string(vs) + ", vt " + std::to_string(vt) +
                       ") is outside the grid [0, " + std::to_string(max_value) + "]");
          }
          s.vs_position[a] = int32_t(vs);
          s.vt_position[a] = int32_t(vt);
        }
        // Errors: float bit patterns shifted right, coded as the drop from the previous record.
        const int64_t e = int64_t(prev_e) - decode_sint(rc, ctx.error_delta);
        const int64_t em = int64_t(prev_m) - decode_sint(rc, ctx.error_model_delta);
        if (e < 0 || e >= (int64_t(1) << (32 - error_shift)) || em < 0 ||
            em >= (int64_t(1) << (32 - model_shift))) {
          return bad(m, rc.position(), "decoded error bits are out of range");
        }
        prev_e = uint64_t(e);
        prev_m = uint64_t(em);
        s.error = std::bit_cast<float>(uint32_t(uint64_t(e) << error_shift));
        s.error_model = std::bit_cast<float>(uint32_t(uint64_t(em) << model_shift));
        if (rc.overrun()) {
          return Status::truncated("coded vsplit " + std::to_string(first_index + done + m) + " (record " +
                                   std::to_string(done + m) + "): the range-coded bytes end before it");
        }
        // The context string only on failure: building it cost about 100 instructions a record.
        if (Status st = check_vsplit(s, first_index + done + m, header); !st.is_ok()) {
          return st.with_context("record " + std::to_string(done + m));
        }
      }

      // 4. The splits, in record order.
      for (uint32_t m = 0; m < group; ++m) {
        const Pending& r = pending_[m];
        const Status applied = mesh_.refine(r.split, r.corners);  // vs's fan, walked above
        if (!applied.is_ok()) {
          broken_ = applied;
          return applied.with_context("record " + std::to_string(done + m));
        }
        update_face_counts(mesh_, r.split, faces_);
        out->push_back(r.split);
      }
      j += group;
      done += group;
    }
  }
  if (!rc.consumed_exactly()) {
    return Status::corrupt("range-coded records at byte " + std::to_string(coder_offset) + " use " +
                           std::to_string(rc.position()) + " of their " +
                           std::to_string(r.remaining()) + " bytes");
  }
  return Status::ok();
}

}  // namespace pm
