// libFuzzer target for the load client's WebSocket frame parser (client/net/ws_frame_reader.h),
// which reads whatever a server sends.
//
// Input: byte 0 is a control byte, the rest is the byte stream from the server.
//   bits 0-1: how the stream is fed (one shot, a byte at a time, random slices, 1-13 bytes);
//   bits 2-4: the handler stops (returns false) every k-th call (k = value + 1; 8: never), and
//             the driver feeds the bytes not consumed again.
// Findings are crashes, sanitizer reports, leaks and timeouts, and broken cross-checks (abort
// with a message): whatever the slices and stops, the reader reports the same messages,
// control frames and outcome as the one-shot feed; it consumes every byte it is given unless
// the handler stopped it or the stream failed; a failed reader stays failed.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "client/net/ws_frame_reader.h"
#include "fuzz/fuzz_slices.h"

namespace pm::net {
namespace {

constexpr size_t kMaxInputSize = 1 << 20;

[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "ws_frames_fuzzer: %s\n", what);
  std::abort();
}

// What the reader reported: each data message whole (its slices joined), each control frame.
struct Events : WsFrameReader::Handler {
  std::vector<std::string> log;  // "d<opcode>:" + payload, or "c<opcode>:" + payload
  std::string message;           // the data message being gathered
  bool open = false;
  uint32_t calls = 0, stop_every = 0;  // 0: never stop

  bool stop_now() { return stop_every != 0 && ++calls % stop_every == 0; }

  bool on_data(WsFrameReader::Opcode opcode, const uint8_t* data, size_t size, bool done) override {
    if (opcode != WsFrameReader::Opcode::kText && opcode != WsFrameReader::Opcode::kBinary) {
      fail("on_data with an opcode that is not text or binary");
    }
    if (size > 0 && data == nullptr) fail("on_data with bytes but no pointer");
    if (!open) message = "d" + std::to_string(int(opcode)) + ":";
    open = !done;
    message.append(reinterpret_cast<const char*>(data), size);
    if (done) log.push_back(message);
    return !stop_now();
  }

  bool on_control(WsFrameReader::Opcode opcode, const uint8_t* payload, size_t size) override {
    if (size > 125) fail("a control payload over 125 bytes");
    log.push_back("c" + std::to_string(int(opcode)) + ":" +
                  std::string(reinterpret_cast<const char*>(payload), size));
    return !stop_now();
  }
};

struct Outcome {
  std::vector<std::string> log;
  bool failed = false;
  bool at_boundary = false;
};

Outcome run(const uint8_t* data, size_t size, fuzz::FeedMode mode, uint32_t stop_every, uint32_t seed) {
  WsFrameReader reader;
  Events events;
  events.stop_every = stop_every;
  fuzz::XorShift rng{seed | 1};
  Outcome out;
  size_t pos = 0;
  while (pos < size) {
    const size_t n = fuzz::next_slice(mode, rng, size - pos);
    // Fed again from where it stopped until the slice is consumed (a handler stop consumes
    // less), as the load client's reader does.
    size_t done = 0;
    while (done < n) {
      const Result<size_t> r = reader.feed(data + pos + done, n - done, events);
      if (!r.is_ok()) {
        out.failed = true;
        // Failed for good: the next feed fails too, and consumes nothing.
        if (reader.feed(data, size, events).is_ok()) fail("a failed reader accepted more bytes");
        out.log = events.log;
        return out;
      }
      if (*r > n - done) fail("feed consumed more bytes than it was given");
      if (*r < n - done && events.stop_every == 0) fail("feed stopped without a handler stop");
      if (*r == 0 && events.stop_every == 0) fail("feed made no progress");
      done += *r;
    }
    pos += n;
  }
  out.at_boundary = reader.at_message_boundary();
  out.log = events.log;
  return out;
}

}  // namespace
}  // namespace pm::net

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1 || size > pm::net::kMaxInputSize) return -1;
  // Own copy of exactly the stream bytes, so ASan catches any read past the end.
  const std::vector<uint8_t> stream(data + 1, data + size);
  const auto mode = pm::fuzz::FeedMode(data[0] & 3);
  const uint32_t k = (data[0] >> 2) & 7;
  const uint32_t stop_every = k == 7 ? 0 : k + 1;
  const uint32_t seed = uint32_t(size) * 2654435761u ^ data[0];
  const pm::net::Outcome whole =
      pm::net::run(stream.data(), stream.size(), pm::fuzz::FeedMode::kOneShot, 0, seed);
  const pm::net::Outcome sliced = pm::net::run(stream.data(), stream.size(), mode, stop_every, seed);
  if (whole.failed != sliced.failed) pm::net::fail("slices change whether the stream fails");
  if (whole.log != sliced.log) pm::net::fail("slices change the messages reported");
  if (!whole.failed && whole.at_boundary != sliced.at_boundary) {
    pm::net::fail("slices change whether the stream ends on a message boundary");
  }
  return 0;
}
