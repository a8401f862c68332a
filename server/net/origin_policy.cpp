#include "server/net/origin_policy.h"

#include <algorithm>

namespace pm {
namespace {

namespace http = boost::beast::http;

char lower(char c) { return c >= 'A' && c <= 'Z' ? char(c - 'A' + 'a') : c; }

bool equal_ignoring_case(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (lower(a[i]) != lower(b[i])) return false;
  }
  return true;
}

// "scheme://host[:port]" as a browser serializes an origin (RFC 6454): a scheme of letters,
// digits, '+', '-', '.'; a host of letters, digits, '-', '.', '_' or a bracketed IPv6
// address; an optional port of 1-5 digits; nothing after it. "null" is the origin of pages
// opened from files and of sandboxed frames.
bool is_origin(std::string_view s) {
  if (s == "null") return true;
  const size_t sep = s.find("://");
  if (sep == std::string_view::npos || sep == 0) return false;
  for (size_t i = 0; i < sep; ++i) {
    const char c = s[i];
    const bool ok = (c >= 'a' && c <= 'z') || (i > 0 && ((c >= '0' && c <= '9') || c == '+' ||
                                                         c == '-' || c == '.'));
    if (!ok) return false;
  }
  std::string_view rest = s.substr(sep + 3);
  std::string_view host = rest;
  std::string_view port;
  if (!rest.empty() && rest[0] == '[') {
    const size_t close = rest.find(']');
    if (close == std::string_view::npos || close < 2) return false;
    for (char c : rest.substr(1, close - 1)) {
      if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f') || c == ':' || c == '.')) return false;
    }
    host = rest.substr(0, close + 1);
    if (close + 1 < rest.size()) {
      if (rest[close + 1] != ':') return false;
      port = rest.substr(close + 2);
      if (port.empty()) return false;
    }
  } else {
    const size_t colon = rest.find(':');
    if (colon != std::string_view::npos) {
      host = rest.substr(0, colon);
      port = rest.substr(colon + 1);
      if (port.empty()) return false;
    }
    if (host.empty()) return false;
    for (char c : host) {
      if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' || c == '.' || c == '_')) {
        return false;
      }
    }
  }
  if (port.size() > 5) return false;
  return std::all_of(port.begin(), port.end(), [](char c) { return c >= '0' && c <= '9'; });
}

}  // namespace

Status parse_origin_policy(std::string_view value, OriginPolicy* policy) {
  const bool word = value == "*" || value == "none";
  if (policy->given && (word || policy->mode != OriginPolicy::Mode::kList)) {
    return Status::invalid_argument("--allow-origin * or none cannot be combined with another "
                                    "--allow-origin (got '" + std::string(value) + "' too)");
  }
  policy->given = true;
  if (word) {
    policy->mode = value == "*" ? OriginPolicy::Mode::kAny : OriginPolicy::Mode::kNone;
    policy->origins.clear();
    return Status::ok();
  }
  policy->mode = OriginPolicy::Mode::kList;
  while (true) {
    const size_t comma = value.find(',');
    std::string_view item = value.substr(0, comma);
    while (!item.empty() && item.front() == ' ') item.remove_prefix(1);
    while (!item.empty() && item.back() == ' ') item.remove_suffix(1);
    std::string origin(item);
    std::transform(origin.begin(), origin.end(), origin.begin(), lower);
    if (!origin.empty() && origin.back() == '/') origin.pop_back();  // a pasted page address
    if (!is_origin(origin)) {
      return Status::invalid_argument(
          "--allow-origin expects *, none or origins such as https://viewer.example.com or "
          "http://localhost:5173, comma-separated (got '" + std::string(item) + "')");
    }
    policy->origins.push_back(std::move(origin));
    if (comma == std::string_view::npos) break;
    value.remove_prefix(comma + 1);
  }
  return Status::ok();
}

bool origin_allowed(const OriginPolicy& policy, std::string_view origin) {
  switch (policy.mode) {
    case OriginPolicy::Mode::kAny:
      return true;
    case OriginPolicy::Mode::kNone:
      return false;
    case OriginPolicy::Mode::kList:
      break;
  }
  return std::any_of(policy.origins.begin(), policy.origins.end(),
                     [origin](const std::string& o) { return equal_ignoring_case(o, origin); });
}

std::vector<std::pair<http::field, std::string>> cors_headers(const OriginPolicy& policy,
                                                              std::string_view origin,
                                                              bool preflight) {
  std::vector<std::pair<http::field, std::string>> h;
  if (policy.mode == OriginPolicy::Mode::kNone) return h;
  if (policy.mode == OriginPolicy::Mode::kAny) {
    // The same answer whatever the origin (or none), so a cache in front may keep one copy.
    h.emplace_back(http::field::access_control_allow_origin, "*");
  } else {
    // The answer depends on the origin: a cache in front must key on it.
    h.emplace_back(http::field::vary, "Origin");
    if (origin.empty() || !origin_allowed(policy, origin)) return h;
    h.emplace_back(http::field::access_control_allow_origin, std::string(origin));
  }
  // What a page may read besides the safelisted headers: the file's range and validator, and
  // why a request was refused.
  h.emplace_back(http::field::access_control_expose_headers,
                 "Accept-Ranges, Content-Range, ETag, Retry-After, WWW-Authenticate");
  if (preflight) {
    h.emplace_back(http::field::access_control_allow_methods, "GET, HEAD");
    h.emplace_back(http::field::access_control_allow_headers,
                   "Authorization, Range, If-None-Match, If-Range");
    h.emplace_back(http::field::access_control_max_age, "600");
  }
  return h;
}

}  // namespace pm
