#include "client/lib/streaming_mesh.h"

#include <algorithm>
#include <string>
#include <utility>

#include "proto/pm_format.h"

namespace pm {

StreamingMesh::StreamingMesh(const DecodeOptions& options) : decoder_(options) {
  lod_faces_.push_back(0);  // keeps lod_table() consistent before the base mesh
}

Status StreamingMesh::fail(Status status) {
  if (error_.is_ok()) error_ = status;
  return status;
}

LodTable StreamingMesh::lod_table() const {
  LodTable t;
  if (header_) {
    t.base_vertices = header_->base_vertices;
    t.base_error_model = header_->base_error_model;
  }
  t.faces = lod_faces_;
  t.vsplits = splits_;
  return t;
}

Status StreamingMesh::feed(const uint8_t* data, size_t size) {
  if (!error_.is_ok()) return error_;
  const Status st = decoder_.feed(data, size);
  // Events of the chunks completed before an error are valid: apply them first.
  while (std::optional<PmEvent> event = decoder_.next_event()) {
    PM_RETURN_IF_ERROR(push(std::move(*event)));
  }
  if (!st.is_ok()) return fail(st);
  return Status::ok();
}

Status StreamingMesh::finish() {
  if (!error_.is_ok()) return error_;
  const Status st = decoder_.finish();
  while (std::optional<PmEvent> event = decoder_.next_event()) {
    PM_RETURN_IF_ERROR(push(std::move(*event)));
  }
  if (!st.is_ok()) return fail(st);
  return Status::ok();
}

Status StreamingMesh::push(PmEvent event) {
  if (!error_.is_ok()) return error_;
  if (complete_) return fail(Status::parse_error("stream: an event after DONE"));
  switch (event.index()) {
    case 0:
      return on_header(std::get<PmHeader>(std::move(event)));
    case 1:
      return on_base(std::get<QuantizedMesh>(std::move(event)));
    case 2:
      return on_batch(std::get<VsplitBatch>(std::move(event)));
    default:
      if (!has_base_) return fail(Status::parse_error("stream: DONE before the base mesh"));
      if (splits_.size() != header_->vsplit_count) {
        return fail(Status::parse_error("stream: DONE after " + std::to_string(splits_.size()) +
                                        " of " + std::to_string(header_->vsplit_count) +
                                        " vertex splits"));
      }
      complete_ = true;
      return Status::ok();
  }
}

Status StreamingMesh::on_header(PmHeader header) {
  if (header_) return fail(Status::parse_error("stream: a second header"));
  if (Status st = check_header(header); !st.is_ok()) return fail(st.with_context("header"));
  header_ = std::move(header);
  return Status::ok();
}

Status StreamingMesh::on_base(QuantizedMesh base) {
  if (!header_) return fail(Status::parse_error("stream: base mesh before the header"));
  if (has_base_) return fail(Status::parse_error("stream: a second base mesh"));
  if (Status st = check_base_mesh(base, *header_); !st.is_ok()) {
    return fail(st.with_context("base mesh"));
  }
  if (Status st = render_.reset(base, header_->quantizer); !st.is_ok()) {
    return fail(st.with_context("base mesh"));
  }
  has_base_ = true;
  lod_faces_.assign(1, base.face_count());
  return Status::ok();
}

Status StreamingMesh::on_batch(VsplitBatch batch) {
  if (!has_base_) return fail(Status::parse_error("stream: vertex splits before the base mesh"));
  const size_t first = splits_.size(), count = batch.vsplits.size();
  const std::string where = "batch " + std::to_string(batch_starts_.size()) + " (splits " +
                            std::to_string(batch.first_index) + ".." +
                            std::to_string(uint64_t(batch.first_index) + count) + ")";
  if (batch.first_index != first) {
    return fail(Status::parse_error(where + ": expected the batch starting at split " +
                                    std::to_string(first)));
  }
  if (count == 0 || count > header_->vsplit_count - first) {
    return fail(Status::parse_error(where + ": " + std::to_string(count) +
                                    " splits, the header announces " +
                                    std::to_string(header_->vsplit_count) + " in all"));
  }
  uint64_t faces = lod_faces_.back();
  batch_starts_.push_back(uint32_t(first));
  // Geometric growth: reserving exactly first + count would reallocate (and copy every split
  // received so far) on each batch, quadratic in the stream (12 s of a 14 s feed of knot-1m).
  if (splits_.capacity() < first + count) {
    splits_.reserve(std::max(2 * splits_.capacity(), first + count));
  }
  if (lod_faces_.capacity() < first + count + 1) {
    lod_faces_.reserve(std::max(2 * lod_faces_.capacity(), first + count + 1));
  }
  for (const VertexSplit& s : batch.vsplits) {
    splits_.push_back(s);
    faces += s.face_count();
    lod_faces_.push_back(uint32_t(faces));
  }
  if (faces != batch.faces_after || header_->base_vertices + splits_.size() != batch.vertices_after) {
    const Status st = Status::parse_error(where + ": the batch says " +
                                          std::to_string(batch.vertices_after) + " vertices and " +
                                          std::to_string(batch.faces_after) +
                                          " faces after it, its splits make " +
                                          std::to_string(header_->base_vertices + splits_.size()) +
                                          " and " + std::to_string(faces));
    drop_from(batch_starts_.size() - 1);
    return fail(st);
  }
  return apply_target();
}

void StreamingMesh::drop_from(size_t batch) {
  const size_t first = batch_starts_[batch];
  splits_.resize(first);
  lod_faces_.resize(first + 1);
  batch_starts_.resize(batch);
  verified_ = std::min(verified_, first);
}

Status StreamingMesh::move_to(size_t n) {
  n = std::min(n, splits_.size());
  if (lod() > n) {
    const std::span<const VertexSplit> undo(splits_.data() + n, lod() - n);
    if (Status st = render_.coarsen(undo, nullptr); !st.is_ok()) {
      return fail(Status::internal("coarsen to LOD " + std::to_string(lod() - 1) + ": " +
                                   st.message()));
    }
  }
  if (lod() < n) {
    const size_t from = lod();
    const Status st =
        render_.refine(std::span<const VertexSplit>(splits_).subspan(from, n - from), nullptr);
    verified_ = std::max(verified_, lod());
    if (st.is_ok()) return Status::ok();
    const size_t k = lod();
    // A split that does not fit the mesh (only ones never applied before can fail): drop its
    // whole batch and what follows, and go back to where that batch started.
    const size_t batch = size_t(std::upper_bound(batch_starts_.begin(), batch_starts_.end(),
                                                 uint32_t(k)) - batch_starts_.begin()) - 1;
    const size_t start = batch_starts_[batch];
    const std::string where = "batch " + std::to_string(batch) + " (splits " +
                              std::to_string(start) + ".." +
                              std::to_string(batch + 1 < batch_starts_.size()
                                                 ? size_t(batch_starts_[batch + 1])
                                                 : splits_.size()) + ")";
    const std::span<const VertexSplit> undo(splits_.data() + start, lod() - start);
    if (Status back = render_.coarsen(undo, nullptr); !back.is_ok()) {
      return fail(Status::internal("undoing " + where + ": " + back.message()));
    }
    drop_from(batch);
    return fail(st.with_context(where + " refused, mesh kept at LOD " + std::to_string(start)));
  }
  return Status::ok();
}

Status StreamingMesh::apply_target() { return move_to(choose(target_).vsplits); }

Status StreamingMesh::set_target(const LodTarget& target) {
  target_ = target;
  if (!has_base_) return Status::ok();
  return apply_target();
}

Status StreamingMesh::go_to_lod(size_t n) {
  if (!has_base_) return Status::invalid_argument("go to LOD " + std::to_string(n) + ": no mesh yet");
  if (n > splits_.size()) {
    return Status::invalid_argument("go to LOD " + std::to_string(n) + ": only " +
                                    std::to_string(splits_.size()) + " splits received");
  }
  target_ = LodTarget{LodTarget::Kind::kMaxVertices, uint64_t(header_->base_vertices) + n, 0};
  return move_to(n);
}

Result<Geomorph> StreamingMesh::geomorph(size_t i, size_t j) {
  if (i > j) {
    return Status::invalid_argument("geomorph from LOD " + std::to_string(i) + " to " +
                                    std::to_string(j) + ": the first must be the coarser");
  }
  if (!has_base_ || j > splits_.size()) return go_to_lod(j);  // its error
  // Check the splits up to j first, so that the logged pass below cannot fail halfway.
  if (j > verified_) PM_RETURN_IF_ERROR(move_to(j));
  PM_RETURN_IF_ERROR(go_to_lod(i));
  render_.begin_touch_log();
  const Status st = move_to(j);
  std::vector<VertexState> log = render_.end_touch_log();
  PM_RETURN_IF_ERROR(st);
  target_.count = uint64_t(header_->base_vertices) + j;  // stay at j
  return Geomorph::build(render_, std::span<const VertexSplit>(splits_).subspan(i, j - i),
                         std::move(log));
}

Result<TimedGeomorph> StreamingMesh::refine_and_morph(size_t j, double duration_ms, double now_ms,
                                                      MorphRamp ramp) {
  const size_t from = lod();
  if (j <= from) {
    PM_RETURN_IF_ERROR(go_to_lod(j));
    return TimedGeomorph{{}, {}, lod()};
  }
  PM_ASSIGN_OR_RETURN(Geomorph morph, geomorph(from, j));
  return TimedGeomorph{std::move(morph), MorphClock(now_ms, duration_ms, ramp), j};
}

Result<TimedGeomorph> StreamingMesh::coarsen_and_morph(size_t i, double duration_ms, double now_ms,
                                                       MorphRamp ramp) {
  const size_t from = lod();
  if (i >= from) {
    PM_RETURN_IF_ERROR(go_to_lod(i));
    return TimedGeomorph{{}, {}, lod()};
  }
  // The same geomorph as refining from i to the current LOD, played backwards.
  PM_ASSIGN_OR_RETURN(Geomorph morph, geomorph(i, from));
  return TimedGeomorph{std::move(morph), MorphClock(now_ms, duration_ms, ramp, /*backwards=*/true),
                       i};
}

const ChangeSet& StreamingMesh::take_changes() {
  render_.take_changes(&changes_);
  return changes_;
}

}  // namespace pm
