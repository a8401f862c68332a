// Byte counts and rates on the command line ("500k", "1.5M") and in reports.
#pragma once

#include <cstdint>
#include <string>

#include "common/status.h"

namespace pm::net {

// Parses a non-negative decimal number with an optional suffix k (x1000), M (x1e6) or
// G (x1e9), as bytes or bytes/s: "2000", "64k", "1.5M". The result is rounded to the nearest
// integer. Errors name the option and the text: empty, junk, a negative or non-finite number,
// an unknown suffix, or a value over 2^53.
Result<uint64_t> parse_byte_rate(const std::string& option, const std::string& text);

// "812 B", "80.6 kB", "3.20 MB" (powers of 1000, as the parser).
std::string format_bytes(double bytes);

}  // namespace pm::net
