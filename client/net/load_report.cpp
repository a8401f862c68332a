#include "client/net/load_report.h"

#include <cinttypes>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "client/net/byte_rate.h"
#include "client/net/latency_stats.h"

namespace pm::net {

void LoadTotals::add(const StreamResult& r) {
  bytes += r.bytes;
  connections += r.connections;
  resumes += r.resumes;
  forced_drops += r.forced_drops;
  if (!r.status) {
    ++sessions_failed;
    ++errors[r.error_kind];
    error_text.emplace(r.error_kind, r.status.message());
    return;
  }
  ++sessions_ok;
  complete += r.complete;
  if (r.t_first_byte >= 0) first_byte_ms.push_back(r.t_first_byte * 1e3);
  if (r.t_base >= 0) base_ms.push_back(r.t_base * 1e3);
  if (r.complete && r.t_end >= 0) full_ms.push_back(r.t_end * 1e3);
}

namespace {

double throughput(const LoadReport& r) { return r.seconds > 0 ? double(r.totals.bytes) / r.seconds : 0; }

}  // namespace

std::string load_report_text(LoadReport r) {
  LoadTotals& t = r.totals;
  std::string out;
  char line[512];
  const auto add = [&out, &line] { out += line; };
  std::snprintf(line, sizeof(line),
                "%u clients, %u threads%s: %" PRIu64 " streams ok, %" PRIu64 " failed (%" PRIu64
                " complete) in %.2f s\n",
                r.clients, r.threads, r.discard ? ", discard" : "", t.sessions_ok,
                t.sessions_failed, t.complete, r.seconds);
  add();
  std::snprintf(line, sizeof(line),
                "received %s (%s/s), %" PRIu64 " connections, %" PRIu64 " resumes (%" PRIu64
                " forced drops)\n",
                format_bytes(double(t.bytes)).c_str(), format_bytes(throughput(r)).c_str(),
                t.connections, t.resumes, t.forced_drops);
  add();
  const std::pair<const char*, std::vector<double>*> phases[] = {
      {"first byte", &t.first_byte_ms}, {"base mesh", &t.base_ms}, {"full mesh", &t.full_ms}};
  std::snprintf(line, sizeof(line), "  %-11s %9s %9s %9s %9s %7s\n", "ms", "p50", "p90", "p99",
                "max", "n");
  add();
  for (const auto& [name, samples] : phases) {
    const LatencySummary s = summarize(*samples);
    std::snprintf(line, sizeof(line), "  %-11s %9.1f %9.1f %9.1f %9.1f %7zu\n", name, s.p50, s.p90,
                  s.p99, s.max, s.count);
    add();
  }
  for (const auto& [kind, n] : t.errors) {
    std::snprintf(line, sizeof(line), "  error %s: %" PRIu64 " (e.g. %s)\n", kind.c_str(), n,
                  t.error_text[kind].c_str());
    add();
  }
  std::snprintf(line, sizeof(line),
                "client CPU %.2f s user + %.2f s system (%.0f %% of one core), peak RSS %.0f MB, "
                "fd limit %" PRIu64 "\n",
                r.cpu_user, r.cpu_system,
                r.seconds > 0 ? 100 * (r.cpu_user + r.cpu_system) / r.seconds : 0.0, r.max_rss_mb,
                r.fd_limit);
  add();
  return out;
}

std::string load_report_json(LoadReport r) {
  using nlohmann::json;
  LoadTotals& t = r.totals;
  json latency = json::object();
  const std::pair<const char*, std::vector<double>*> phases[] = {
      {"first_byte", &t.first_byte_ms}, {"base", &t.base_ms}, {"full", &t.full_ms}};
  for (const auto& [name, samples] : phases) {
    const LatencySummary s = summarize(*samples);
    latency[name] = {{"p50", s.p50}, {"p90", s.p90}, {"p99", s.p99}, {"max", s.max},
                     {"count", s.count}};
  }
  json errors = json::object();
  for (const auto& [kind, n] : t.errors) errors[kind] = n;
  json examples = json::object();
  for (const auto& [kind, text] : t.error_text) examples[kind] = text;
  const json j = {{"clients", r.clients},
                  {"threads", r.threads},
                  {"discard", r.discard},
                  {"sessions_ok", t.sessions_ok},
                  {"sessions_failed", t.sessions_failed},
                  {"sessions_complete", t.complete},
                  {"bytes", t.bytes},
                  {"seconds", r.seconds},
                  {"throughput_bytes_per_s", throughput(r)},
                  {"connections", t.connections},
                  {"resumes", t.resumes},
                  {"forced_drops", t.forced_drops},
                  {"cpu_seconds", r.cpu_user + r.cpu_system},
                  {"cpu_user_seconds", r.cpu_user},
                  {"cpu_system_seconds", r.cpu_system},
                  {"max_rss_mb", r.max_rss_mb},
                  {"fd_limit", r.fd_limit},
                  {"latency_ms", latency},
                  {"errors", errors},
                  {"error_examples", examples}};
  return j.dump(2);
}

}  // namespace pm::net
