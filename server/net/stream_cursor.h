// What a stream sends next: the frame plan of proto/PROTOCOL.md section 6 over a model's
// units (model.h), with the stop limits. Pure logic, no socket: ws_session.cpp asks it for a
// frame, writes it, and reports it sent.
//
// Frames (one unit each): signature + HEAD, then BASE, then one VSPL per frame, DONE in the same frame as the
// last batch (in a frame of its own on a resume from the last batch, or when max_bytes leaves
// room for the batch only). With a frame budget, a frame also takes the whole units after its
// first one while the frame stays within the budget (signature + HEAD: BASE at most): fewer,
// larger writes for fast links.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>

#include "server/net/model.h"
#include "server/net/stream_query.h"

namespace pm {

struct StreamFrame {
  uint32_t first_unit = 0;
  uint32_t end_unit = 0;  // exclusive
  const uint8_t* data = nullptr;
  uint64_t size = 0;
};

// The frame budget of the next frame: 0 (one unit) when coalescing is off (max_frame_bytes 0);
// otherwise at most max_frame_bytes and at most the larger of what the stream has sent so far
// and `link_bytes`, what the connection carries in a few milliseconds (ws_session.cpp:
// link_bytes). So on a slow link the first frames stay small and a client that decodes whole
// frames never lags far behind the bytes it holds, while a fast link gets few large writes at
// once. Under a rate cap also at most a tenth of a second's worth, so pacing stays even.
// `opening_bytes` (signature, HEAD and BASE) counts as sent already: the first frame carries
// them together, so the base mesh is on the wire after one write, not two.
uint64_t frame_budget(uint64_t max_frame_bytes, uint64_t rate, uint64_t bytes_sent,
                      uint64_t opening_bytes, uint64_t link_bytes = 0);

class StreamCursor {
 public:
  enum class Next { kFrame, kComplete, kLimit };

  // from_batch: none for a whole stream, K for a resume (only VSPL K.. and DONE are sent; K may
  // be 0: a client that has the base but no batch). Precondition: K <= batch_count.
  StreamCursor(std::shared_ptr<const Model> model, std::optional<uint32_t> from_batch,
               StreamLimits limits);

  // kFrame and *frame: what to send now. kComplete: DONE was sent. kLimit: a limit stops the
  // stream before the next unit. `budget`: how many bytes the frame may hold in all; its first
  // unit goes whatever its size, and a limit that the frame's batches reach ends the frame.
  Next next(StreamFrame* frame, uint64_t budget = 0) const;
  // The frame from next() was written.
  void sent(const StreamFrame& frame);

  // Replaces the limits that are set in `limits` (the others stay); a new max_faces or
  // max_error that the last batch sent already meets stops the stream before the next one.
  void update_limits(const StreamLimits& limits);

  uint64_t bytes_sent() const { return bytes_sent_; }
  uint32_t batches_sent() const { return batches_sent_; }
  // The first batch not sent: what a later from_batch would ask for.
  uint32_t next_batch() const;
  bool resumed() const { return resumed_; }
  bool has_limits() const {
    return limits_.max_faces || limits_.max_error || limits_.max_bytes;
  }
  const Model& model() const { return *model_; }

 private:
  bool batch_meets_limits(uint32_t batch) const;
  bool fits(uint64_t size) const;

  std::shared_ptr<const Model> model_;
  StreamLimits limits_;
  uint32_t next_unit_ = 0;
  bool resumed_ = false;
  bool limit_hit_ = false;
  uint64_t bytes_sent_ = 0;
  uint32_t batches_sent_ = 0;
};

}  // namespace pm
