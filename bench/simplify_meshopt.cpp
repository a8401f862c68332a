// meshoptimizer's simplifier (zeux/meshoptimizer, src/simplifier.cpp) as a benchmark peer.
#include <meshoptimizer.h>

#include <algorithm>
#include <string>

#include "bench/heap_counter.h"
#include "bench/simplifier.h"
#include "bench/timing.h"

namespace pm {

SimplifyResult simplify_meshopt(const Mesh& mesh, const std::vector<uint32_t>& targets,
                                const SimplifyOptions& options) {
  SimplifyResult r;
  r.tool = "meshopt";
  r.targets = targets;
  r.levels.resize(targets.size());
  r.level_seconds.resize(targets.size());
  if (targets.empty()) return r;
  // Relative error 1.0 (the whole extent): only the face target or the topology stops it.
  constexpr float kTargetError = 1.0f;
  std::vector<uint32_t> out(mesh.indices.size());
  const size_t smallest =
      size_t(std::min_element(targets.begin(), targets.end()) - targets.begin());
  for (size_t i = 0; i < targets.size(); ++i) {
    size_t count = 0;
    auto run = [&](int run_index) {
      const size_t heap_base = heap_reset_peak();
      Stopwatch sw;
      sw.start();
      count = meshopt_simplify(out.data(), mesh.indices.data(), mesh.indices.size(),
                               mesh.positions.data(), mesh.vertex_count(), 3 * sizeof(float),
                               size_t(targets[i]) * 3, kTargetError, 0, nullptr);
      sw.stop();
      if (run_index == 0 && i == smallest) {
        // Its work arrays, plus the output buffer it asks the caller for.
        r.peak_heap_bytes = int64_t(heap_peak_bytes() - heap_base + out.size() * sizeof(uint32_t));
      }
      return sw.elapsed();
    };
    // Only the smallest target is the speed reference; the others are timed once.
    const Timing t = time_median(run, i == smallest ? options.max_runs : 1);
    r.level_seconds[i] = t.median_seconds;
    if (i == smallest) {
      r.seconds = t.median_seconds;
      r.cpu_seconds = t.median_cpu_seconds;
      r.runs = t.runs;
    }
    r.levels[i] = compact_mesh(mesh.positions.data(), mesh.vertex_count(), out.data(), count);
  }
  note_early_stops(r);
  return r;
}

}  // namespace pm
