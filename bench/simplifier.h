// The simplifiers under test, behind one interface: each takes the same cleaned, dequantized
// mesh and a list of face targets, and returns one mesh per target plus its timing.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/mesh.h"
#include "common/pm_builder.h"
#include "common/quantize.h"

namespace pm {

struct SimplifyOptions {
  int max_runs = 5;  // timing repeats (fewer when a run is slow, see timing.h)
};

struct SimplifyResult {
  std::string tool;
  std::string error;         // non-empty: the tool failed and the rest is meaningless
  int runs = 0;              // timed runs behind `seconds`
  double seconds = 0;        // median wall time to the smallest target (pmstream: full PM build)
  double cpu_seconds = 0;    // median process CPU time of the same
  double setup_seconds = 0;  // input arrays -> the tool's own mesh (first run), not in `seconds`
  std::vector<uint32_t> targets;      // as passed in
  std::vector<Mesh> levels;           // one per target, same order
  std::vector<double> level_seconds;  // per target when timed separately, else empty
  std::string note;                   // anything the reader should know about this run
  // Peak heap growth of the first timed run over the input (heap_counter.h): the tool's own
  // mesh, its work arrays and its output; -1 if not measured.
  int64_t peak_heap_bytes = -1;
};

// meshoptimizer meshopt_simplify, one call per target (target_error 1.0: 100% of the extent,
// so only the face target or the topology stops it). `seconds` is the 1 % (smallest) call.
SimplifyResult simplify_meshopt(const Mesh& mesh, const std::vector<uint32_t>& targets,
                                const SimplifyOptions& options);

// OpenMesh Decimater with ModQuadricT and ModNormalFlippingT, decimated in stages from the
// largest target to the smallest, each stage continuing the previous one.
SimplifyResult simplify_openmesh(const Mesh& mesh, const std::vector<uint32_t>& targets,
                                 const SimplifyOptions& options);

enum class CgalPolicy { kLindstromTurk, kGarlandHeckbert };

// CGAL Surface_mesh_simplification::edge_collapse with Lindstrom-Turk cost and placement, or
// Garland-Heckbert plane quadrics. One run to the smallest target; the larger targets are
// snapshots taken on the way (outside the timer).
SimplifyResult simplify_cgal(const Mesh& mesh, const std::vector<uint32_t>& targets,
                             CgalPolicy policy, const SimplifyOptions& options);

// pmstream: build_progressive_mesh (to the coarsest mesh) from the quantized mesh, then
// extract_lod at the last LOD with at most `target` faces. `seconds` is the build.
SimplifyResult simplify_pmstream(const QuantizedMesh& mesh, const Quantizer& quantizer,
                                 const std::vector<uint32_t>& targets,
                                 const SimplifyOptions& options, const BuildOptions& build_options,
                                 const std::string& tool_name);

// Copies the vertices that `indices` uses out of `positions` and renumbers them.
// Notes every level that stopped above its target ("stopped early: F faces for target T").
void note_early_stops(SimplifyResult& r);

Mesh compact_mesh(const float* positions, size_t vertex_count, const uint32_t* indices,
                  size_t index_count);

}  // namespace pm
