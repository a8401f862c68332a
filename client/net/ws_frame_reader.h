// Parses the frames a WebSocket server sends (RFC 6455 section 5.2) incrementally, for the
// load client's fast discard reader: bytes arrive in arbitrary slices, a header may be split
// across them and a slice may hold many frames. Data payloads are handed out in place (no copy);
// only control payloads (at most 125 bytes) are gathered, so that on_control sees them whole.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/status.h"

namespace pm::net {

class WsFrameReader {
 public:
  enum class Opcode : uint8_t { kContinuation = 0, kText = 1, kBinary = 2, kClose = 8, kPing = 9, kPong = 10 };

  class Handler {
   public:
    virtual ~Handler() = default;
    // A slice of a data message's payload. `opcode` is the message's (kText or kBinary, also for
    // its continuation frames); `message_done` is true on the slice that ends the message (FIN frame,
    // its last payload byte; a zero-length final frame gives one call with size 0). Return false to
    // stop: feed() then returns right after this slice.
    virtual bool on_data(Opcode opcode, const uint8_t* data, size_t size, bool message_done) = 0;
    // A whole control frame (kClose, kPing or kPong), payload at most 125 bytes. Return false to stop.
    virtual bool on_control(Opcode opcode, const uint8_t* payload, size_t size) = 0;
  };

  // Consumes up to `size` bytes, calling the handler. Returns how many bytes were consumed: `size`,
  // or fewer when a handler returned false (the caller keeps the rest). Fails, and stays failed,
  // on a masked frame, RSV bits, an unknown opcode, a fragmented or over-long control frame, a
  // continuation outside a fragmented message, a new data frame inside one, or a 64-bit length
  // with its top bit set. Non-minimal length encodings are accepted.
  Result<size_t> feed(const uint8_t* data, size_t size, Handler& handler);

  // True between frames (no partial header or payload pending) and outside a fragmented message.
  bool at_message_boundary() const { return have_ == 0 && !in_payload_ && !message_open_; }

  // Forget all state (a new connection).
  void reset() { *this = WsFrameReader(); }

 private:
  static constexpr size_t kMaxControlPayload = 125;

  Status check_first_two_bytes();
  // Hands n bytes (n <= left_) of the current frame's payload on; false if the handler stopped.
  bool deliver(const uint8_t* data, size_t n, Handler& handler);

  uint8_t header_[10] = {};  // 2 bytes, then 0, 2 or 8 length bytes (no mask key: masked is an error)
  size_t have_ = 0;          // header bytes gathered
  size_t need_ = 2;          // header bytes this frame has (known once the first two are in)
  bool in_payload_ = false;  // header done, `left_` payload bytes to go (may be 0 for a moment)
  uint64_t left_ = 0;
  Opcode opcode_ = Opcode::kContinuation;  // of the current frame
  bool fin_ = false;
  bool message_open_ = false;              // a data message has started and not ended
  Opcode message_ = Opcode::kBinary;       // its opcode
  uint8_t control_[kMaxControlPayload] = {};
  size_t control_have_ = 0;
  Status error_;
};

}  // namespace pm::net
