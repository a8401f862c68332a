// CGAL's Surface_mesh_simplification::edge_collapse as a benchmark peer, with
// Lindstrom-Turk cost and placement (Lindstrom & Turk 1998) or Garland-Heckbert plane
// quadrics (Garland & Heckbert 1997).
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/GarlandHeckbert_plane_policies.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/LindstromTurk_cost.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/LindstromTurk_placement.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>

#include <algorithm>
#include <numeric>
#include <string>

#include "bench/heap_counter.h"
#include "bench/simplifier.h"
#include "bench/timing.h"

namespace pm {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;
namespace sms = CGAL::Surface_mesh_simplification;

Mesh snapshot(const SurfaceMesh& sm) {
  // Removed elements stay in the arrays until collect_garbage(): renumber the live ones.
  Mesh out;
  std::vector<uint32_t> remap(sm.number_of_vertices() + sm.number_of_removed_vertices(),
                              kInvalidIndex);
  out.indices.reserve(size_t(sm.number_of_faces()) * 3);
  for (const auto f : sm.faces()) {
    for (const auto v : sm.vertices_around_face(sm.halfedge(f))) {
      uint32_t& id = remap[size_t(v)];
      if (id == kInvalidIndex) {
        id = uint32_t(out.positions.size() / 3);
        const Kernel::Point_3& p = sm.point(v);
        out.positions.insert(out.positions.end(), {float(p.x()), float(p.y()), float(p.z())});
      }
      out.indices.push_back(id);
    }
  }
  return out;
}

// Stops at the smallest target and snapshots the larger ones on the way, off the clock.
struct LevelTracker {
  const SurfaceMesh* sm = nullptr;
  const std::vector<uint32_t>* targets = nullptr;
  std::vector<size_t> order;  // target indices, largest target first
  size_t next = 0;            // next entry of `order` to reach
  Stopwatch* clock = nullptr;
  std::vector<Mesh>* levels = nullptr;  // null: no snapshots (repeat runs)

  // True when the last target is reached. Snapshots every other target just reached.
  bool reached() {
    const size_t faces = sm->number_of_faces();
    while (next < order.size() && faces <= (*targets)[order[next]]) {
      if (next + 1 == order.size()) return true;
      if (levels) {
        clock->stop();
        (*levels)[order[next]] = snapshot(*sm);
        clock->start();
      }
      ++next;
    }
    return false;
  }
  void finish() {  // after the run: the last target, or all left if the queue ran dry
    for (; levels && next < order.size(); ++next) (*levels)[order[next]] = snapshot(*sm);
  }
};

class StopAtLevels {
 public:
  explicit StopAtLevels(LevelTracker* tracker) : tracker_(tracker) {}
  template <typename Cost, typename Profile>
  bool operator()(const Cost&, const Profile&, std::size_t, std::size_t) const {
    return tracker_->reached();
  }

 private:
  LevelTracker* tracker_;
};

}  // namespace

SimplifyResult simplify_cgal(const Mesh& mesh, const std::vector<uint32_t>& targets,
                             CgalPolicy policy, const SimplifyOptions& options) {
  SimplifyResult r;
  r.tool = policy == CgalPolicy::kLindstromTurk ? "cgal-lt" : "cgal-gh";
  r.targets = targets;
  r.levels.resize(targets.size());
  if (targets.empty()) return r;

  auto run = [&](int run_index) {
    const size_t heap_base = heap_reset_peak();
    Stopwatch setup;
    setup.start();
    SurfaceMesh sm;
    sm.reserve(mesh.vertex_count(), size_t(mesh.face_count()) * 3 / 2 + 16, mesh.face_count());
    std::vector<SurfaceMesh::Vertex_index> vi(mesh.vertex_count());
    for (uint32_t v = 0; v < mesh.vertex_count(); ++v) {
      const float* p = &mesh.positions[3 * size_t(v)];
      vi[v] = sm.add_vertex(Kernel::Point_3(p[0], p[1], p[2]));
    }
    size_t rejected = 0;
    for (uint32_t f = 0; f < mesh.face_count(); ++f) {
      const uint32_t* t = &mesh.indices[3 * size_t(f)];
      if (sm.add_face(vi[t[0]], vi[t[1]], vi[t[2]]) == SurfaceMesh::null_face()) ++rejected;
    }
    setup.stop();
    if (run_index == 0) {
      r.setup_seconds = setup.seconds();
      if (rejected) r.note = std::to_string(rejected) + " faces rejected by add_face";
    }

    Stopwatch sw;
    LevelTracker tracker;
    tracker.sm = &sm;
    tracker.targets = &targets;
    tracker.order.resize(targets.size());
    std::iota(tracker.order.begin(), tracker.order.end(), size_t(0));
    std::sort(tracker.order.begin(), tracker.order.end(),
              [&](size_t a, size_t b) { return targets[a] > targets[b]; });
    tracker.clock = &sw;
    tracker.levels = run_index == 0 ? &r.levels : nullptr;
    const StopAtLevels stop(&tracker);
    sw.start();
    if (!tracker.reached()) {  // the input may already be at or below every target
      if (policy == CgalPolicy::kLindstromTurk) {
        sms::edge_collapse(sm, stop,
                           CGAL::parameters::get_cost(sms::LindstromTurk_cost<SurfaceMesh>())
                               .get_placement(sms::LindstromTurk_placement<SurfaceMesh>()));
      } else {
        // Quadrics are set up from the mesh here, so this belongs inside the timer.
        sms::GarlandHeckbert_plane_policies<SurfaceMesh, Kernel> gh(sm);
        sms::edge_collapse(
            sm, stop, CGAL::parameters::get_cost(gh.get_cost()).get_placement(gh.get_placement()));
      }
    }
    sw.stop();
    tracker.finish();
    // Includes the snapshots, which are small next to the Surface_mesh.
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
