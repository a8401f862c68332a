// What `pmstream-client load` measures, summed over its streams, and how it is printed.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "client/net/stream_session.h"

namespace pm::net {

struct LoadTotals {
  uint64_t sessions_ok = 0;      // streams that ended as the server meant (complete or limit)
  uint64_t sessions_failed = 0;
  uint64_t complete = 0;         // of the ok ones: DONE received (verified when decoding)
  uint64_t bytes = 0;            // binary payload bytes, all streams
  uint64_t connections = 0;
  uint64_t resumes = 0;
  uint64_t forced_drops = 0;
  // Per ok stream, milliseconds since its start.
  std::vector<double> first_byte_ms, base_ms, full_ms;
  std::map<std::string, uint64_t> errors;         // failed streams by error kind
  std::map<std::string, std::string> error_text;  // one message per kind

  // Adds one stream.
  void add(const StreamResult& r);
};

struct LoadReport {
  LoadTotals totals;
  uint32_t clients = 0;
  uint32_t threads = 0;
  bool discard = false;
  double seconds = 0;      // wall time from the first start to the last end
  double cpu_user = 0;     // the client process's own CPU time (getrusage)
  double cpu_system = 0;
  double max_rss_mb = 0;
  uint64_t fd_limit = 0;   // RLIMIT_NOFILE after raising it
};

// Human-readable report (several lines).
std::string load_report_text(LoadReport report);
// One JSON object: sessions_ok, sessions_failed, bytes, seconds, throughput_bytes_per_s,
// cpu_seconds, latency_ms {first_byte, base, full: {p50, p90, p99, max, count}}, errors {kind: n}
// and more.
std::string load_report_json(LoadReport report);

}  // namespace pm::net
