// pm_bench_codec: what a whole pmstream stream costs against Draco, and what each byte buys.
//
//   pm_bench_codec MESH... [--bits B] [--runs N] [--mode full|half|segment] [--strict]
//                  [--no-rd] [--fidelity] [--samples N] [--round-ratio R] [--snap]
//                  [--lattice on|off] [--lattice-shift S] [--lattice-tolerance T]
//                  [--base-faces N|auto] [--first-batch N] [--growth G] [--max-batch N]
//                  [--no-exe] [--client PATH]
//
// For each mesh: the .pm stream (Draco base + coded vsplits; --snap: with
// EncodeOptions::snap_placements; --lattice: BuildOptions::lattice_placement on or off, by
// default the builder's default, with its lattice_shift and lattice_tolerance) in bytes and
// bits per vertex, the coded bits per split by
// field (the positions split into the edge vector and the placement), beside the real
// draco_encoder executable (-qp 11 and 14, -cl 7 and 10) on the same file;
// decode + reconstruct time of the whole stream beside an in-process Draco decode of the
// draco_encoder file (medians), and the two executables end to end (`pmstream-client decode`
// against `draco_decoder`, file in, binary PLY out; --no-exe skips it, --client names the
// pmstream-client to run); and the rate-distortion table: at byte budgets from 2 % to
// 100 % of the Draco -qp B -cl 7 file, the RMS error (bench/metro.h) of the LOD the stream
// gives versus the finest LOD of a Draco-encoded meshoptimizer chain (1, 4, 16, 64, 100 % of
// the faces, sent coarse to fine) that fits, at fixed budgets and at each budget where the
// chain gains a LOD (which together decide "every budget"). --first-batch, --growth and
// --max-batch set the batch plan (EncodeOptions); --base-faces the base (default: as
// pmstream-build, default_base_faces). --fidelity instead compares builder options
// (strict order or independent rounds, full (free or lattice), segment or half-edge
// placement) by RMS error at fixed vertex counts and by stream size.
#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/triangle_soup_mesh_builder.h>
#include <meshoptimizer.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <unistd.h>

#include "bench/metro.h"
#include "bench/process_timing.h"
#include "bench/simplifier.h"
#include "bench/timing.h"
#include "common/lod_mesh.h"
#include "common/mesh_clean.h"
#include "common/mesh_io.h"
#include "common/pm_builder.h"
#include "common/quantize.h"
#include "proto/pm_file.h"
#include "proto/vsplit_encoder.h"
#include "server/precompute/precompute.h"

namespace pm {
namespace {

struct Args {
  std::vector<std::string> meshes;
  int bits = 14;
  int runs = 5;
  bool strict = false;
  CollapseMode mode = BuildOptions{}.mode;
  bool rd = true;
  bool fidelity = false;
  uint64_t samples = 0;  // Metro samples per direction (0: 10 per face)
  double round_ratio = BuildOptions{}.round_cost_ratio;
  bool snap = false;  // EncodeOptions::snap_placements
  bool lattice = BuildOptions{}.lattice_placement;
  int lattice_shift = BuildOptions{}.lattice_shift;
  double lattice_tolerance = BuildOptions{}.lattice_tolerance;
  // BuildOptions::base_faces (--base-faces N|auto); auto: default_base_faces, as pmstream-build
  int64_t base_faces = -1;
  EncodeOptions encode;  // the batch plan (--first-batch, --growth, --max-batch) and --snap
  bool executables = true;  // also time pmstream-client decode against draco_decoder (--no-exe)
  std::string client;       // --client PATH; default: beside this program in the build tree
};

double bpv(uint64_t bytes, uint32_t vertices) { return 8.0 * double(bytes) / double(vertices); }

// What independent rounds and segment placement cost in accuracy: RMS error (Metro, relative
// to the bounding-box diagonal) at a few vertex counts for each builder configuration, and
// the coded size of the whole stream.
int fidelity_table(const std::string& path, const Args& args) {
  Result<Mesh> input = read_mesh(path);
  if (!input.is_ok()) return 1;
  Result<Mesh> clean = clean_mesh(*input, nullptr);
  if (!clean.is_ok()) return 1;
  Result<Quantizer> q = fit_quantizer(*clean, args.bits);
  if (!q.is_ok()) return 1;
  const QuantizedMesh grid = quantize(*clean, *q);
  MetroReference metro(*clean, args.samples, 1);
  const std::vector<double> fractions = {0.01, 0.04, 0.16, 0.5};
  std::printf("\n## %s: RMS / diagonal at a fraction of the vertices, and stream size\n",
              std::filesystem::path(path).filename().string().c_str());
  std::printf("| builder | 1 %% | 4 %% | 16 %% | 50 %% | build s | stream bytes | bits/vertex |\n"
              "|---|---|---|---|---|---|---|---|\n");
  struct Config {
    const char* name;
    CollapseMode mode;
    bool rounds;
    bool lattice = false;
  };
  for (const Config& c : {Config{"full, strict", CollapseMode::kFull, false, args.lattice},
                          Config{"full, rounds", CollapseMode::kFull, true, false},
                          Config{"full, rounds, lattice", CollapseMode::kFull, true, true},
                          Config{"segment, strict", CollapseMode::kSegment, false},
                          Config{"segment, rounds", CollapseMode::kSegment, true},
                          Config{"half-edge, rounds", CollapseMode::kHalfEdge, true}}) {
    BuildOptions build;
    build.mode = c.mode;
    build.independent_rounds = c.rounds;
    build.lattice_placement = c.lattice;
    build.lattice_shift = args.lattice_shift;
    build.lattice_tolerance = args.lattice_tolerance;
    build.round_cost_ratio = args.round_ratio;
    Stopwatch sw;
    sw.start();
    Result<ProgressiveMesh> pm = build_progressive_mesh(grid, *q, build);
    sw.stop();
    if (!pm.is_ok()) return 1;
    Result<std::vector<uint8_t>> bytes = encode_pm_file(*pm);
    if (!bytes.is_ok()) return 1;
    std::printf("| %s |", c.name);
    for (double f : fractions) {
      const size_t target = size_t(f * grid.vertex_count());
      const size_t n = target > pm->base_vertices() ? target - pm->base_vertices() : 0;
      Result<QuantizedMesh> lod = extract_lod(*pm, n);
      if (!lod.is_ok()) return 1;
      std::printf(" %.3g |", metro.compare(dequantize(*lod, *q)).rms());
    }
    std::printf(" %.2f | %zu | %.2f |\n", sw.seconds(), bytes->size(),
                bpv(bytes->size(), pm->full_vertices()));
  }
  return 0;
}

std::vector<uint8_t> slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

// Runs the Debian draco_encoder on `input`; returns the file's bytes (empty on failure).
std::vector<uint8_t> draco_encoder_exe(const std::string& input, int qp, int cl) {
  const std::string out = (std::filesystem::temp_directory_path() /
                           ("pm_bench_codec_" + std::to_string(getpid()) + ".drc"))
                              .string();
  const std::string cmd = "draco_encoder -i '" + input + "' -o '" + out + "' -qp " +
                          std::to_string(qp) + " -cl " + std::to_string(cl) + " > /dev/null 2>&1";
  if (std::system(cmd.c_str()) != 0) return {};
  std::vector<uint8_t> bytes = slurp(out);
  std::filesystem::remove(out);
  return bytes;
}

// Draco library, same settings as draco_encoder -qp qp -cl cl (speed = 10 - cl).
std::vector<uint8_t> draco_encode(const Mesh& m, int qp, int cl) {
  draco::TriangleSoupMeshBuilder b;
  b.Start(int(m.face_count()));
  const int att = b.AddAttribute(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32);
  for (uint32_t f = 0; f < m.face_count(); ++f) {
    draco::Vector3f p[3];
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = m.indices[3 * f + k];
      p[k] = draco::Vector3f(m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]);
    }
    b.SetAttributeValuesForFace(att, draco::FaceIndex(f), p[0].data(), p[1].data(), p[2].data());
  }
  std::unique_ptr<draco::Mesh> mesh = b.Finalize();
  draco::Encoder enc;
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, qp);
  enc.SetSpeedOptions(10 - cl, 10 - cl);
  draco::EncoderBuffer buf;
  if (!mesh || !enc.EncodeMeshToBuffer(*mesh, &buf).ok()) return {};
  return {buf.data(), buf.data() + buf.size()};
}

Timing time_draco_decode(const std::vector<uint8_t>& bytes, int runs) {
  return time_median(
      [&](int) {
        Stopwatch sw;
        sw.start();
        draco::DecoderBuffer buf;
        buf.Init(reinterpret_cast<const char*>(bytes.data()), bytes.size());
        draco::Decoder dec;
        auto mesh = dec.DecodeMeshFromBuffer(&buf);
        sw.stop();
        if (!mesh.ok()) std::fprintf(stderr, "draco decode failed\n");
        return sw.elapsed();
      },
      runs);
}

// Decode + reconstruct: the stream decoder tracks the mesh, which is the finest LOD at the end.
Timing time_pm_decode(const std::vector<uint8_t>& bytes, int runs, uint32_t checksum) {
  return time_median(
      [&](int) {
        Stopwatch sw;
        sw.start();
        DecodeOptions options;
        options.stream_bytes = bytes.size();  // a whole file, as pmstream-client decode reads it
        PmStreamDecoder dec(options);
        Status s = dec.feed(bytes.data(), bytes.size());
        if (s.is_ok()) s = dec.finish();
        const QuantizedMesh full = dec.current_mesh() ? dec.current_mesh()->to_mesh() : QuantizedMesh{};
        sw.stop();
        if (!s.is_ok() || full.vertex_count() == 0) std::fprintf(stderr, "decode failed: %s\n", s.message().c_str());
        (void)checksum;
        return sw.elapsed();
      },
      runs);
}

// The default pmstream-client: beside this program in the build tree.
std::string default_client_path() {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return "pmstream-client";
  return (self.parent_path().parent_path() / "client" / "pmstream-client").string();
}

// The two decoder executables end to end, each reading its file and writing the full mesh as
// binary PLY: `pmstream-client decode` (which also checks the finest-LOD checksum) against
// Debian's `draco_decoder`.
void compare_executables(const std::vector<uint8_t>& pm_bytes, const std::vector<uint8_t>& drc,
                         const Args& args) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path();
  const std::string tag = "pm_bench_codec_" + std::to_string(getpid());
  const std::string pm = (dir / (tag + ".pm")).string(), drc_path = (dir / (tag + ".drc")).string();
  const std::string out_pm = (dir / (tag + "_pm.ply")).string();
  const std::string out_drc = (dir / (tag + "_drc.ply")).string();
  std::ofstream(pm, std::ios::binary).write(reinterpret_cast<const char*>(pm_bytes.data()),
                                            std::streamsize(pm_bytes.size()));
  std::ofstream(drc_path, std::ios::binary).write(reinterpret_cast<const char*>(drc.data()),
                                                  std::streamsize(drc.size()));
  const Timing ours = time_process({args.client, "decode", pm, "-o", out_pm}, args.runs);
  const Timing theirs = time_process({"draco_decoder", "-i", drc_path, "-o", out_drc}, args.runs);
  if (ours.runs == 0 || theirs.runs == 0) {
    std::printf("executables: %s failed (%s)\n", ours.runs == 0 ? "pmstream-client decode" : "draco_decoder",
                ours.runs == 0 ? args.client.c_str() : "draco_decoder");
  } else {
    std::printf("executables (file in, binary PLY out): pmstream-client decode %.1f ms (CPU %.1f), "
                "draco_decoder %.1f ms (CPU %.1f): CPU ratio %.2f (medians of %d runs)\n",
                1e3 * ours.median_seconds, 1e3 * ours.median_cpu_seconds,
                1e3 * theirs.median_seconds, 1e3 * theirs.median_cpu_seconds,
                ours.median_cpu_seconds / theirs.median_cpu_seconds, ours.runs);
  }
  for (const std::string& f : {pm, drc_path, out_pm, out_drc}) std::filesystem::remove(f);
}

// The position bits split into the edge vector D and the placement (j and the offset): codes
// the prepared PM's batches again with a VsplitEncoder of its own (same batches, same bits).
VsplitEncoder::FieldBits position_breakdown(const ProgressiveMesh& pm) {
  VsplitEncoder coder;
  if (!coder.reset(pm.base, pm.quantizer.bits).is_ok()) return {};
  coder.measure_field_bits(true);
  std::vector<uint8_t> scratch;
  uint32_t first = 0;
  float error = pm.base_error, error_model = pm.base_error_model;
  for (uint32_t count : plan_batches(pm.base_vertices(), uint32_t(pm.vsplits.size()), {})) {
    scratch.clear();
    if (!coder.encode_batch(pm.vsplits, first, count, error, error_model, &scratch).is_ok()) break;
    error = pm.vsplits[first + count - 1].error;
    error_model = pm.vsplits[first + count - 1].error_model;
    first += count;
  }
  return coder.field_bits();
}

int run_mesh(const std::string& path, const Args& args) {
  Result<Mesh> input = read_mesh(path);
  if (!input.is_ok()) {
    std::fprintf(stderr, "%s\n", input.status().message().c_str());
    return 1;
  }
  Result<Mesh> clean = clean_mesh(*input, nullptr);
  if (!clean.is_ok()) return 1;
  Result<Quantizer> q = fit_quantizer(*clean, args.bits);
  if (!q.is_ok()) return 1;
  const QuantizedMesh grid = quantize(*clean, *q);
  BuildOptions build;
  build.independent_rounds = !args.strict;
  build.mode = args.mode;
  build.round_cost_ratio = args.round_ratio;
  build.lattice_placement = args.lattice;
  build.lattice_shift = args.lattice_shift;
  build.lattice_tolerance = args.lattice_tolerance;
  build.base_faces = args.base_faces >= 0 ? uint32_t(args.base_faces)
                                          : default_base_faces(grid.face_count());
  Stopwatch sw;
  sw.start();
  Result<ProgressiveMesh> pm = build_progressive_mesh(grid, *q, build);
  sw.stop();
  if (!pm.is_ok()) return 1;
  const double build_s = sw.seconds();
  ProgressiveMesh prepared;
  uint32_t checksum = 0;
  EncodeReport report;
  EncodeOptions encode = args.encode;
  encode.snap_placements = args.snap;
  Result<std::vector<uint8_t>> bytes = encode_pm_file(*pm, encode, &prepared, &checksum, &report);
  if (!bytes.is_ok()) {
    std::fprintf(stderr, "%s\n", bytes.status().message().c_str());
    return 1;
  }
  const uint32_t nv = prepared.full_vertices();
  const std::string name = std::filesystem::path(path).filename().string();
  const char* mode = args.mode == CollapseMode::kFull       ? "full"
                     : args.mode == CollapseMode::kHalfEdge ? "half-edge"
                                                            : "segment";
  char lattice[96] = "";
  if (args.lattice && args.mode == CollapseMode::kFull) {
    std::snprintf(lattice, sizeof lattice, ", lattice placement (shift %d, tolerance %g)",
                  args.lattice_shift, args.lattice_tolerance);
  }
  std::printf("\n## %s: %u vertices, %u faces after clean-up, %d bits, %s %s PM%s (built in %.2f s)\n",
              name.c_str(), nv, grid.face_count(), args.bits, mode,
              args.strict ? "strict-order" : "independent-rounds", lattice, build_s);
  std::printf("pmstream: %llu bytes = %.2f bits/vertex (base %llu B, %u vertices; vsplits %llu B "
              "= %.2f bits/split, %u of %zu batches coded)\n",
              (unsigned long long)bytes->size(), bpv(bytes->size(), nv),
              (unsigned long long)report.base_chunk_bytes, prepared.base_vertices(),
              (unsigned long long)report.vsplit_chunk_bytes,
              bpv(report.vsplit_chunk_bytes, uint32_t(prepared.vsplits.size())),
              report.coded_batches,
              plan_batches(prepared.base_vertices(), uint32_t(prepared.vsplits.size()), encode).size());
  const double ns = double(prepared.vsplits.size());
  std::printf("coded record bits per split: vs %.2f, vl/vr %.2f, positions %.2f, errors %.2f\n",
              report.vs_bits / ns, report.wing_bits / ns, report.position_bits / ns,
              report.error_bits / ns);
  const VsplitEncoder::FieldBits parts = position_breakdown(prepared);
  std::printf("positions: edge vector D %.2f, placement (j and offset) %.2f bits per split\n",
              parts.edge / ns, parts.placement / ns);
  std::printf("| draco_encoder | bytes | bits/vertex | pmstream / draco |\n|---|---|---|---|\n");
  std::vector<uint8_t> reference;  // -qp bits -cl 7
  for (int qp : {11, 14}) {
    for (int cl : {7, 10}) {
      const std::vector<uint8_t> d = draco_encoder_exe(path, qp, cl);
      if (d.empty()) {
        std::printf("| -qp %d -cl %d | failed | | |\n", qp, cl);
        continue;
      }
      if (qp == args.bits && cl == 7) reference = d;
      std::printf("| -qp %d -cl %d | %zu | %.2f | %.3f |\n", qp, cl, d.size(), bpv(d.size(), nv),
                  double(bytes->size()) / double(d.size()));
    }
  }
  if (reference.empty()) reference = draco_encode(*clean, args.bits, 7);
  const Timing ours = time_pm_decode(*bytes, args.runs, checksum);
  const Timing theirs = time_draco_decode(reference, args.runs);
  std::printf("decode+reconstruct: pmstream %.1f ms (CPU %.1f), Draco library %.1f ms (CPU %.1f): "
              "ratio %.2f, CPU ratio %.2f (medians of %d runs)\n",
              1e3 * ours.median_seconds, 1e3 * ours.median_cpu_seconds,
              1e3 * theirs.median_seconds, 1e3 * theirs.median_cpu_seconds,
              ours.median_seconds / theirs.median_seconds,
              ours.median_cpu_seconds / theirs.median_cpu_seconds, ours.runs);
  if (args.executables) compare_executables(*bytes, reference, args);
  if (!args.rd) return 0;

  // Rate-distortion. Our LOD at a budget: the chunks that fit (a prefix ending on a chunk).
  DecodeInfo info;
  if (!decode_pm(bytes->data(), bytes->size(), &info).is_ok()) return 1;
  std::vector<uint64_t> prefix_end;  // bytes needed for the base plus batch i
  std::vector<uint32_t> splits_after;
  uint32_t splits = 0;
  for (const ChunkSpan& c : info.chunks) {
    if (c.type == kChunkBase) {
      prefix_end.push_back(c.offset + c.size);
      splits_after.push_back(0);
    }
    if (c.type == kChunkVspl) {
      prefix_end.push_back(c.offset + c.size);
      splits_after.push_back(0);
    }
  }
  {
    const std::vector<uint32_t> plan =
        plan_batches(prepared.base_vertices(), uint32_t(prepared.vsplits.size()), encode);
    for (size_t i = 0; i < plan.size() && i + 1 < splits_after.size(); ++i) {
      splits += plan[i];
      splits_after[i + 1] = splits;
    }
  }
  MetroReference metro(*clean, args.samples, 1);
  const std::vector<double> fractions = {0.01, 0.04, 0.16, 0.64, 1.0};
  std::vector<uint64_t> chain_bytes;
  std::vector<double> chain_rms;
  uint64_t cumulative = 0;
  for (double f : fractions) {
    Mesh lod = *clean;
    if (f < 1.0) {
      std::vector<uint32_t> out(clean->indices.size());
      const size_t target = std::max<size_t>(3, size_t(f * clean->face_count()) * 3);
      const size_t n = meshopt_simplify(out.data(), clean->indices.data(), clean->indices.size(),
                                        clean->positions.data(), clean->vertex_count(),
                                        3 * sizeof(float), target, 1.0f, 0, nullptr);
      lod = compact_mesh(clean->positions.data(), clean->vertex_count(), out.data(), n);
    }
    cumulative += draco_encode(lod, args.bits, 7).size();
    chain_bytes.push_back(cumulative);
    chain_rms.push_back(metro.compare(lod).rms());
  }
  std::printf("\nrate-distortion (RMS / bbox diagonal; budget in %% of draco -qp %d -cl 7 = %zu B)\n",
              args.bits, reference.size());
  std::printf("| budget | bytes | pmstream vertices | pmstream RMS | Draco chain LOD | chain RMS | "
              "pmstream better |\n|---|---|---|---|---|---|---|\n");
  LodMesh lod;
  if (!lod.reset(prepared.base).is_ok()) return 1;
  size_t applied = 0;
  int wins = 0, rows = 0;
  // The fixed budgets, then every budget at which the chain gains a LOD: between two such
  // budgets the chain's LOD stays while ours can only get finer, so winning at each of them
  // (and at 2 %) is winning at every budget from 2 % to 100 % (if our RMS falls as LODs grow).
  std::vector<uint64_t> budgets;
  for (double pct : {2.0, 5.0, 10.0, 20.0, 30.0, 50.0, 75.0, 100.0}) {
    budgets.push_back(uint64_t(pct / 100.0 * double(reference.size())));
  }
  const size_t fixed_budgets = budgets.size();
  for (uint64_t c : chain_bytes) {
    const uint64_t at = std::max(c, budgets.front());
    if (at <= budgets[fixed_budgets - 1]) budgets.push_back(at);
  }
  int step_wins = 0, step_rows = 0;
  for (size_t b = 0; b < budgets.size(); ++b) {
    const uint64_t budget = budgets[b];
    const double pct = 100.0 * double(budget) / double(reference.size());
    size_t k = 0;
    bool any = false;
    for (size_t i = 0; i < prefix_end.size(); ++i) {
      if (prefix_end[i] <= budget) {
        k = i;
        any = true;
      }
    }
    double ours_rms = INFINITY;
    uint32_t ours_v = 0;
    if (any) {
      if (applied > splits_after[k]) {  // a chain step below a fixed budget: start again
        if (!lod.reset(prepared.base).is_ok()) return 1;
        applied = 0;
      }
      while (applied < splits_after[k]) (void)lod.refine(prepared.vsplits[applied++]);
      const Mesh m = dequantize(lod.to_mesh(), prepared.quantizer);
      ours_rms = metro.compare(m).rms();
      ours_v = lod.vertex_count();
    }
    int best = -1;
    for (size_t i = 0; i < chain_bytes.size(); ++i) {
      if (chain_bytes[i] <= budget) best = int(i);
    }
    const double chain = best >= 0 ? chain_rms[size_t(best)] : INFINITY;
    const bool better = ours_rms <= chain;
    if (b < fixed_budgets) {
      wins += better;
      ++rows;
    } else {
      step_wins += better;
      ++step_rows;
    }
    std::printf("| %s%.1f %% | %llu | %u | %.3g | %s | %.3g | %s |\n",
                b < fixed_budgets ? "" : "chain step ", pct, (unsigned long long)budget, ours_v,
                ours_rms,
                best >= 0 ? (std::to_string(int(fractions[size_t(best)] * 100)) + " %").c_str() : "none",
                chain, better ? "yes" : "no");
  }
  std::printf("pmstream at least as accurate at %d of %d chain steps (every budget 2-100 %%: %s)\n",
              step_wins, step_rows, step_wins == step_rows ? "yes" : "no");
  std::printf("pmstream at least as accurate at %d of %d budgets\n", wins, rows);
  return 0;
}

}  // namespace
}  // namespace pm

int main(int argc, char** argv) {
  pm::Args args;
  args.client = pm::default_client_path();
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--bits" && i + 1 < argc) {
      args.bits = std::atoi(argv[++i]);
    } else if (a == "--runs" && i + 1 < argc) {
      args.runs = std::atoi(argv[++i]);
    } else if (a == "--mode" && i + 1 < argc) {
      const std::string m = argv[++i];
      args.mode = m == "full" ? pm::CollapseMode::kFull
                  : m == "half" ? pm::CollapseMode::kHalfEdge
                                : pm::CollapseMode::kSegment;
    } else if (a == "--strict") {
      args.strict = true;
    } else if (a == "--samples" && i + 1 < argc) {
      args.samples = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--round-ratio" && i + 1 < argc) {
      args.round_ratio = std::atof(argv[++i]);
    } else if (a == "--fidelity") {
      args.fidelity = true;
    } else if (a == "--no-rd") {
      args.rd = false;
    } else if (a == "--no-exe") {
      args.executables = false;
    } else if (a == "--client" && i + 1 < argc) {
      args.client = argv[++i];
    } else if (a == "--snap") {
      args.snap = true;
    } else if (a == "--lattice" && i + 1 < argc) {
      args.lattice = std::string(argv[++i]) != "off";
    } else if (a == "--lattice-shift" && i + 1 < argc) {
      args.lattice_shift = std::atoi(argv[++i]);
    } else if (a == "--lattice-tolerance" && i + 1 < argc) {
      args.lattice_tolerance = std::atof(argv[++i]);
    } else if (a == "--base-faces" && i + 1 < argc) {
      const std::string v = argv[++i];
      args.base_faces = v == "auto" ? -1 : std::atoll(v.c_str());
    } else if (a == "--first-batch" && i + 1 < argc) {
      args.encode.first_batch = uint32_t(std::atoi(argv[++i]));
    } else if (a == "--growth" && i + 1 < argc) {
      args.encode.growth = std::atof(argv[++i]);
    } else if (a == "--max-batch" && i + 1 < argc) {
      args.encode.max_batch = uint32_t(std::atoi(argv[++i]));
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "usage: pm_bench_codec MESH... [--bits B] [--runs N] [--mode full|half|segment] [--strict] [--no-rd] [--fidelity] [--samples N] [--round-ratio R] [--snap] [--lattice on|off] [--lattice-shift S] [--lattice-tolerance T] [--base-faces N|auto] [--first-batch N] [--growth G] [--max-batch N] [--no-exe] [--client PATH]\n");
      return 2;
    } else {
      args.meshes.push_back(a);
    }
  }
  if (args.meshes.empty()) {
    std::fprintf(stderr, "usage: pm_bench_codec MESH... [--bits B] [--runs N] [--mode full|half|segment] [--strict] [--no-rd] [--fidelity] [--samples N] [--round-ratio R] [--snap] [--lattice on|off] [--lattice-shift S] [--lattice-tolerance T] [--base-faces N|auto] [--first-batch N] [--growth G] [--max-batch N] [--no-exe] [--client PATH]\n");
    return 2;
  }
  int status = 0;
  for (const std::string& m : args.meshes) {
    status |= args.fidelity ? pm::fidelity_table(m, args) : pm::run_mesh(m, args);
  }
  return status;
}
