// The whole stream of a model as it goes on the wire to a fast link when nothing shapes it (no
// resume, no limits, no rate cap): every binary frame of the session's frame plan with its
// WebSocket header, then the end message's text frame. Server frames are not masked, so these bytes are
// the same for every such stream; they live in a file (model_bytes.h) and a session
// sends them with one sendfile(2) after its hello (zero_copy_stream.h: arm_tail), where frame
// by frame it would take a write, a handler and a header per frame.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "server/net/model_bytes.h"

namespace pm {

struct Model;

struct StreamImage {
  // One binary frame: units [first_unit, end_unit) of the model, ending at image_end.
  struct Frame {
    uint32_t first_unit = 0;
    uint32_t end_unit = 0;
    uint64_t payload = 0;    // stream bytes (the frame's payload size)
    uint64_t image_end = 0;  // offset in `bytes` just past the frame
  };
  ModelBytes bytes;
  std::vector<Frame> frames;
  uint64_t max_frame_bytes = 0;  // the frame plan's (ServerOptions::max_frame_bytes)

  // Offsets in `bytes` where a session may stop: the end of each frame (the end message ends
  // the image).
  uint64_t boundary_after(uint64_t offset) const;
  uint64_t size() const { return bytes.size(); }
};

// The frame plan of StreamCursor for a whole stream at no rate on a link that carries a whole
// frame in frame_time (frame_budget with a link estimate of max_frame_bytes: after the opening
// frame, frames of up to max_frame_bytes), framed, in a file as ModelBytes::adopt places it
// (`spool_dir`). Null when the kernel gives no file for it.
std::shared_ptr<const StreamImage> build_stream_image(const std::shared_ptr<const Model>& model,
                                                      uint64_t max_frame_bytes,
                                                      const std::string& spool_dir = {});

// The end message (PROTOCOL.md 6.4) as the session writes it; the image holds the one of a
// complete stream.
std::string stream_end_text(const char* reason, uint64_t bytes_sent, uint32_t batches_sent,
                            uint32_t next_batch);

// Appends an unmasked WebSocket frame header (FIN set; text or binary) for `size` payload bytes.
void append_ws_frame_header(std::vector<uint8_t>& out, bool text, uint64_t size);

}  // namespace pm
