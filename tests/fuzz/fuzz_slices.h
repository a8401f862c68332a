// What the fuzzers that feed a parser in pieces share: a small deterministic generator (the
// pieces depend only on the input) and the four ways of cutting the input, chosen by bits 0-1
// of the control byte.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>

namespace pm::fuzz {

struct XorShift {
  uint32_t state;
  uint32_t next() {
    state ^= state << 13;
    state ^= state >> 17;
    state ^= state << 5;
    return state;
  }
};

enum class FeedMode { kOneShot, kBytewise, kRandomSlices, kTinySlices };

// The size of the next piece, at most `left` (> 0).
inline size_t next_slice(FeedMode mode, XorShift& rng, size_t left) {
  size_t n = left;
  switch (mode) {
    case FeedMode::kOneShot:
      break;
    case FeedMode::kBytewise:
      n = 1;
      break;
    case FeedMode::kRandomSlices:
      // Log-uniform sizes up to 64 KiB: most pieces split a chunk or a frame somewhere.
      n = 1 + rng.next() % (size_t(1) << (rng.next() % 17));
      break;
    case FeedMode::kTinySlices:
      n = 1 + rng.next() % 13;
      break;
  }
  return std::min(n, left);
}

}  // namespace pm::fuzz
