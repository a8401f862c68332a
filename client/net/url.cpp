#include "client/net/url.h"

#include <cctype>
#include <algorithm>
#include <charconv>
#include <vector>

namespace pm::net {
namespace {

bool is_host_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
         c == '.' || c == '_';
}

Status url_error(const std::string& url, const std::string& what) {
  return Status::invalid_argument("bad URL '" + url + "': " + what);
}

}  // namespace

bool is_valid_model_id(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  for (size_t i = 0; i < id.size(); ++i) {
    const char c = id[i];
    const bool word = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                      (c >= '0' && c <= '9') || c == '_' || c == '-';
    if (word) continue;
    if (c != '.' || i == 0 || i + 1 == id.size() || id[i - 1] == '.') return false;
  }
  return true;
}

namespace {

// parse_stream_url; with need_model false, any last path segment (a redirect's target).
Result<StreamUrl> parse_url(const std::string& text, bool need_model) {
  StreamUrl url;
  const size_t scheme_end = text.find("://");
  if (scheme_end == std::string::npos) {
    return url_error(text, "no scheme (expected ws://, wss://, http:// or https://)");
  }
  std::string scheme = text.substr(0, scheme_end);
  for (char& c : scheme) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (scheme == "ws" || scheme == "http") {
    url.tls = false;
  } else if (scheme == "wss" || scheme == "https") {
    url.tls = true;
  } else {
    return url_error(text, "unknown scheme '" + scheme + "' (expected ws, wss, http or https)");
  }
  if (text.find('#') != std::string::npos) return url_error(text, "fragments are not supported");

  const size_t auth_begin = scheme_end + 3;
  const size_t path_begin = text.find_first_of("/?", auth_begin);
  const std::string authority = text.substr(auth_begin, path_begin - auth_begin);
  if (authority.find('@') != std::string::npos) {
    return url_error(text, "user info is not supported (give the token with --token)");
  }

  // Host: a bracketed IPv6 literal or a name / IPv4 address; then an optional ":port".
  std::string port_text;
  if (!authority.empty() && authority[0] == '[') {
    const size_t close = authority.find(']');
    if (close == std::string::npos) return url_error(text, "unclosed '[' in the host");
    url.host = authority.substr(1, close - 1);
    for (char c : url.host) {
      if (!std::isxdigit(static_cast<unsigned char>(c)) && c != ':' && c != '.') {
        return url_error(text, "bad IPv6 address '" + url.host + "'");
      }
    }
    const std::string rest = authority.substr(close + 1);
    if (!rest.empty()) {
      if (rest[0] != ':') return url_error(text, "junk after the IPv6 address: '" + rest + "'");
      port_text = rest.substr(1);
      if (port_text.empty()) return url_error(text, "empty port");
    }
  } else {
    const size_t colon = authority.find(':');
    url.host = authority.substr(0, colon);
    if (colon != std::string::npos) {
      port_text = authority.substr(colon + 1);
      if (port_text.empty()) return url_error(text, "empty port");
    }
    for (char c : url.host) {
      if (!is_host_char(c)) return url_error(text, "bad character in host '" + url.host + "'");
    }
  }
  if (url.host.empty()) return url_error(text, "no host");

  url.port = url.tls ? 443 : 80;
  if (!port_text.empty()) {
    unsigned value = 0;
    const char* end = port_text.data() + port_text.size();
    const auto [ptr, ec] = std::from_chars(port_text.data(), end, value);
    if (ec != std::errc() || ptr != end || value == 0 || value > 65535) {
      return url_error(text, "port must be a number in 1..65535 (got '" + port_text + "')");
    }
    url.port = uint16_t(value);
  }
  const bool ipv6 = url.host.find(':') != std::string::npos;
  url.host_header = (ipv6 ? "[" + url.host + "]" : url.host) + ":" + std::to_string(url.port);

  // Path and query.
  if (path_begin != std::string::npos) {
    const size_t q = text.find('?', path_begin);
    url.path = text.substr(path_begin, q == std::string::npos ? std::string::npos : q - path_begin);
    if (q != std::string::npos) url.query = text.substr(q + 1);
  }
  for (char c : url.path + url.query) {
    if (static_cast<unsigned char>(c) <= ' ' || static_cast<unsigned char>(c) >= 0x7F) {
      return url_error(text, "spaces and control or non-ASCII characters must be percent-encoded");
    }
  }
  const size_t slash = url.path.find_last_of('/');
  url.model = slash == std::string::npos ? std::string() : url.path.substr(slash + 1);
  if (!need_model) {
    if (url.path.empty()) url.path = "/";
    return url;
  }
  if (url.model.empty()) {
    return url_error(text, "no model id in the path (expected .../v1/stream/MODEL)");
  }
  if (!is_valid_model_id(url.model)) {
    return url_error(text, "'" + url.model +
                               "' is not a model id (1-64 of A-Z a-z 0-9 _ - and inner dots)");
  }
  return url;
}

// RFC 3986 5.2.4: "." and ".." segments removed ("/a/b/../c" is "/a/c"; never above the root).
std::string remove_dot_segments(const std::string& path) {
  std::vector<std::string> kept;
  size_t at = 1;  // path starts with '/'
  bool ends_in_dir = false;
  while (at <= path.size()) {
    const size_t end = std::min(path.find('/', at), path.size());
    const std::string segment = path.substr(at, end - at);
    ends_in_dir = segment == "." || segment == "..";
    if (segment == "..") {
      if (!kept.empty()) kept.pop_back();
    } else if (segment != ".") {
      kept.push_back(segment);
    }
    at = end + 1;
  }
  std::string out;
  for (const std::string& segment : kept) out += "/" + segment;
  if (ends_in_dir || out.empty()) out += "/";
  return out;
}

}  // namespace

Result<StreamUrl> parse_stream_url(const std::string& text) { return parse_url(text, true); }

Result<StreamUrl> resolve_redirect(const StreamUrl& base, const std::string& location) {
  // A fragment is for the client's eyes only (RFC 9110 10.2.2): dropped.
  const std::string reference = location.substr(0, location.find('#'));
  if (reference.empty()) return url_error(location, "an empty Location");
  const std::string scheme = base.tls ? "https:" : "http:";
  if (reference.find("://") != std::string::npos && reference.find("://") < reference.find_first_of("/?")) {
    return parse_url(reference, false);  // absolute
  }
  if (reference.rfind("//", 0) == 0) return parse_url(scheme + reference, false);  // network-path
  std::string path = reference, query;
  if (const size_t q = reference.find('?'); q != std::string::npos) {
    path = reference.substr(0, q);
    query = reference.substr(q);
  }
  if (path.empty()) {
    path = base.path;  // "?x": the same path, another query
  } else if (path[0] != '/') {
    path = base.path.substr(0, base.path.find_last_of('/') + 1) + path;  // relative to the directory
  }
  return parse_url(scheme + "//" + base.host_header + remove_dot_segments(path) + query, false);
}

std::string request_target(const StreamUrl& url, const std::string& extra) {
  std::string target = url.path;
  const bool own = !url.query.empty(), more = !extra.empty();
  if (own || more) target += '?';
  target += url.query;
  if (own && more) target += '&';
  target += extra;
  return target;
}

}  // namespace pm::net
