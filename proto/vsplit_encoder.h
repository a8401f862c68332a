// The encoder side of the coded vertex-split encodings (VSPL encodings 1-3, PROTOCOL.md 3.6).
// Like the decoder it tracks the current mesh, because records are coded relative to it.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "common/fan_prefetch.h"
#include "common/lod_mesh.h"
#include "common/pm.h"
#include "common/status.h"
#include "proto/pm_format.h"
#include "proto/vsplit_coding.h"

namespace pm {

class VsplitEncoder {
 public:
  VsplitEncoder();
  ~VsplitEncoder();

  // Starts from pm's base mesh (fails if it is not an oriented manifold) on a grid of `bits`
  // bits (the PM's quantizer: encoding 3 predicts only placements on the grid).
  Status reset(const QuantizedMesh& base, int bits);

  // Appends the coded form of splits [first, first + count) of `splits` (the payload after the
  // 28-byte VSPL prefix) to *out and applies them to the tracked mesh. `prev_error` and
  // `prev_error_model` are the errors before the batch, as the decoder will know them. The
  // contexts carry over from one coded batch to the next. If the coded form would not be
  // smaller than raw records, nothing is appended (and the contexts are left as they were):
  // the caller writes the batch raw. Fails if a split does not apply to the mesh (the encoder
  // is then unusable; the caller writes raw from there on).
  Status encode_batch(const std::vector<VertexSplit>& splits, uint32_t first, uint32_t count,
                      float prev_error, float prev_error_model, std::vector<uint8_t>* out);

  // Applies splits [first, first + count) without coding them (a batch written raw).
  Status apply_raw(const std::vector<VertexSplit>& splits, uint32_t first, uint32_t count);

  bool usable() const { return broken_.is_ok(); }

  // The tracked mesh: the base with every split applied so far (by encode_batch or apply_raw),
  // rebuilt with LodMesh::refine as extract_lod does.
  const LodMesh& mesh() const { return mesh_; }
  // Room for the mesh to grow to (LodMesh::reserve: no reallocation, and huge pages for a big
  // mesh). A hint; call after reset().
  void reserve(uint32_t vertices, uint32_t faces) { mesh_.reserve(vertices, faces); }

  // The coded encoding to write, set before the first batch: kVsplitEncodingGrouped (6, the
  // default: each batch in encoding 6 or 5, whichever is smaller, or in 3 or 2 if some closed
  // fan of the batch has its wings the other way round; after a clear win the next few batches
  // are coded in the winner's encoding without a trial), kVsplitEncodingWings (4: 4 or 5, or 3
  // or 2: the same bytes in the order of 1.4), kVsplitEncodingPredicted (3: 3 or 2),
  // kVsplitEncodingFrameWings (5: 5, or 2), kVsplitEncodingFrame (2) or kVsplitEncodingCoded
  // (1, for tests of older streams).
  void set_encoding(uint8_t encoding) { encoding_ = encoding; }
  uint8_t encoding() const { return encoding_; }
  // Whether encodings 3 and 4 may skip the trial of encoding 2 after clear wins (on by default: the
  // stream is then at most a few bytes larger, and coding a quarter faster). Counts skipped.
  void set_trial_skipping(bool on) { trial_skipping_ = on; }
  uint32_t trials_skipped() const { return trials_skipped_; }
  // The encoding of the last batch encode_batch() coded.
  uint8_t batch_encoding() const { return batch_encoding_; }

  // Ideal coded size so far of each part of the records, in bits (for benchmarks).
  struct FieldBits {
    double vs = 0, wings = 0, positions = 0, errors = 0;
    double edge = 0, placement = 0;  // the two parts of positions: D, then j and the offset
  };
  const FieldBits& field_bits() const { return field_bits_; }
  void measure_field_bits(bool on) { measure_ = on; }

 private:
  struct Record;

  LodMesh mesh_;
  Status broken_ = Status::invalid_argument("no base mesh");
  std::unique_ptr<VsplitContexts> ctx_, saved_, alternative_;
  std::vector<uint8_t> scratch_;  // the other encoding's bytes of a batch
  std::vector<Record> records_;
  std::vector<uint32_t> stamp_;
  std::vector<uint32_t> faces_;        // face count per vertex of the tracked mesh
  std::vector<uint8_t> flag_context_;  // encoding 2: the context of every vs flag of a batch
  uint32_t round_id_ = 0;
  int32_t max_value_ = 0;  // of the grid
  FieldBits field_bits_;
  bool measure_ = false;
  uint8_t encoding_ = kVsplitEncodingGrouped;
  uint8_t batch_encoding_ = kVsplitEncodingGrouped;
  // Encodings 3 and 4's trials (see encode_batch): a loser over kTrialMarginNum / kTrialMarginDen
  // times the winner's size is a clear win; then 1, 3, 7, 15, 16, 16 .. batches skip the trial.
  static constexpr size_t kTrialMarginNum = 21, kTrialMarginDen = 20;
  // Skipping also needs the share of predicted records (in 1/1024) within kMaxShareDrift of
  // the share at the last clear win.
  static constexpr uint32_t kMaxSkippedTrials = 16, kMaxShareDrift = 51;
  uint8_t trial_winner_ = kVsplitEncodingPredicted;
  uint32_t trials_to_skip_ = 0, skipped_last_ = 0, trial_share_ = 0, trials_skipped_ = 0;
  bool trial_skipping_ = true;
  std::vector<uint32_t> corners_, nb_;
  // Pass 1 prefetches the fans of coming splits once the mesh has this many faces.
  static constexpr uint32_t kPrefetchFaces = 32768;
  FanPrefetcher prefetch_;
};

}  // namespace pm
