#include "client/net/ws_frame_reader.h"

#include <algorithm>
#include <cstring>
#include <string>

namespace pm::net {

namespace {

bool is_control(WsFrameReader::Opcode op) { return static_cast<uint8_t>(op) >= 8; }

}  // namespace

// Checks what the first two bytes alone decide, so a bad frame fails before its length arrives.
Status WsFrameReader::check_first_two_bytes() {
  const uint8_t op = header_[0] & 0x0f;
  const uint8_t len7 = header_[1] & 0x7f;
  fin_ = (header_[0] & 0x80) != 0;
  // A server must not mask (RFC 6455 5.1); we negotiate no extension, so RSV bits mean nothing.
  if (header_[1] & 0x80) return Status::parse_error("WebSocket: masked frame from the server");
  if (header_[0] & 0x70) {
    return Status::parse_error("WebSocket: RSV bits set in a frame header (no extension was negotiated)");
  }
  if (op > 2 && (op < 8 || op > 10)) return Status::parse_error("WebSocket: unknown opcode " + std::to_string(op));
  opcode_ = static_cast<Opcode>(op);
  if (is_control(opcode_)) {
    if (!fin_) return Status::parse_error("WebSocket: fragmented control frame (opcode " + std::to_string(op) + ")");
    if (len7 > kMaxControlPayload) {
      return Status::parse_error("WebSocket: control frame (opcode " + std::to_string(op) +
                                 ") longer than 125 bytes");
    }
  } else if (opcode_ == Opcode::kContinuation) {
    if (!message_open_) return Status::parse_error("WebSocket: continuation frame outside a fragmented message");
  } else {
    if (message_open_) {
      return Status::parse_error("WebSocket: new data frame (opcode " + std::to_string(op) +
                                 ") while a fragmented message is open");
    }
    message_ = opcode_;
    message_open_ = true;  // until the payload of its FIN frame ends
  }
  need_ = len7 == 126 ? 4 : len7 == 127 ? 10 : 2;
  return Status::ok();
}

bool WsFrameReader::deliver(const uint8_t* data, size_t n, Handler& handler) {
  left_ -= n;
  const bool frame_done = left_ == 0;
  if (frame_done) in_payload_ = false;
  if (is_control(opcode_)) {
    // Control frames may be split across feed() calls too: gather, then report once.
    if (n > 0) std::memcpy(control_ + control_have_, data, n);
    control_have_ += n;
    return !frame_done || handler.on_control(opcode_, control_, control_have_);
  }
  const bool message_done = frame_done && fin_;
  if (message_done) message_open_ = false;
  // An empty slice says nothing unless it ends the message.
  if (n == 0 && !message_done) return true;
  return handler.on_data(message_, data, n, message_done);
}

Result<size_t> WsFrameReader::feed(const uint8_t* data, size_t size, Handler& handler) {
  if (!error_) return error_;
  size_t i = 0;
  while (i < size) {
    if (in_payload_) {
      const size_t n = size_t(std::min<uint64_t>(left_, size - i));
      const bool go = deliver(data + i, n, handler);
      i += n;
      if (!go) return i;
      continue;
    }
    const size_t take = std::min(need_ - have_, size - i);
    std::memcpy(header_ + have_, data + i, take);
    have_ += take;
    i += take;
    // have_ is 2 exactly once per frame: right after the first two bytes.
    if (have_ == 2) {
      error_ = check_first_two_bytes();
      if (!error_) return error_;
    }
    if (have_ < need_) continue;  // the slice ended inside the header
    uint64_t length = header_[1] & 0x7f;
    if (need_ > 2) {
      length = 0;  // big-endian; non-minimal encodings are accepted
      for (size_t k = 2; k < need_; ++k) length = length << 8 | header_[k];
      if (length >> 63) {
        error_ = Status::parse_error("WebSocket: 64-bit payload length with the top bit set");
        return error_;
      }
    }
    have_ = 0;
    need_ = 2;
    in_payload_ = true;
    left_ = length;
    control_have_ = 0;
    // An empty payload ends the frame now, not when (if ever) more bytes arrive.
    if (length == 0 && !deliver(nullptr, 0, handler)) return i;
  }
  return i;
}

}  // namespace pm::net
