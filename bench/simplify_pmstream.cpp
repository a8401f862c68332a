// pmstream itself: the full progressive mesh, then one LOD per target.
#include <algorithm>
#include <string>

#include "bench/heap_counter.h"
#include "bench/simplifier.h"
#include "bench/timing.h"
#include "common/lod_mesh.h"
#include "common/pm.h"
#include "common/pm_builder.h"

namespace pm {

SimplifyResult simplify_pmstream(const QuantizedMesh& mesh, const Quantizer& quantizer,
                                 const std::vector<uint32_t>& targets,
                                 const SimplifyOptions& options, const BuildOptions& build_options,
                                 const std::string& tool_name) {
  SimplifyResult r;
  r.tool = tool_name;
  r.targets = targets;
  r.levels.resize(targets.size());
  r.level_seconds.resize(targets.size());

  ProgressiveMesh pm;
  BuildStats stats;
  auto run = [&](int run_index) {
    if (!r.error.empty()) return Elapsed{};  // the first run failed: no point repeating it
    const size_t heap_base = heap_reset_peak();
    Stopwatch sw;
    sw.start();
    Result<ProgressiveMesh> built =
        build_progressive_mesh(mesh, quantizer, build_options, run_index == 0 ? &stats : nullptr);
    sw.stop();
    if (run_index == 0) r.peak_heap_bytes = int64_t(heap_peak_bytes() - heap_base);
    if (!built.is_ok()) {
      r.error = "build_progressive_mesh: " + built.status().message();
    } else if (run_index == 0) {
      pm = std::move(built).value();
    }
    return sw.elapsed();
  };
  const Timing t = time_median(run, options.max_runs);
  if (!r.error.empty()) return r;
  r.seconds = t.median_seconds;
  r.cpu_seconds = t.median_cpu_seconds;
  r.runs = t.runs;

  const std::vector<uint32_t> faces = lod_face_counts(pm);
  for (size_t i = 0; i < targets.size(); ++i) {
    // The last LOD with at most `target` faces (face counts never decrease along the splits).
    const size_t above =
        size_t(std::upper_bound(faces.begin(), faces.end(), targets[i]) - faces.begin());
    const size_t n = above == 0 ? 0 : above - 1;
    if (above == 0) {
      r.note += (r.note.empty() ? "" : "; ") + std::string("base mesh has ") +
                std::to_string(faces[0]) + " faces, above target " + std::to_string(targets[i]);
    }
    Stopwatch sw;
    sw.start();
    Result<QuantizedMesh> lod = extract_lod(pm, n);
    sw.stop();
    if (!lod.is_ok()) {
      r.error = "extract_lod(" + std::to_string(n) + "): " + lod.status().message();
      return r;
    }
    r.level_seconds[i] = sw.seconds();
    r.levels[i] = dequantize(*lod, pm.quantizer);
  }
  r.note += (r.note.empty() ? "" : "; ") + std::to_string(stats.collapses) + " collapses, " +
            std::to_string(pm.base_faces()) + " base faces, rejected link " +
            std::to_string(stats.rejected_link) + " / geometry " +
            std::to_string(stats.rejected_geometry);
  return r;
}

}  // namespace pm
