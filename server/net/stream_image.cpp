#include "server/net/stream_image.h"

#include <algorithm>
#include <nlohmann/json.hpp>

#include "server/net/model.h"
#include "server/net/stream_cursor.h"

namespace pm {

uint64_t StreamImage::boundary_after(uint64_t offset) const {
  const auto it = std::lower_bound(frames.begin(), frames.end(), offset,
                                   [](const Frame& f, uint64_t o) { return f.image_end < o; });
  return it == frames.end() ? size() : it->image_end;
}

std::string stream_end_text(const char* reason, uint64_t bytes_sent, uint32_t batches_sent,
                            uint32_t next_batch) {
  return nlohmann::json{{"type", "end"},
                        {"reason", reason},
                        {"bytes_sent", bytes_sent},
                        {"batches_sent", batches_sent},
                        {"next_batch", next_batch}}
      .dump();
}

void append_ws_frame_header(std::vector<uint8_t>& out, bool text, uint64_t size) {
  out.push_back(text ? 0x81 : 0x82);  // FIN + opcode
  if (size < 126) {
    out.push_back(uint8_t(size));
  } else if (size <= 0xffff) {
    out.push_back(126);
    out.push_back(uint8_t(size >> 8));
    out.push_back(uint8_t(size));
  } else {
    out.push_back(127);
    for (int shift = 56; shift >= 0; shift -= 8) out.push_back(uint8_t(size >> shift));
  }
}

std::shared_ptr<const StreamImage> build_stream_image(const std::shared_ptr<const Model>& model,
                                                      uint64_t max_frame_bytes,
                                                      const std::string& spool_dir) {
  auto image = std::make_shared<StreamImage>();
  image->max_frame_bytes = max_frame_bytes;
  std::vector<uint8_t> bytes;
  bytes.reserve(model->bytes.size() + 16 * (model->units() + 1) + 128);
  StreamCursor cursor(model, std::nullopt, StreamLimits{});
  const uint64_t opening = model->unit_begin[model->batch_unit(0)];
  StreamFrame frame;
  // A link that delivers a whole frame in frame_time: every frame after the opening one as
  // large as max_frame_bytes allows.
  while (cursor.next(&frame, frame_budget(max_frame_bytes, 0, cursor.bytes_sent(), opening,
                                          max_frame_bytes)) ==
         StreamCursor::Next::kFrame) {
    append_ws_frame_header(bytes, false, frame.size);
    bytes.insert(bytes.end(), frame.data, frame.data + frame.size);
    image->frames.push_back({frame.first_unit, frame.end_unit, frame.size, bytes.size()});
    cursor.sent(frame);
  }
  const std::string end = stream_end_text("complete", cursor.bytes_sent(), cursor.batches_sent(),
                                          cursor.next_batch());
  append_ws_frame_header(bytes, true, end.size());
  bytes.insert(bytes.end(), end.begin(), end.end());
  image->bytes = ModelBytes::adopt(std::move(bytes), spool_dir);
  if (!image->bytes.has_file()) return nullptr;
  return image;
}

}  // namespace pm
