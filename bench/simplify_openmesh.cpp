// OpenMesh's Decimater (ModQuadricT: Garland-Heckbert quadrics, collapsing onto an existing
// vertex; ModNormalFlippingT: rejects collapses that flip a face normal) as a benchmark peer.
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <algorithm>
#include <numeric>
#include <string>

#include "bench/heap_counter.h"
#include "bench/simplifier.h"
#include "bench/timing.h"

namespace pm {
namespace {

using OmMesh = OpenMesh::TriMesh_ArrayKernelT<>;
static_assert(sizeof(OmMesh::Point) == 3 * sizeof(float), "points() is read as a float array");

// Live (not deleted) faces; the array kernel keeps deleted ones until garbage collection.
size_t live_faces(const OmMesh& om, std::vector<uint32_t>* indices) {
  if (indices) indices->clear();
  size_t n = 0;
  for (const auto fh : om.faces()) {  // skips deleted faces
    ++n;
    if (!indices) continue;
    for (const auto vh : om.fv_range(fh)) indices->push_back(uint32_t(vh.idx()));
  }
  return n;
}

}  // namespace

SimplifyResult simplify_openmesh(const Mesh& mesh, const std::vector<uint32_t>& targets,
                                 const SimplifyOptions& options) {
  SimplifyResult r;
  r.tool = "openmesh";
  r.targets = targets;
  r.levels.resize(targets.size());
  if (targets.empty()) return r;
  // Stages from the largest target down; each continues from the previous one.
  std::vector<size_t> order(targets.size());
  std::iota(order.begin(), order.end(), size_t(0));
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return targets[a] > targets[b]; });

  std::vector<uint32_t> scratch;
  auto run = [&](int run_index) {
    const size_t heap_base = heap_reset_peak();
    Stopwatch setup;
    setup.start();
    OmMesh om;
    om.reserve(mesh.vertex_count(), size_t(mesh.face_count()) * 3 / 2 + 16, mesh.face_count());
    std::vector<OmMesh::VertexHandle> vh(mesh.vertex_count());
    for (uint32_t v = 0; v < mesh.vertex_count(); ++v) {
      const float* p = &mesh.positions[3 * size_t(v)];
      vh[v] = om.add_vertex(OmMesh::Point(p[0], p[1], p[2]));
    }
    size_t rejected = 0;
    for (uint32_t f = 0; f < mesh.face_count(); ++f) {
      const uint32_t* t = &mesh.indices[3 * size_t(f)];
      if (!om.add_face(vh[t[0]], vh[t[1]], vh[t[2]]).is_valid()) ++rejected;
    }
    om.request_face_normals();
    om.update_face_normals();
    setup.stop();
    if (run_index == 0) {
      r.setup_seconds = setup.seconds();
      if (rejected) r.note = std::to_string(rejected) + " faces rejected by add_face";
    }

    Stopwatch sw;
    sw.start();
    OpenMesh::Decimater::DecimaterT<OmMesh> decimater(om);
    OpenMesh::Decimater::ModQuadricT<OmMesh>::Handle quadric;
    OpenMesh::Decimater::ModNormalFlippingT<OmMesh>::Handle flipping;
    decimater.add(quadric);
    decimater.add(flipping);
    decimater.module(quadric).unset_max_err();  // only the face target stops it
    decimater.initialize();
    size_t live = om.n_faces();
    for (size_t i = 0; i < order.size(); ++i) {
      // decimate_to_faces counts deleted faces too: offset the target by them.
      const size_t deleted = om.n_faces() - live;
      if (targets[order[i]] < live) decimater.decimate_to_faces(0, targets[order[i]] + deleted);
      sw.stop();  // counting and snapshots are not part of the simplification
      const bool last = i + 1 == order.size();
      const bool keep = run_index == 0;
      live = live_faces(om, keep ? &scratch : nullptr);
      if (keep) {
        r.levels[order[i]] = compact_mesh(reinterpret_cast<const float*>(om.points()),
                                          om.n_vertices(), scratch.data(), scratch.size());
      }
      if (!last) sw.start();
    }
    // Measured with the decimater still alive; includes the snapshots (small next to it).
    if (run_index == 0) r.peak_heap_bytes = int64_t(heap_peak_bytes() - heap_base);
    return sw.elapsed();
  };
  const Timing t = time_median(run, options.max_runs);
  r.seconds = t.median_seconds;
  r.cpu_seconds = t.median_cpu_seconds;
  r.runs = t.runs;
  note_early_stops(r);
  return r;
}

}  // namespace pm
