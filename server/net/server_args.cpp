#include "server/net/server_args.h"

#include <cmath>
#include <cstdlib>
#include <optional>

#include "server/net/stream_query.h"

namespace pm {
namespace {

Status bad_value(const std::string& option, const char* what, const std::string& value) {
  return Status::invalid_argument(option + " must be " + what + " (got '" + value + "')");
}

std::optional<uint64_t> parse_u64_in(const std::string& s, uint64_t lo, uint64_t hi) {
  const std::optional<uint64_t> v = parse_decimal_u64(s);
  if (!v || *v < lo || *v > hi) return std::nullopt;
  return v;
}

// "1.5" (seconds), "1.5s" or "200ms".
std::optional<std::chrono::milliseconds> parse_duration(std::string s) {
  double scale = 1000;
  if (s.size() > 2 && s.compare(s.size() - 2, 2, "ms") == 0) {
    scale = 1;
    s.resize(s.size() - 2);
  } else if (s.size() > 1 && s.back() == 's') {
    s.pop_back();
  }
  if (s.empty() || s.find_first_not_of("0123456789.") != std::string::npos) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !std::isfinite(v) || v * scale < 1 || v * scale > 864e5) {
    return std::nullopt;
  }
  return std::chrono::milliseconds(int64_t(std::llround(v * scale)));
}

// "500000", "500k", "2M", "1G" (powers of 1000).
std::optional<uint64_t> parse_rate(std::string s) {
  uint64_t scale = 1;
  if (!s.empty()) {
    switch (s.back()) {
      case 'k': case 'K': scale = 1000; break;
      case 'm': case 'M': scale = 1000 * 1000; break;
      case 'g': case 'G': scale = 1000 * 1000 * 1000; break;
      default: break;
    }
    if (scale != 1) s.pop_back();
  }
  const std::optional<uint64_t> v = parse_decimal_u64(s);
  if (!v || *v > (uint64_t(1) << 50) / scale) return std::nullopt;
  return *v * scale;
}

// "HOST:PORT", "[v6]:PORT" or ":PORT" (all addresses).
Status parse_listen(const std::string& value, ServerOptions& o) {
  const size_t colon = value.rfind(':');
  if (colon == std::string::npos) return bad_value("--listen", "HOST:PORT", value);
  std::string host = value.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  const std::optional<uint64_t> port = parse_u64_in(value.substr(colon + 1), 0, 65535);
  if (!port) return bad_value("--listen", "HOST:PORT with a port in 0..65535", value);
  o.host = host.empty() ? "0.0.0.0" : host;
  o.port = uint16_t(*port);
  return Status::ok();
}

}  // namespace

Result<ServerOptions> parse_server_args(const std::vector<std::string>& args) {
  ServerOptions o;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-h" || a == "--help") {
      o.help = true;
      return o;
    }
    if (a.rfind("--", 0) != 0) return Status::invalid_argument("unexpected argument '" + a + "'");
    if (i + 1 >= args.size()) return Status::invalid_argument(a + " needs a value");
    const std::string& v = args[++i];
    if (a == "--models") {
      o.models_dir = v;
    } else if (a == "--cache") {
      o.cache_dir = v;
    } else if (a == "--spool") {
      o.spool_dir = v;
    } else if (a == "--listen") {
      PM_RETURN_IF_ERROR(parse_listen(v, o));
    } else if (a == "--threads") {
      const auto n = parse_u64_in(v, 1, 1024);
      if (!n) return bad_value(a, "an integer in 1..1024", v);
      o.threads = unsigned(*n);
    } else if (a == "--tls-cert") {
      o.tls_cert = v;
    } else if (a == "--tls-key") {
      o.tls_key = v;
    } else if (a == "--token") {
      if (v.empty()) return bad_value(a, "a non-empty string", v);
      o.token = v;
    } else if (a == "--web") {
      if (v.empty()) return bad_value(a, "a folder", v);
      o.web_dir = v;
    } else if (a == "--allow-origin") {
      PM_RETURN_IF_ERROR(parse_origin_policy(v, &o.allowed_origins));
    } else if (a == "--max-sessions") {
      const auto n = parse_u64_in(v, 1, 1000000);
      if (!n) return bad_value(a, "an integer in 1..1000000", v);
      o.max_sessions = uint32_t(*n);
    } else if (a == "--max-sessions-per-ip") {
      const auto n = parse_u64_in(v, 0, 1000000);
      if (!n) return bad_value(a, "an integer in 0..1000000 (0: no cap)", v);
      o.max_sessions_per_ip = uint32_t(*n);
    } else if (a == "--rate-limit") {
      const auto r = parse_rate(v);
      if (!r) return bad_value(a, "bytes per second, e.g. 500000, 500k or 2M (0: no cap)", v);
      o.rate_limit = *r;
    } else if (a == "--send-buffer") {
      const auto n = parse_u64_in(v, 0, 64u << 20);
      if (!n) return bad_value(a, "bytes in 0..67108864 (0: the system's default)", v);
      o.send_buffer = uint32_t(*n);
    } else if (a == "--frame-bytes") {
      const auto n = parse_rate(v);
      if (!n || *n > (16u << 20)) return bad_value(a, "bytes in 0..16M, e.g. 65536 or 256k (0: one chunk a frame)", v);
      o.max_frame_bytes = uint32_t(*n);
    } else if (a == "--rewrite-cache") {
      const auto n = parse_rate(v);
      if (!n) return bad_value(a, "bytes, e.g. 1073741824, 500M or 2G (0: keep none unused)", v);
      o.rewrite_cache_bytes = *n;
    } else if (a == "--frame-time") {
      const auto d = v == "0" ? std::optional(std::chrono::milliseconds(0)) : parse_duration(v);
      if (!d || *d > std::chrono::seconds(1)) {
        return bad_value(a, "a duration up to 1s such as 4ms (0: frames only double)", v);
      }
      o.frame_time = *d;
    } else if (a == "--sendfile") {
      if (v != "on" && v != "off" && v != "auto") return bad_value(a, "on, off or auto", v);
      o.sendfile = v == "on" ? SendfileMode::kOn : v == "off" ? SendfileMode::kOff : SendfileMode::kAuto;
    } else if (a == "--idle-timeout" || a == "--handshake-timeout") {
      const auto d = parse_duration(v);
      if (!d) return bad_value(a, "a duration such as 30, 2.5s or 500ms (1 ms .. 1 day)", v);
      (a == "--idle-timeout" ? o.idle_timeout : o.handshake_timeout) = *d;
    } else if (a == "--log-level") {
      if (!parse_log_level(v, &o.log_level)) {
        return bad_value(a, "one of debug, info, warn, error, off", v);
      }
    } else {
      return Status::invalid_argument("unknown option '" + a + "'");
    }
  }
  if (o.models_dir.empty()) return Status::invalid_argument("--models DIR is required");
  if (o.tls_cert.empty() != o.tls_key.empty()) {
    return Status::invalid_argument("--tls-cert and --tls-key go together");
  }
  return o;
}

std::string server_usage() {
  return R"(Usage: pmstream-server --models DIR [options]

Streams the progressive meshes of DIR over HTTP and WebSocket (proto/PROTOCOL.md section 6).
Models are the .pm files in DIR (model id = file name without .pm), validated in the
background after the server starts listening; mesh files there (.ply .obj .stl .off .gltf
.glb) are built into .pm files in the cache folder on first use.

  --models DIR               folder of models (required)
  --listen HOST:PORT         address to listen on (default 0.0.0.0:8080; port 0: any free one)
  --threads N                I/O threads (default: hardware threads); as many threads, at
                             most 8, load the models at startup
  --tls-cert FILE            PEM certificate chain; with --tls-key serves https and wss
  --tls-key FILE             PEM private key
  --token T                  require "Authorization: Bearer T" (or ?token=T) on /v1/
  --allow-origin O           web pages that may use the server from a browser: * (default,
                             any), none, or origins such as https://viewer.example.com,
                             comma-separated or repeated; WebSocket upgrades from other
                             pages get 403, HTTP replies carry CORS headers for these only
                             (list the server's own address to use its --web viewer)
  --web DIR                  serve the browser viewer: the files DIR/served-files.txt lists
                             (read at start) at /web/, and / leads to its page; for the
                             viewer of this repository, DIR is client/web after npm ci
  --max-sessions N           WebSocket streams at once, requests waiting for a model being
                             loaded or built included (default 10000; 503 beyond)
  --max-sessions-per-ip N    streams at once per client address (default 0: no own cap)
  --rate-limit BYTES/S       cap per stream, e.g. 500000, 500k, 2M (default 0: none)
  --send-buffer BYTES        kernel send buffer per connection (default: the system's)
  --frame-bytes BYTES        group whole chunks into WebSocket frames of up to BYTES once the
                             stream is under way (default 256k; 0: one chunk per frame)
  --frame-time T             frames double with the bytes sent, or grow to what the link
                             delivers in T by TCP's estimate (default 4ms; 0: doubling only,
                             for a server behind a proxy)
  --sendfile on|off|auto     send the model's bytes of ws:// streams with sendfile(2), without
                             a copy per connection; auto (default): always when the bytes
                             are in a spool file, else (a memfd) while 256 or more streams
                             are open
  --idle-timeout T           close WebSocket sessions idle this long (default 60s)
  --handshake-timeout T      drop connections that do not finish the request (default 10s)
  --rewrite-cache BYTES      models rewritten for clients that ask for an older format are
                             kept up to BYTES for later streams (default 1 GiB; suffixes k, M,
                             G)
  --cache DIR                where built .pm files go (default DIR/.pmcache)
  --spool DIR|off            hold the models' bytes in unlinked files in DIR, for sendfile
                             from the page cache (default: the cache folder if it exists,
                             else the models folder); off: in sealed memfds
  --log-level L              debug, info, warn, error or off (default info)
  -h, --help                 this text

Endpoints: GET /healthz, /metrics, /v1/models, /v1/models/{id}, /v1/models/{id}.pm (Range,
ETag; HEAD too), WebSocket /v1/stream/{id}. SIGINT/SIGTERM close every stream (1001) and exit 0.
)";
}

}  // namespace pm
