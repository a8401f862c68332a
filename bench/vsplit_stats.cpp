// pm_vsplit_stats: what the vertex-split fields of a built PM cost, measured before designing
// the codec (issue "Stream format and codec"). For each split it finds vl and vr in the fan of
// vs (as a decoder would) and the position deltas, and prints order-0 entropies: the bits per
// split that a context-free entropy coder would need for each field.
//
//   pm_vsplit_stats MESH [--bits B] [--half]
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "common/lod_mesh.h"
#include "common/mesh_clean.h"
#include "common/mesh_io.h"
#include "common/pm_builder.h"

namespace {

// Empirical order-0 entropy of the symbols, in bits per symbol.
double entropy(const std::map<int64_t, uint64_t>& histogram) {
  uint64_t n = 0;
  for (const auto& [symbol, count] : histogram) n += count;
  double h = 0;
  for (const auto& [symbol, count] : histogram) {
    const double p = double(count) / double(n);
    h -= p * std::log2(p);
  }
  return h;
}

// Bits of an Elias-gamma-like code of |v| plus sign: a rough static bound for residuals.
double magnitude_bits(int64_t v) { return v == 0 ? 1 : 2 * std::floor(std::log2(double(std::llabs(v)))) + 2; }

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: pm_vsplit_stats MESH [--bits B] [--half]\n");
    return 2;
  }
  int bits = 14;
  pm::BuildOptions options;
  for (int i = 2; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--bits") && i + 1 < argc) bits = std::atoi(argv[++i]);
    if (!std::strcmp(argv[i], "--half")) options.mode = pm::CollapseMode::kHalfEdge;
  }
  auto mesh = pm::read_mesh(argv[1]);
  if (!mesh) return std::fprintf(stderr, "%s\n", mesh.status().message().c_str()), 1;
  pm::CleanReport report;
  auto clean = pm::clean_mesh(*mesh, &report);
  if (!clean) return std::fprintf(stderr, "%s\n", clean.status().message().c_str()), 1;
  auto q = pm::fit_quantizer(*clean, bits);
  if (!q) return std::fprintf(stderr, "%s\n", q.status().message().c_str()), 1;
  const pm::QuantizedMesh grid = pm::quantize(*clean, *q);
  auto built = pm::build_progressive_mesh(grid, *q, options);
  if (!built) return std::fprintf(stderr, "%s\n", built.status().message().c_str()), 1;
  const pm::ProgressiveMesh& pmesh = *built;

  pm::LodMesh lod;
  if (!lod.reset(pmesh.base).is_ok()) return 1;
  std::map<int64_t, uint64_t> valence, vl_index, vr_offset, wings, dt[3], ds[3], dmid[3], dedge[3];
  double vs_index_bits = 0, gamma_dt = 0, gamma_ds = 0;
  std::vector<uint32_t> fan;
  for (const pm::VertexSplit& s : pmesh.vsplits) {
    lod.corners_around(s.vs, fan);
    auto ix = [&lod](uint32_t c) { return lod.corner_vertex(c); };
    // Index of vl in the fan (as the next vertex of a face) and vr's offset from it.
    int il = -1, ir = -1;
    for (size_t k = 0; k < fan.size(); ++k) {
      const uint32_t c = fan[k];
      const uint32_t next = ix(c / 3 * 3 + (c % 3 + 1) % 3);
      const uint32_t prev = ix(c / 3 * 3 + (c % 3 + 2) % 3);
      if (next == s.vl || (il < 0 && prev == s.vl)) il = int(k);
      if (next == s.vr || (ir < 0 && prev == s.vr)) ir = int(k);
    }
    ++valence[int64_t(fan.size())];
    ++wings[(s.vl != pm::kInvalidIndex) + 2 * (s.vr != pm::kInvalidIndex)];
    if (il >= 0) ++vl_index[il];
    if (il >= 0 && ir >= 0) ++vr_offset[(ir - il + int(fan.size())) % int(fan.size())];
    vs_index_bits += std::log2(double(lod.vertex_count()));
    const int32_t* before = &lod.positions()[3 * s.vs];
    for (int a = 0; a < 3; ++a) {
      const int64_t t = int64_t(s.vt_position[a]) - before[a];
      const int64_t v = int64_t(s.vs_position[a]) - before[a];
      ++dt[a][t];
      ++ds[a][v];
      // The split as its midpoint's move and its edge vector.
      ++dmid[a][(t + v) / 2];
      ++dedge[a][t - v];
      gamma_dt += magnitude_bits(t);
      gamma_ds += magnitude_bits(v);
    }
    if (!lod.refine(s).is_ok()) return std::fprintf(stderr, "refine failed\n"), 1;
  }
  const double n = double(pmesh.vsplits.size());
  auto sum3 = [](const std::map<int64_t, uint64_t>* h) { return entropy(h[0]) + entropy(h[1]) + entropy(h[2]); };
  std::printf("%s: %zu vsplits, %d bits, %s collapses, base %u v / %u f\n", argv[1],
              pmesh.vsplits.size(), bits, options.mode == pm::CollapseMode::kFull ? "full" : "half-edge",
              pmesh.base_vertices(), pmesh.base_faces());
  std::printf("  field                                   bits/vsplit (order-0 entropy)\n");
  std::printf("  vs as a plain index (log2 V)            %6.2f\n", vs_index_bits / n);
  std::printf("  wing flags (vl/vr present)              %6.2f\n", entropy(wings));
  std::printf("  valence of vs (context, not sent)       %6.2f\n", entropy(valence));
  std::printf("  vl as an index in the fan of vs         %6.2f\n", entropy(vl_index));
  std::printf("  vr as an offset from vl in the fan      %6.2f\n", entropy(vr_offset));
  std::printf("  vt - vs(before), 3 coordinates          %6.2f   (static gamma code %.2f)\n", sum3(dt), gamma_dt / n);
  std::printf("  vs(after) - vs(before), 3 coordinates   %6.2f   (static gamma code %.2f)\n", sum3(ds), gamma_ds / n);
  std::printf("  as midpoint move + edge vector          %6.2f + %.2f\n", sum3(dmid), sum3(dedge));
  return 0;
}
