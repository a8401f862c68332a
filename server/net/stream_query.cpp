#include "server/net/stream_query.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>

#include "server/net/model_id.h"

namespace pm {
namespace {

Status bad_parameter(std::string_view name, std::string_view value, const char* why) {
  return Status::invalid_argument("bad query parameter " + std::string(name) + ": '" +
                                  std::string(value.substr(0, 64)) + "' " + why);
}

std::optional<double> parse_decimal_double(std::string_view s) {
  // Unsigned decimals, optionally with an exponent ("0.5", "12", "5e-2", "1.5E3"): no sign,
  // hex, inf or nan. from_chars alone would accept "-1", "inf" and "0x1p3".
  if (s.empty() || s.size() > 32) return std::nullopt;
  size_t i = 0, digits = 0;
  while (i < s.size() && s[i] >= '0' && s[i] <= '9') ++i, ++digits;
  if (i < s.size() && s[i] == '.') {
    ++i;
    while (i < s.size() && s[i] >= '0' && s[i] <= '9') ++i, ++digits;
  }
  if (digits == 0) return std::nullopt;
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
    const size_t exponent_start = i;
    while (i < s.size() && s[i] >= '0' && s[i] <= '9') ++i;
    if (i == exponent_start) return std::nullopt;
  }
  if (i != s.size()) return std::nullopt;
  double v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::optional<uint32_t> parse_hex32(std::string_view s) {
  if (s.size() != 8) return std::nullopt;
  uint32_t v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v, 16);
  if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return v;
}

}  // namespace

std::optional<uint64_t> parse_decimal_u64(std::string_view s) {
  if (s.empty() || s.size() > 20) return std::nullopt;
  for (char c : s) {
    if (c < '0' || c > '9') return std::nullopt;
  }
  uint64_t v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return v;
}

namespace {

// The value of format=1.M as a minor of major 1, capped to this server's (PROTOCOL.md 6.1).
Result<uint16_t> format_minor_of(std::string_view value) {
  // Only major 1 is a format this server streams (a major bump is a new format).
  const std::optional<uint16_t> minor = parse_format_version(value);
  if (!minor) return bad_parameter("format", value, "is not a format version 1.M this server streams");
  return std::min<uint16_t>(*minor, kPmVersionMinor);
}

// Calls visit(name, value) for each name=value pair of the query string, the value
// percent-decoded; stops at the first error (a malformed escape, or the visitor's).
template <class Visit>
Status for_each_parameter(std::string_view query, Visit&& visit) {
  while (!query.empty()) {
    const size_t amp = query.find('&');
    const std::string_view pair = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
    if (pair.empty()) continue;
    const size_t eq = pair.find('=');
    const std::string_view name = pair.substr(0, eq);
    const std::string_view raw = eq == std::string_view::npos ? std::string_view() : pair.substr(eq + 1);
    const std::optional<std::string> decoded = percent_decode(raw);
    if (!decoded) return bad_parameter(name, raw, "has a malformed percent escape");
    PM_RETURN_IF_ERROR(visit(name, std::string_view(*decoded)));
  }
  return Status::ok();
}

}  // namespace

Result<std::optional<uint16_t>> parse_format_query(std::string_view query) {
  std::optional<uint16_t> minor;
  PM_RETURN_IF_ERROR(for_each_parameter(query, [&](std::string_view name, std::string_view value) -> Status {
    if (name != "format") return Status::ok();
    PM_ASSIGN_OR_RETURN(minor, format_minor_of(value));
    return Status::ok();
  }));
  return minor;
}

Result<StreamQuery> parse_stream_query(std::string_view query) {
  StreamQuery q;
  PM_RETURN_IF_ERROR(for_each_parameter(query, [&q](std::string_view name, std::string_view value) -> Status {
    if (name == "max_faces" || name == "max_bytes" || name == "rate") {
      const std::optional<uint64_t> v = parse_decimal_u64(value);
      if (!v) return bad_parameter(name, value, "is not a decimal number");
      if (name == "max_faces") q.limits.max_faces = *v;
      if (name == "max_bytes") q.limits.max_bytes = *v;
      if (name == "rate") q.rate = *v;
    } else if (name == "max_error") {
      const std::optional<double> v = parse_decimal_double(value);
      if (!v) return bad_parameter(name, value, "is not a decimal number");
      q.limits.max_error = *v;
    } else if (name == "from_batch") {
      const std::optional<uint64_t> v = parse_decimal_u64(value);
      if (!v || *v > std::numeric_limits<uint32_t>::max()) {
        return bad_parameter(name, value, "is not a batch number");
      }
      q.from_batch = uint32_t(*v);
    } else if (name == "checksum") {
      const std::optional<uint32_t> v = parse_hex32(value);
      if (!v) return bad_parameter(name, value, "is not 8 hex digits");
      q.checksum = *v;
    } else if (name == "token") {
      q.token = std::string(value);
    } else if (name == "format") {
      PM_ASSIGN_OR_RETURN(q.format_minor, format_minor_of(value));
    } else if (name == "keep_open") {
      if (value != "0" && value != "1") return bad_parameter(name, value, "is not 0 or 1");
      q.keep_open = value == "1";
    }
    return Status::ok();
  }));
  if (q.from_batch && !q.checksum) {
    return Status::invalid_argument("bad query parameter from_batch: a resume needs checksum");
  }
  return q;
}

ResumeRefusal check_resume(const StreamQuery& q, uint32_t finest_checksum, uint32_t batch_count) {
  if (!q.from_batch) return ResumeRefusal::kNone;
  if (!q.checksum || *q.checksum != finest_checksum) return ResumeRefusal::kChecksumMismatch;
  if (*q.from_batch > batch_count) return ResumeRefusal::kBeyondLastBatch;
  return ResumeRefusal::kNone;
}

}  // namespace pm
