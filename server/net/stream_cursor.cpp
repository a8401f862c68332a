#include "server/net/stream_cursor.h"

#include <algorithm>

namespace pm {

StreamCursor::StreamCursor(std::shared_ptr<const Model> model,
                           std::optional<uint32_t> from_batch, StreamLimits limits)
    : model_(std::move(model)), limits_(limits) {
  if (from_batch) {
    resumed_ = true;
    next_unit_ = model_->batch_unit(std::min(*from_batch, model_->header.batch_count));
  }
}

bool StreamCursor::fits(uint64_t size) const {
  return !limits_.max_bytes || bytes_sent_ + size <= *limits_.max_bytes;
}

uint64_t frame_budget(uint64_t max_frame_bytes, uint64_t rate, uint64_t bytes_sent,
                      uint64_t opening_bytes, uint64_t link_bytes) {
  if (max_frame_bytes == 0) return 0;
  uint64_t budget = std::min(max_frame_bytes, std::max({bytes_sent, opening_bytes, link_bytes}));
  if (rate > 0) budget = std::min(budget, rate / 10);
  return budget;
}

StreamCursor::Next StreamCursor::next(StreamFrame* frame, uint64_t budget) const {
  const Model& m = *model_;
  if (next_unit_ >= m.units()) return Next::kComplete;
  if (limit_hit_) return Next::kLimit;
  StreamFrame f;
  f.first_unit = next_unit_;
  f.end_unit = next_unit_ + 1;
  const uint32_t done = m.done_unit();
  // Take whole units while they fit the budget (and max_bytes); a batch that meets a stop limit
  // is the last unit. Signature + HEAD take at most BASE along, so that the base mesh is on the
  // wire after one write while the first batches still come in small frames.
  const auto size_to = [&](uint32_t end) { return m.unit_begin[end] - m.unit_begin[f.first_unit]; };
  const auto is_batch = [&](uint32_t unit) { return unit >= 2 && unit < done; };
  const uint32_t end_limit = f.first_unit == 0 ? 2 : m.units();
  while (f.end_unit < end_limit && size_to(f.end_unit + 1) <= budget &&
         fits(size_to(f.end_unit + 1))) {
    const uint32_t last = f.end_unit - 1;
    if (is_batch(last) && batch_meets_limits(last - 2)) break;
    ++f.end_unit;
  }
  // The last batch carries DONE along when both fit, whatever the budget.
  if (f.end_unit == done && is_batch(done - 1) && fits(size_to(done + 1))) f.end_unit = done + 1;
  f.data = m.unit_data(f.first_unit);
  f.size = m.unit_begin[f.end_unit] - m.unit_begin[f.first_unit];
  // Signature, HEAD and BASE always go; max_bytes only stops VSPL and DONE.
  if (f.first_unit >= 2 && !fits(f.size)) return Next::kLimit;
  *frame = f;
  return Next::kFrame;
}

bool StreamCursor::batch_meets_limits(uint32_t batch) const {
  const BatchInfo& b = model_->batches[batch];
  if (limits_.max_faces && b.faces_after >= *limits_.max_faces) return true;
  if (limits_.max_error && double(b.error_model_after) <= *limits_.max_error) return true;
  return false;
}

void StreamCursor::sent(const StreamFrame& frame) {
  const Model& m = *model_;
  bytes_sent_ += frame.size;
  for (uint32_t u = frame.first_unit; u < frame.end_unit; ++u) {
    if (u >= 2 && u < m.done_unit()) {
      ++batches_sent_;
      if (batch_meets_limits(u - 2)) limit_hit_ = true;
    }
  }
  next_unit_ = frame.end_unit;
}

void StreamCursor::update_limits(const StreamLimits& limits) {
  if (limits.max_faces) limits_.max_faces = limits.max_faces;
  if (limits.max_error) limits_.max_error = limits.max_error;
  if (limits.max_bytes) limits_.max_bytes = limits.max_bytes;
  // The last batch this session sent is the unit before next_unit_ (DONE not sent yet).
  const uint32_t last = next_unit_ - 1;
  if (batches_sent_ > 0 && next_unit_ < model_->units() && last >= 2 &&
      batch_meets_limits(last - 2)) {
    limit_hit_ = true;
  }
}

uint32_t StreamCursor::next_batch() const {
  if (next_unit_ < 2) return 0;
  return std::min(next_unit_ - 2, model_->header.batch_count);
}

}  // namespace pm
