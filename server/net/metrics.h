// Server metrics: relaxed atomics only (sessions on any thread update them, nothing waits),
// rendered as Prometheus text for GET /metrics.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <string>

namespace pm {

// What went wrong, for pmstream_errors_total{kind="..."}.
enum class ErrorKind : uint8_t {
  kBadRequest,         // HTTP 400 (bad query, malformed request)
  kUnauthorized,       // HTTP 401
  kForbiddenOrigin,    // HTTP 403: a WebSocket upgrade or preflight from a page not allowed
  kNotFound,           // HTTP 404
  kResumeConflict,     // HTTP 409
  kRangeNotSatisfiable,  // HTTP 416
  kTooManySessions,    // HTTP 503
  kHandshakeTimeout,   // the HTTP request or TLS handshake did not finish in time
  kIdleTimeout,        // a WebSocket session stayed idle too long
  kBinaryFrame,        // close 1003
  kBadJson,            // close 1007
  kBadMessage,         // close 1008
  kMessageTooBig,      // close 1009 (or HTTP 413/431)
  kModelUnavailable,   // close 1011, or a model that failed to load or build
  kTls,                // TLS handshake failure
  kIo,                 // any other socket error
  kCount,
};
const char* error_kind_name(ErrorKind kind);

// A latency histogram with fixed buckets in seconds (0.5 ms .. 10 s, then +Inf).
class Histogram {
 public:
  static constexpr std::array<double, 14> kBounds = {0.0005, 0.001, 0.002, 0.005, 0.01,
                                                     0.02,   0.05,  0.1,   0.2,   0.5,
                                                     1,      2,     5,     10};
  void observe(double seconds);
  uint64_t count() const { return count_.load(std::memory_order_relaxed); }
  // Appends the _bucket, _sum and _count lines of `name` (with its HELP and TYPE lines).
  void render(const char* name, const char* help, std::string& out) const;

 private:
  std::array<std::atomic<uint64_t>, kBounds.size() + 1> buckets_{};  // last: above every bound
  std::atomic<uint64_t> count_{0};
  std::atomic<uint64_t> sum_micros_{0};
};

struct Metrics {
  std::atomic<int64_t> sessions_active{0};    // WebSocket streams open now
  std::atomic<uint64_t> sessions_total{0};    // WebSocket streams accepted
  std::atomic<uint64_t> http_requests_total{0};
  std::atomic<uint64_t> bytes_sent_total{0};    // binary payload bytes of every stream
  std::atomic<uint64_t> sendfile_bytes_total{0};  // of which sent by sendfile(2) (--sendfile)
  std::atomic<uint64_t> batches_sent_total{0};  // VSPL chunks sent
  std::atomic<uint64_t> streams_completed_total{0};  // streams that ended with `end`
  std::atomic<uint64_t> streams_image_total{0};  // of which sent whole as the stream image
  // Streams started again on an open connection (`stream` message, PROTOCOL.md 6.7).
  std::atomic<uint64_t> streams_reused_total{0};
  // Bytes handed to a write that has not completed yet, over all sessions. Each session has at
  // most one write in flight, so this stays below sessions x largest frame however slow the
  // readers are.
  std::atomic<int64_t> bytes_in_flight{0};
  std::array<std::atomic<uint64_t>, size_t(ErrorKind::kCount)> errors{};
  Histogram handshake_seconds;    // TCP accept -> WebSocket upgrade done
  Histogram base_latency_seconds;  // upgrade done (or `stream` message) -> BASE chunk written
  Histogram stream_seconds;       // upgrade done (or `stream` message) -> end of the stream

  void count_error(ErrorKind kind) { errors[size_t(kind)].fetch_add(1, std::memory_order_relaxed); }
  uint64_t error_count(ErrorKind kind) const {
    return errors[size_t(kind)].load(std::memory_order_relaxed);
  }

  // The Prometheus text exposition (version 0.0.4) of everything above.
  std::string render() const;
};

}  // namespace pm
