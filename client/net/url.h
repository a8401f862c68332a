// Stream URLs for the network client: ws://HOST[:PORT]/PATH/{id}[?query] and wss://...
// (http:// and https:// are accepted as aliases of ws:// and wss://, since the server serves
// both on one port; a path that names a .pm file is downloaded by GET instead, http_fetch.h).
#pragma once

#include <cstdint>
#include <string>

#include "common/status.h"

namespace pm::net {

struct StreamUrl {
  bool tls = false;         // wss:// or https://
  std::string host;         // without the brackets of an IPv6 literal
  uint16_t port = 0;        // explicit, or 80 / 443
  std::string path;         // "/v1/stream/bunny", percent-encoding kept as given
  std::string query;        // what followed '?', without it ("" if none)
  std::string model;        // the last path segment, checked as a model id (PROTOCOL.md 6.1)
  std::string host_header;  // "HOST:PORT" as sent in the Host header ("[::1]:8080" for IPv6)
};

// Parses and checks a stream URL. Errors name the URL and the part that is wrong: an unknown
// scheme, an empty or malformed host, a port outside 1..65535, user info or a fragment (not
// supported), or a last path segment that is not a valid model id.
Result<StreamUrl> parse_stream_url(const std::string& text);

// The URL an HTTP redirect's Location names, from the URL that was redirected: absolute
// ("https://cdn.example/m/bunny.pm"), network-path ("//cdn.example/..."), absolute-path
// ("/files/bunny.pm") or relative to the base's directory ("../v2/bunny.pm", "?sig=..."), dot
// segments removed and any fragment dropped. The last path segment need not be a model id.
Result<StreamUrl> resolve_redirect(const StreamUrl& base, const std::string& location);

// True if `id` is a model id of PROTOCOL.md section 6.1: 1 to 64 characters from A-Z a-z 0-9
// _ -, and '.' except first, last or twice in a row.
bool is_valid_model_id(const std::string& id);

// The request target for one connection: path, then the URL's own query, then `extra`
// ("max_faces=10&from_batch=3"), joined with '&'.
std::string request_target(const StreamUrl& url, const std::string& extra);

}  // namespace pm::net
