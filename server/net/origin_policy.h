// Which web pages may use the server from a browser (proto/PROTOCOL.md 6.8). A browser names
// the page's origin ("https://viewer.example.com") in an `Origin` header on cross-origin
// requests and on every WebSocket upgrade; programs other than browsers send none, and this
// policy never applies to them.
//
// For an allowed origin, HTTP replies carry the CORS headers that let the page read them
// (the file with its Range and ETag headers, the model list and detail), and OPTIONS
// preflights are answered. A WebSocket upgrade from an origin that is not allowed is refused
// with 403: browsers do not apply CORS to WebSockets, so the server has to.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <boost/beast/http/field.hpp>

#include "common/status.h"

namespace pm {

struct OriginPolicy {
  enum class Mode {
    kAny,   // every page (the default: the streams are public unless --token is set)
    kList,  // the pages of `origins` only
    kNone,  // no page: no CORS headers, every upgrade that names an origin refused
  };
  Mode mode = Mode::kAny;
  std::vector<std::string> origins;  // kList: serialized origins, lower case, no trailing '/'
  bool given = false;                // set by parse_origin_policy (which refuses "*" twice)
};

// Parses --allow-origin's value: "*", "none", or a comma-separated list of origins
// ("scheme://host" or "scheme://host:port", no path). `policy` may already hold origins from
// an earlier --allow-origin (the lists add up); "*" and "none" stand alone.
Status parse_origin_policy(std::string_view value, OriginPolicy* policy);

// Whether a request carrying `Origin: origin` may use the server.
bool origin_allowed(const OriginPolicy& policy, std::string_view origin);

// The CORS headers of a reply to a request from `origin` (empty when the origin is not
// allowed): Access-Control-Allow-Origin, Vary and Access-Control-Expose-Headers, and with
// `preflight` also the allowed methods, request headers and the preflight's lifetime.
std::vector<std::pair<boost::beast::http::field, std::string>> cors_headers(
    const OriginPolicy& policy, std::string_view origin, bool preflight);

}  // namespace pm
