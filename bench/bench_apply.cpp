// pm_bench_apply: how fast the client applies vertex splits (target: >= 5 M splits/s on one core,
// normals included). For each mesh it builds the PM (fast build options), encodes it as a
// client receives it, then times, as medians of several runs:
//   lod_refine      LodMesh::refine over every split, alone
//   client_refine   RenderMesh::refine over every split, with take_changes() after each batch of
//                   the stream (normals, positions and change lists brought up to date)
//   client_refine_60hz  the same with take_changes() at the first batch boundary after each
//                   1/60 s (a renderer's frame; for fandisk and bunny, once at the end)
//   client_refine_1take  the same with a single take_changes() at the end
//   client_coarsen  RenderMesh::coarsen(span) from the full mesh back to the base, one take
//   stream_feed     StreamingMesh::feed of the whole .pm stream (decoding included)
//   geomorph_build  StreamingMesh::geomorph(n/2, n) (coarsen to n/2, logged refine to n)
//   geomorph_eval   Geomorph::evaluate at alpha 0.5 (positions and normals)
// Rates are splits (or, for geomorph_eval, moving vertices) per second of wall and CPU time.
//
//   pm_bench_apply [--runs N] [--only OP] MESH.ply|MODEL.pm ...
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench/timing.h"
#include "client/lib/render_mesh.h"
#include "client/lib/streaming_mesh.h"
#include "common/lod_mesh.h"
#include "common/mesh_clean.h"
#include "common/mesh_io.h"
#include "common/pm_builder.h"
#include "proto/pm_file.h"

namespace pm {
namespace {

struct Model {
  std::string name;
  ProgressiveMesh pm;
  std::vector<uint8_t> bytes;
  std::vector<uint32_t> batches;  // batch sizes of the stream
};

Result<Model> load(const std::string& path) {
  Model m;
  m.name = path.substr(path.find_last_of('/') + 1);
  if (path.size() > 3 && path.compare(path.size() - 3, 3, ".pm") == 0) {
    PM_ASSIGN_OR_RETURN(m.bytes, read_file(path));
  } else {
    PM_ASSIGN_OR_RETURN(Mesh mesh, read_mesh(path));
    CleanReport report;
    PM_ASSIGN_OR_RETURN(Mesh clean, clean_mesh(mesh, &report));
    PM_ASSIGN_OR_RETURN(Quantizer q, fit_quantizer(clean, kDefaultQuantBits));
    PM_ASSIGN_OR_RETURN(ProgressiveMesh built,
                        build_progressive_mesh(quantize(clean, q), q, fast_build_options()));
    PM_ASSIGN_OR_RETURN(m.bytes, encode_pm_file(std::move(built)));
  }
  PM_ASSIGN_OR_RETURN(m.pm, decode_pm(m.bytes.data(), m.bytes.size()));
  // The batch sizes as the stream has them: a client takes changes once per batch.
  PmStreamDecoder decoder;
  PM_RETURN_IF_ERROR(decoder.feed(m.bytes.data(), m.bytes.size()));
  while (std::optional<PmEvent> e = decoder.next_event()) {
    if (const auto* b = std::get_if<VsplitBatch>(&*e)) m.batches.push_back(uint32_t(b->vsplits.size()));
  }
  return m;
}

std::string g_only;  // --only OP: run just that operation (for profiling)

bool wanted(const char* op) { return g_only.empty() || g_only == op; }

void row(const Model& m, const char* op, double items, const Timing& t) {
  std::printf("| %s | %s | %.0f | %.2f | %.2f | %.2f | %.2f | %d |\n", m.name.c_str(), op, items,
              1e3 * t.median_seconds, 1e3 * t.median_cpu_seconds, items / t.median_seconds / 1e6,
              items / t.median_cpu_seconds / 1e6, t.runs);
  std::fflush(stdout);
}

void check(const Status& st, const char* what) {
  if (!st.is_ok()) {
    std::fprintf(stderr, "%s: %s\n", what, st.message().c_str());
    std::exit(3);
  }
}

void bench(const Model& m, int runs) {
  const ProgressiveMesh& pm = m.pm;
  const double n = double(pm.vsplits.size());
  const uint32_t full_faces = lod_face_counts(pm).back();

  if (wanted("lod_refine")) row(m, "lod_refine", n, time_median([&](int) {
        LodMesh lod;
        check(lod.reset(pm.base), "reset");
        lod.reserve(pm.full_vertices(), full_faces);
        Stopwatch sw;
        sw.start();
        for (const VertexSplit& s : pm.vsplits) check(lod.refine(s), "refine");
        sw.stop();
        return sw.elapsed();
      }, runs));

  RenderMesh full;  // left at the full mesh by the runs below, for the coarsen runs
  if (wanted("client_refine")) row(m, "client_refine", n, time_median([&](int) {
        check(full.reset(pm.base, pm.quantizer), "reset");
        full.reserve(pm.full_vertices(), full_faces);
        full.take_changes();
        Stopwatch sw;
        sw.start();
        size_t k = 0;
        for (uint32_t b : m.batches) {
          check(full.refine(std::span<const VertexSplit>(pm.vsplits).subspan(k, b), nullptr),
                "refine");
          k += b;
          full.take_changes();
        }
        sw.stop();
        return sw.elapsed();
      }, runs));

  // A renderer at 60 frames a second: each frame it applies the batches that arrived since the
  // last one and takes the changes once. With the stream all there, a frame is 1/60 s of
  // applying: the take comes at the first batch boundary after that much wall time.
  if (wanted("client_refine_60hz")) row(m, "client_refine_60hz", n, time_median([&](int) {
        check(full.reset(pm.base, pm.quantizer), "reset");
        full.reserve(pm.full_vertices(), full_faces);
        full.take_changes();
        using Clock = std::chrono::steady_clock;
        const Clock::duration frame = std::chrono::microseconds(16667);
        Stopwatch sw;
        sw.start();
        Clock::time_point last_take = Clock::now();
        size_t k = 0;
        for (uint32_t b : m.batches) {
          check(full.refine(std::span<const VertexSplit>(pm.vsplits).subspan(k, b), nullptr),
                "refine");
          k += b;
          if (k == pm.vsplits.size() || Clock::now() - last_take >= frame) {
            full.take_changes();
            last_take = Clock::now();
          }
        }
        sw.stop();
        return sw.elapsed();
      }, runs));

  if (wanted("client_refine_1take")) row(m, "client_refine_1take", n, time_median([&](int) {
        check(full.reset(pm.base, pm.quantizer), "reset");
        full.reserve(pm.full_vertices(), full_faces);
        full.take_changes();
        Stopwatch sw;
        sw.start();
        check(full.refine(pm.vsplits, nullptr), "refine");
        full.take_changes();
        sw.stop();
        return sw.elapsed();
      }, runs));

  if (wanted("client_coarsen")) row(m, "client_coarsen", n, time_median([&](int) {
        if (full.vertex_count() == 0) check(full.reset(pm.base, pm.quantizer), "reset");
        {  // at the full mesh, untimed
          for (size_t k = full.splits_applied(); k < pm.vsplits.size(); ++k) {
            check(full.refine(pm.vsplits[k]), "refine");
          }
          full.take_changes();
        }
        Stopwatch sw;
        sw.start();
        check(full.coarsen(pm.vsplits, nullptr), "coarsen");
        full.take_changes();
        sw.stop();
        return sw.elapsed();
      }, runs));

  if (wanted("stream_feed")) row(m, "stream_feed", n, time_median([&](int) {
        Stopwatch sw;
        sw.start();
        StreamingMesh s;
        check(s.feed(m.bytes.data(), m.bytes.size()), "feed");
        s.take_changes();
        sw.stop();
        return sw.elapsed();
      }, runs));

  if (!wanted("geomorph_build") && !wanted("geomorph_eval")) return;
  StreamingMesh s;
  check(s.feed(m.bytes.data(), m.bytes.size()), "feed");
  const size_t half = pm.vsplits.size() / 2;
  Geomorph g;
  row(m, "geomorph_build", n - double(half), time_median([&](int) {
        check(s.go_to_lod(pm.vsplits.size()), "go to");
        s.take_changes();
        Stopwatch sw;
        sw.start();
        Result<Geomorph> r = s.geomorph(half, pm.vsplits.size());
        sw.stop();
        check(r.status(), "geomorph");
        g = std::move(r).value();
        return sw.elapsed();
      }, runs));
  s.take_changes();
  std::vector<float> pos = s.render().positions(), nrm = s.render().normals();
  const int evals = 20;
  const Timing t = time_median([&](int) {
        Stopwatch sw;
        sw.start();
        for (int i = 0; i < evals; ++i) g.evaluate(0.5f + 0.01f * float(i), pos.data(), nrm.data());
        sw.stop();
        return Elapsed{sw.elapsed().wall / evals, sw.elapsed().cpu / evals};
      }, runs);
  row(m, "geomorph_eval", double(g.vertices().size()), t);
}

}  // namespace
}  // namespace pm

int main(int argc, char** argv) {
  int runs = 7;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) {
      runs = std::max(1, std::atoi(argv[++i]));
    } else if (!std::strcmp(argv[i], "--only") && i + 1 < argc) {
      pm::g_only = argv[++i];
    } else if (argv[i][0] == '-') {
      std::fprintf(stderr, "usage: pm_bench_apply [--runs N] [--only OP] MESH.ply|MODEL.pm ...\n");
      return 2;
    } else {
      files.push_back(argv[i]);
    }
  }
  if (files.empty()) {
    std::fprintf(stderr, "usage: pm_bench_apply [--runs N] [--only OP] MESH.ply|MODEL.pm ...\n");
    return 2;
  }
  std::printf("| mesh | operation | splits | median ms | median CPU ms | M/s (wall) | M/s (CPU) | runs |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const std::string& f : files) {
    pm::Result<pm::Model> m = pm::load(f);
    if (!m) {
      std::fprintf(stderr, "%s: %s\n", f.c_str(), m.status().message().c_str());
      return 1;
    }
    std::fprintf(stderr, "%s: %zu base vertices, %zu splits, %zu bytes\n", f.c_str(),
                 size_t(m->pm.base_vertices()), m->pm.vsplits.size(), m->bytes.size());
    pm::bench(*m, runs);
  }
  return 0;
}
