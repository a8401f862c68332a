// The HTTP Range header (RFC 7233), single byte ranges only.
#pragma once

#include <cstdint>
#include <string_view>

namespace pm {

struct ByteRange {
  enum class Kind {
    kWhole,          // no Range, a malformed one or several ranges: send the whole body (200)
    kPartial,        // send [first, last] (206)
    kUnsatisfiable,  // the range lies outside the body (416)
  };
  Kind kind = Kind::kWhole;
  uint64_t first = 0;  // kPartial: first and last byte, inclusive
  uint64_t last = 0;
};

// Interprets `header` ("bytes=0-99", "bytes=100-", "bytes=-50") for a body of `size` bytes.
// A last byte past the end is clamped; a malformed header or a list of ranges gives kWhole
// (RFC 7233 lets a server ignore what it does not support); a first byte at or past the end,
// or a suffix of length 0, gives kUnsatisfiable.
ByteRange parse_byte_range(std::string_view header, uint64_t size);

}  // namespace pm
