#include "client/net/latency_stats.h"

#include <algorithm>
#include <cmath>

namespace pm::net {

double percentile_sorted(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return 0;
  const double n = double(sorted.size());
  // Rank ceil(p/100 * n), 1-based; clamp to [1, n] so p = 0 gives the minimum.
  const double rank = std::ceil(std::clamp(p, 0.0, 100.0) / 100.0 * n - 1e-9);
  const size_t index = size_t(std::clamp(rank, 1.0, n)) - 1;
  return sorted[index];
}

LatencySummary summarize(std::vector<double>& samples) {
  LatencySummary s;
  if (samples.empty()) return s;
  std::sort(samples.begin(), samples.end());
  s.count = samples.size();
  s.p50 = percentile_sorted(samples, 50);
  s.p90 = percentile_sorted(samples, 90);
  s.p99 = percentile_sorted(samples, 99);
  s.max = samples.back();
  return s;
}

}  // namespace pm::net
