// The plain HTTP side of the server (proto/PROTOCOL.md 6.6), as functions from a request to a
// reply, with no socket in sight: http_session.cpp reads and writes, this decides.
//   GET /healthz               "ok"
//   GET /metrics               Prometheus text
//   GET /v1/models             JSON list
//   GET /v1/models/{id}        JSON detail with the rate-distortion table
//   GET /v1/models/{id}.pm     the file (Range, ETag / If-None-Match); HEAD too
//   (both with ?format=1.M: the model as a stream of that format has it, rewritten if need be)
//   GET /v1/stream/{id}        WebSocket upgrade (ws_session.h)
//   GET /web/{path}            the viewer's files, with --web (web_files.h); HEAD too
//   GET /                      302 to /web/viewer/index.html, with --web
//   OPTIONS on any of these    CORS preflight (origin_policy.h)
#pragma once

#include <boost/beast/http.hpp>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "server/net/metrics.h"
#include "server/net/model.h"
#include "server/net/model_store.h"
#include "server/net/web_files.h"

namespace pm {

namespace http = boost::beast::http;
using HttpRequest = http::request<http::string_body>;

// Caps on what a client may send before the server gives up on the request.
inline constexpr uint32_t kMaxRequestHeaderBytes = 8192;
inline constexpr uint32_t kMaxRequestBodyBytes = 4096;

struct HttpReply {
  http::status status = http::status::ok;
  std::string content_type = "text/plain; charset=utf-8";
  std::string body;
  // A body sent without a copy, from memory that outlives the write: a slice of a shared model
  // buffer (the .pm route; `model` holds it) or a web file's (the server context holds those).
  std::shared_ptr<const Model> model;
  const uint8_t* slice = nullptr;
  uint64_t slice_size = 0;
  std::vector<std::pair<http::field, std::string>> headers;
  ErrorKind error = ErrorKind::kCount;  // kCount: not an error
  bool preflight = false;               // answers a CORS preflight (origin_policy.h)
};

enum class RouteKind {
  kHealth,
  kMetrics,
  kModelList,
  kModelDetail,
  kModelFile,
  kStream,
  kNotFound,          // includes ids that fail the pattern
  kMethodNotAllowed,  // a known path with a method other than GET/HEAD/OPTIONS
  kPreflight,         // OPTIONS on a known path (a browser's CORS preflight)
  kWebFile,           // /web/{path}: a file of the viewer (--web; web_files.h)
  kRoot,              // "/": to the viewer's page when there is one
};

struct Route {
  RouteKind kind = RouteKind::kNotFound;
  std::string id;  // kModelDetail, kModelFile, kStream: the decoded, validated model id;
                  // kWebFile: the path below /web/, as sent (looked up, never opened)
};

// Matches the path (without query) of a request. A model id that fails is_valid_model_id()
// after percent-decoding ("..", "%2e%2e", "%2F", "\", NUL, "/etc/passwd") gives kNotFound.
Route match_route(http::verb method, std::string_view path);

// Constant-time comparison (the time does not depend on where the strings differ).
bool constant_time_equal(std::string_view a, std::string_view b);

// True if `token` is empty, or the request carries it as "Authorization: Bearer <token>" or as
// the query parameter token=<token>.
bool is_authorized(const HttpRequest& req, std::string_view query, const std::string& token);

HttpReply text_reply(http::status status, std::string text, ErrorKind error = ErrorKind::kCount);
// The metrics, and a gauge of the models by state (pmstream_models{state="ready"}, ...).
HttpReply metrics_reply(const Metrics& metrics, const ModelStore& store);
HttpReply model_list_reply(const ModelStore& store);
// `link_query` ("?format=1.2" or "") is appended to its stream and file paths.
HttpReply model_detail_reply(const Model& model, const std::string& link_query = "");
// The file, or the single range the request asks for (206; 416 outside the file), or 304 when
// If-None-Match names its ETag. Cacheable for 60 s, by shared caches too unless the server
// wants a token (`token_required`: then by the client's own cache only).
HttpReply model_file_reply(std::shared_ptr<const Model> model, const HttpRequest& req,
                           bool token_required);

// A file of the viewer: 304 when If-None-Match names its ETag; browsers check again before
// each use (no-cache), so a server restarted with new files never serves stale ones.
HttpReply web_file_reply(const WebFile& file, const HttpRequest& req);

// The JSON of /v1/models/{id} (also used by tests to check the table).
std::string model_detail_json(const Model& model, const std::string& link_query = "");

}  // namespace pm
