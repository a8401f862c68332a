#include "server/net/metrics.h"

#include <cstdio>

namespace pm {
namespace {

void append_metric(std::string& out, const char* name, const char* type, const char* help,
                   double value) {
  char line[256];
  std::snprintf(line, sizeof line, "# HELP %s %s\n# TYPE %s %s\n%s %.17g\n", name, help, name,
                type, name, value);
  out += line;
}

}  // namespace

const char* error_kind_name(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::kBadRequest: return "bad_request";
    case ErrorKind::kUnauthorized: return "unauthorized";
    case ErrorKind::kForbiddenOrigin: return "forbidden_origin";
    case ErrorKind::kNotFound: return "not_found";
    case ErrorKind::kResumeConflict: return "resume_conflict";
    case ErrorKind::kRangeNotSatisfiable: return "range_not_satisfiable";
    case ErrorKind::kTooManySessions: return "too_many_sessions";
    case ErrorKind::kHandshakeTimeout: return "handshake_timeout";
    case ErrorKind::kIdleTimeout: return "idle_timeout";
    case ErrorKind::kBinaryFrame: return "binary_frame";
    case ErrorKind::kBadJson: return "bad_json";
    case ErrorKind::kBadMessage: return "bad_message";
    case ErrorKind::kMessageTooBig: return "message_too_big";
    case ErrorKind::kModelUnavailable: return "model_unavailable";
    case ErrorKind::kTls: return "tls";
    case ErrorKind::kIo: return "io";
    case ErrorKind::kCount: break;
  }
  return "unknown";
}

void Histogram::observe(double seconds) {
  size_t i = 0;
  while (i < kBounds.size() && seconds > kBounds[i]) ++i;
  buckets_[i].fetch_add(1, std::memory_order_relaxed);
  count_.fetch_add(1, std::memory_order_relaxed);
  sum_micros_.fetch_add(seconds > 0 ? uint64_t(seconds * 1e6) : 0, std::memory_order_relaxed);
}

void Histogram::render(const char* name, const char* help, std::string& out) const {
  char line[256];
  std::snprintf(line, sizeof line, "# HELP %s %s\n# TYPE %s histogram\n", name, help, name);
  out += line;
  // Prometheus buckets are cumulative.
  uint64_t cumulative = 0;
  for (size_t i = 0; i <= kBounds.size(); ++i) {
    cumulative += buckets_[i].load(std::memory_order_relaxed);
    if (i < kBounds.size()) {
      std::snprintf(line, sizeof line, "%s_bucket{le=\"%g\"} %llu\n", name, kBounds[i],
                    static_cast<unsigned long long>(cumulative));
    } else {
      std::snprintf(line, sizeof line, "%s_bucket{le=\"+Inf\"} %llu\n", name,
                    static_cast<unsigned long long>(cumulative));
    }
    out += line;
  }
  std::snprintf(line, sizeof line, "%s_sum %.6f\n%s_count %llu\n", name,
                double(sum_micros_.load(std::memory_order_relaxed)) * 1e-6, name,
                static_cast<unsigned long long>(cumulative));
  out += line;
}

std::string Metrics::render() const {
  std::string out;
  out.reserve(4096);
  const auto get = [](const auto& a) { return double(a.load(std::memory_order_relaxed)); };
  append_metric(out, "pmstream_sessions_active", "gauge", "WebSocket streams open now.",
                get(sessions_active));
  append_metric(out, "pmstream_sessions_total", "counter", "WebSocket streams accepted.",
                get(sessions_total));
  append_metric(out, "pmstream_http_requests_total", "counter", "HTTP requests read.",
                get(http_requests_total));
  append_metric(out, "pmstream_bytes_sent_total", "counter",
                "Binary payload bytes sent on WebSocket streams.", get(bytes_sent_total));
  append_metric(out, "pmstream_sendfile_bytes_total", "counter",
                "Model bytes of WebSocket streams sent with sendfile(2) (--sendfile).",
                get(sendfile_bytes_total));
  append_metric(out, "pmstream_batches_sent_total", "counter", "VSPL chunks sent.",
                get(batches_sent_total));
  append_metric(out, "pmstream_streams_completed_total", "counter",
                "Streams that ended with an end message.", get(streams_completed_total));
  append_metric(out, "pmstream_streams_image_total", "counter",
                "Completed streams sent whole from the model's stream image.",
                get(streams_image_total));
  append_metric(out, "pmstream_streams_reused_total", "counter",
                "Streams started again on an open WebSocket (stream message).",
                get(streams_reused_total));
  append_metric(out, "pmstream_bytes_in_flight", "gauge",
                "Bytes handed to WebSocket writes that have not completed.",
                get(bytes_in_flight));
  out += "# HELP pmstream_errors_total Errors by kind.\n# TYPE pmstream_errors_total counter\n";
  for (size_t k = 0; k < size_t(ErrorKind::kCount); ++k) {
    char line[128];
    std::snprintf(line, sizeof line, "pmstream_errors_total{kind=\"%s\"} %llu\n",
                  error_kind_name(ErrorKind(k)),
                  static_cast<unsigned long long>(errors[k].load(std::memory_order_relaxed)));
    out += line;
  }
  handshake_seconds.render("pmstream_handshake_seconds",
                           "From TCP accept to the WebSocket upgrade.", out);
  base_latency_seconds.render("pmstream_base_latency_seconds",
                              "From the WebSocket upgrade (or stream message) to the base mesh written.", out);
  stream_seconds.render("pmstream_stream_seconds", "From the WebSocket upgrade (or stream message) to the end.",
                        out);
  return out;
}

}  // namespace pm
