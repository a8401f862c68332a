#include "client/net/byte_rate.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace pm::net {

Result<uint64_t> parse_byte_rate(const std::string& option, const std::string& text) {
  const Status bad = Status::invalid_argument(
      option + " must be a non-negative number with an optional suffix k, M or G (got '" + text +
      "')");
  if (text.empty() || !(std::isdigit(static_cast<unsigned char>(text[0])) || text[0] == '.')) {
    return bad;
  }
  char* end = nullptr;
  const double number = std::strtod(text.c_str(), &end);
  const std::string suffix(end);
  double scale = 1;
  if (suffix == "k" || suffix == "K") {
    scale = 1e3;
  } else if (suffix == "M") {
    scale = 1e6;
  } else if (suffix == "G") {
    scale = 1e9;
  } else if (!suffix.empty()) {
    return bad;
  }
  const double value = std::round(number * scale);
  if (!std::isfinite(value) || value < 0) return bad;
  if (value > 9007199254740992.0) return Status::invalid_argument(option + " is too large: " + text);
  return uint64_t(value);
}

std::string format_bytes(double bytes) {
  char text[32];
  if (bytes < 1e3) {
    std::snprintf(text, sizeof(text), "%.0f B", bytes);
  } else if (bytes < 1e6) {
    std::snprintf(text, sizeof(text), "%.1f kB", bytes / 1e3);
  } else if (bytes < 1e9) {
    std::snprintf(text, sizeof(text), "%.2f MB", bytes / 1e6);
  } else {
    std::snprintf(text, sizeof(text), "%.2f GB", bytes / 1e9);
  }
  return text;
}

}  // namespace pm::net
