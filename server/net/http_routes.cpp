#include "server/net/http_routes.h"

#include <cstdio>
#include <iterator>
#include <nlohmann/json.hpp>

#include "server/net/byte_range.h"
#include "server/net/model_id.h"

namespace pm {
namespace {

using nlohmann::json;

std::string hex32(uint32_t v) {
  char buf[12];
  std::snprintf(buf, sizeof buf, "%08x", v);
  return buf;
}

// The value of query parameter `name`, percent-decoded; nullopt when absent or malformed.
std::optional<std::string> query_param(std::string_view query, std::string_view name) {
  while (!query.empty()) {
    const size_t amp = query.find('&');
    const std::string_view pair = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
    const size_t eq = pair.find('=');
    if (eq != std::string_view::npos && pair.substr(0, eq) == name) {
      return percent_decode(pair.substr(eq + 1));
    }
  }
  return std::nullopt;
}

json model_summary(const Model& m) {
  const PmHeader& h = m.header;
  const float finest_error = m.batches.empty() ? h.base_error_model : m.batches.back().error_model_after;
  return json{{"id", m.id},
              {"state", "ready"},
              {"bytes", m.bytes.size()},
              {"batches", h.batch_count},
              {"vsplits", h.vsplit_count},
              {"base_vertices", h.base_vertices},
              {"base_faces", h.base_faces},
              {"full_vertices", h.full_vertices},
              {"full_faces", h.full_faces},
              {"base_bytes", m.unit_begin[2]},
              {"error_range", {{"base", h.base_error_model}, {"finest", finest_error}}},
              {"finest_checksum", hex32(h.finest_checksum)},
              {"etag", m.etag}};
}

// True when an If-None-Match value ("a", "a, b", W/"a", *) names `etag`.
bool etag_matches(std::string_view header, std::string_view etag) {
  if (header.find('*') != std::string_view::npos) return true;
  size_t pos = 0;
  while ((pos = header.find(etag, pos)) != std::string_view::npos) {
    const bool start_ok = pos == 0 || header[pos - 1] == ' ' || header[pos - 1] == ',' ||
                          header[pos - 1] == '/';
    const size_t end = pos + etag.size();
    const bool end_ok = end == header.size() || header[end] == ' ' || header[end] == ',';
    if (start_ok && end_ok) return true;
    pos = end;
  }
  return false;
}

}  // namespace

Route match_route(http::verb method, std::string_view path) {
  Route r;
  const bool readable = method == http::verb::get || method == http::verb::head;
  const auto known = [&](RouteKind kind) {
    r.kind = readable                         ? kind
             : method == http::verb::options ? RouteKind::kPreflight
                                              : RouteKind::kMethodNotAllowed;
    return r;
  };
  if (path == "/healthz") return known(RouteKind::kHealth);
  if (path == "/metrics") return known(RouteKind::kMetrics);
  if (path == "/") return known(RouteKind::kRoot);
  constexpr std::string_view kWeb = "/web/";
  if (path.substr(0, kWeb.size()) == kWeb) {
    r.id = std::string(path.substr(kWeb.size()));
    return known(RouteKind::kWebFile);
  }
  if (path == "/v1/models" || path == "/v1/models/") return known(RouteKind::kModelList);
  constexpr std::string_view kModels = "/v1/models/";
  constexpr std::string_view kStream = "/v1/stream/";
  if (path.substr(0, kStream.size()) == kStream) {
    std::optional<std::string> id = model_id_from_path(path, kStream);
    if (!id) return r;
    r.id = std::move(*id);
    r.kind = method == http::verb::get       ? RouteKind::kStream
             : method == http::verb::options ? RouteKind::kPreflight
                                              : RouteKind::kMethodNotAllowed;
    return r;
  }
  if (path.substr(0, kModels.size()) == kModels) {
    std::optional<std::string> name = model_id_from_path(path, kModels);
    if (!name) return r;
    // "{id}.pm" is the file; an id may itself contain dots ("scan.v2.pm" -> "scan.v2").
    constexpr std::string_view kExt = ".pm";
    const bool file = name->size() > kExt.size() && name->compare(name->size() - 3, 3, kExt) == 0;
    r.id = file ? name->substr(0, name->size() - kExt.size()) : std::move(*name);
    return known(file ? RouteKind::kModelFile : RouteKind::kModelDetail);
  }
  return r;
}

HttpReply web_file_reply(const WebFile& file, const HttpRequest& req) {
  HttpReply r;
  r.headers.emplace_back(http::field::etag, file.etag);
  r.headers.emplace_back(http::field::cache_control, "no-cache");
  const auto inm = req.find(http::field::if_none_match);
  if (inm != req.end() && etag_matches(std::string_view(inm->value().data(), inm->value().size()), file.etag)) {
    r.status = http::status::not_modified;
    r.content_type.clear();
    return r;
  }
  r.content_type = file.content_type;
  r.slice = reinterpret_cast<const uint8_t*>(file.body.data());
  r.slice_size = file.body.size();
  return r;
}

bool constant_time_equal(std::string_view a, std::string_view b) {
  // Walk the longer length whatever the contents, so only the lengths leak.
  const size_t n = std::max(a.size(), b.size());
  unsigned diff = unsigned(a.size() ^ b.size());
  for (size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff |= unsigned(x ^ y);
  }
  return diff == 0;
}

bool is_authorized(const HttpRequest& req, std::string_view query, const std::string& token) {
  if (token.empty()) return true;
  const auto auth = req.find(http::field::authorization);
  if (auth != req.end()) {
    const std::string_view value(auth->value().data(), auth->value().size());
    constexpr std::string_view kBearer = "Bearer ";
    if (value.substr(0, kBearer.size()) == kBearer &&
        constant_time_equal(value.substr(kBearer.size()), token)) {
      return true;
    }
  }
  const std::optional<std::string> q = query_param(query, "token");
  return q && constant_time_equal(*q, token);
}

HttpReply text_reply(http::status status, std::string text, ErrorKind error) {
  HttpReply r;
  r.status = status;
  r.body = std::move(text);
  if (r.body.empty() || r.body.back() != '\n') r.body += '\n';
  r.error = error;
  return r;
}

HttpReply metrics_reply(const Metrics& metrics, const ModelStore& store) {
  HttpReply r;
  r.content_type = "text/plain; version=0.0.4; charset=utf-8";
  r.body = metrics.render();
  constexpr ModelStore::State kStates[] = {ModelStore::State::kReady, ModelStore::State::kLoading,
                                           ModelStore::State::kNotBuilt, ModelStore::State::kBuilding,
                                           ModelStore::State::kFailed};
  static_assert(size_t(ModelStore::State::kFailed) + 1 == std::size(kStates), "a state is missing");
  unsigned count[std::size(kStates)] = {};
  for (const ModelStore::Entry& e : store.list()) ++count[size_t(e.state)];
  r.body += "# HELP pmstream_models Models of the models folder by state.\n# TYPE pmstream_models gauge\n";
  for (ModelStore::State s : kStates) {
    r.body += std::string("pmstream_models{state=\"") + model_state_name(s) + "\"} " +
              std::to_string(count[size_t(s)]) + "\n";
  }
  const ModelStore::RewriteCounts rewrites = store.rewrite_counts();
  r.body += "# HELP pmstream_model_rewrites_total Models rewritten for clients of an older format.\n"
            "# TYPE pmstream_model_rewrites_total counter\n";
  r.body += "pmstream_model_rewrites_total{outcome=\"done\"} " + std::to_string(rewrites.done) + "\n";
  r.body += "pmstream_model_rewrites_total{outcome=\"failed\"} " + std::to_string(rewrites.failed) + "\n";
  r.body += "pmstream_model_rewrites_total{outcome=\"dropped\"} " + std::to_string(rewrites.dropped) + "\n";
  r.body += "# HELP pmstream_model_rewrite_bytes Bytes of the rewritten models kept.\n"
            "# TYPE pmstream_model_rewrite_bytes gauge\n"
            "pmstream_model_rewrite_bytes " + std::to_string(rewrites.bytes_held) + "\n";
  return r;
}

HttpReply model_list_reply(const ModelStore& store) {
  json list = json::array();
  for (const ModelStore::Entry& e : store.list()) {
    if (e.model) {
      list.push_back(model_summary(*e.model));
    } else {
      json j{{"id", e.id}, {"state", model_state_name(e.state)}};
      if (!e.error.empty()) j["error"] = e.error;
      list.push_back(std::move(j));
    }
  }
  HttpReply r;
  r.content_type = "application/json";
  r.body = json{{"models", std::move(list)}}.dump() + "\n";
  return r;
}

std::string model_detail_json(const Model& m, const std::string& link_query) {
  json j = model_summary(m);
  const PmHeader& h = m.header;
  j["version"] = std::to_string(h.version_major) + "." + std::to_string(h.version_minor);
  j["quantization"] = {{"bits", h.quantizer.bits},
                       {"origin", {h.quantizer.origin[0], h.quantizer.origin[1], h.quantizer.origin[2]}},
                       {"step", h.quantizer.step}};
  // Row n: what a client has after n batches (row 0: the base mesh).
  json table = json::array();
  table.push_back({{"batches", 0},
                   {"bytes", m.unit_begin[2]},
                   {"vertices", h.base_vertices},
                   {"faces", h.base_faces},
                   {"error", h.base_error_model},
                   {"error_quadric", h.base_error}});
  for (size_t k = 0; k < m.batches.size(); ++k) {
    const BatchInfo& b = m.batches[k];
    table.push_back({{"batches", k + 1},
                     {"bytes", b.bytes_after},
                     {"vertices", b.vertices_after},
                     {"faces", b.faces_after},
                     {"error", b.error_model_after},
                     {"error_quadric", b.error_after}});
  }
  j["rate_distortion"] = std::move(table);
  j["stream"] = "/v1/stream/" + m.id + link_query;
  j["file"] = "/v1/models/" + m.id + ".pm" + link_query;
  return j.dump() + "\n";
}

HttpReply model_detail_reply(const Model& model, const std::string& link_query) {
  HttpReply r;
  r.content_type = "application/json";
  r.body = model_detail_json(model, link_query);
  return r;
}

HttpReply model_file_reply(std::shared_ptr<const Model> model, const HttpRequest& req,
                           bool token_required) {
  HttpReply r;
  const uint64_t size = model->bytes.size();
  r.headers.emplace_back(http::field::etag, model->etag);
  r.headers.emplace_back(http::field::accept_ranges, "bytes");
  // Behind a token, only the client's own cache may keep the file: "public" would let a
  // shared cache (a CDN, a proxy) hand it to requests without the token.
  r.headers.emplace_back(http::field::cache_control,
                         token_required ? "private, max-age=60" : "public, max-age=60");
  const auto inm = req.find(http::field::if_none_match);
  if (inm != req.end() &&
      etag_matches(std::string_view(inm->value().data(), inm->value().size()), model->etag)) {
    r.status = http::status::not_modified;
    r.content_type.clear();
    return r;
  }
  r.content_type = "application/octet-stream";
  ByteRange range;
  const auto rh = req.find(http::field::range);
  const auto if_range = req.find(http::field::if_range);
  // If-Range with another validator: the client's copy is stale, send the whole file.
  const bool range_allowed = if_range == req.end() || if_range->value() == model->etag;
  if (rh != req.end() && range_allowed) {
    range = parse_byte_range(std::string_view(rh->value().data(), rh->value().size()), size);
  }
  if (range.kind == ByteRange::Kind::kUnsatisfiable) {
    HttpReply bad = text_reply(http::status::range_not_satisfiable,
                               "range outside the file (" + std::to_string(size) + " bytes)",
                               ErrorKind::kRangeNotSatisfiable);
    bad.headers = r.headers;
    bad.headers.emplace_back(http::field::content_range, "bytes */" + std::to_string(size));
    return bad;
  }
  uint64_t first = 0, count = size;
  if (range.kind == ByteRange::Kind::kPartial) {
    first = range.first;
    count = range.last - range.first + 1;
    r.status = http::status::partial_content;
    r.headers.emplace_back(http::field::content_range,
                           "bytes " + std::to_string(range.first) + "-" +
                               std::to_string(range.last) + "/" + std::to_string(size));
  }
  r.slice = model->bytes.data() + first;
  r.slice_size = count;
  r.model = std::move(model);
  return r;
}

}  // namespace pm
