// Latency percentiles for the load test.
#pragma once

#include <cstddef>
#include <vector>

namespace pm::net {

// Nearest-rank percentile: the smallest sample such that at least p percent of the samples are
// <= it (p in [0, 100]; p = 0 gives the minimum, 100 the maximum). `sorted` must be sorted
// ascending. Returns 0 for an empty vector.
double percentile_sorted(const std::vector<double>& sorted, double p);

struct LatencySummary {
  size_t count = 0;
  double p50 = 0, p90 = 0, p99 = 0, max = 0;
};

// Sorts `samples` (in place) and summarizes them; all zero when empty.
LatencySummary summarize(std::vector<double>& samples);

}  // namespace pm::net
