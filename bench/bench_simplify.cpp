// pm_bench_simplify: pmstream's progressive mesh against meshoptimizer, OpenMesh and CGAL.
// Every tool gets the same input (read, cleaned, quantized to 14 bits and dequantized); the
// program prints their times and the Metro error (metro.h) of their meshes at a few face
// counts, as text tables or as JSON (--json). See bench/RESULTS.md.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <exception>
#include <fstream>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "bench/metro.h"
#include "bench/metro_self_test.h"
#include "bench/simplifier.h"
#include "bench/timing.h"
#include "common/mesh_clean.h"
#include "common/mesh_io.h"
#include "common/peak_rss.h"
#include "common/quantize.h"

namespace pm {
namespace {

constexpr int kQuantBits = 14;

struct Args {
  std::vector<std::string> meshes;
  std::vector<double> levels = {1, 5, 10, 25};  // percent of the input faces
  uint64_t samples = 0;                         // per direction; 0: 10 per face
  uint64_t seed = 1;
  int max_runs = 5;
  bool skip_pmstream = false, skip_meshopt = false, skip_openmesh = false, skip_cgal = false;
  bool json = false, self_test = false;
  std::string json_out;  // also write the JSON here
};

const char kUsage[] =
    "usage: pm_bench_simplify MESH... [--levels 1,5,10,25] [--samples N] [--runs N]\n"
    "                         [--seed S] [--skip-pmstream] [--skip-meshopt] [--skip-openmesh]\n"
    "                         [--skip-cgal] [--json] [--json-out FILE]\n"
    "       pm_bench_simplify --self-test\n"
    "  --levels   face targets in percent of the cleaned input (default 1,5,10,25)\n"
    "  --samples  Metro samples per direction (default: 10 per face of the denser mesh)\n"
    "  --runs     most timed runs per tool; the median is reported (default 5; slow tools\n"
    "             run fewer times: 3 if a run takes over 0.5 s, 1 over 5 s)\n"
    "  --json     print JSON instead of tables (progress always goes to stderr)\n"
    "  --json-out write the JSON to FILE as well as printing the tables\n";

bool parse_args(int argc, char** argv, Args* a, std::string* error) {
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) {
        *error = std::string(name) + " needs a value";
        return nullptr;
      }
      return argv[++i];
    };
    if (s == "--levels") {
      const char* v = value("--levels");
      if (!v) return false;
      a->levels.clear();
      std::stringstream ss(v);
      std::string item;
      while (std::getline(ss, item, ',')) {
        char* end = nullptr;
        const double p = std::strtod(item.c_str(), &end);
        if (end == item.c_str() || *end || !(p > 0 && p <= 100)) {
          *error = "bad level '" + item + "' (want a percentage in (0, 100])";
          return false;
        }
        a->levels.push_back(p);
      }
      if (a->levels.empty()) {
        *error = "--levels is empty";
        return false;
      }
    } else if (s == "--samples" || s == "--seed" || s == "--runs") {
      const char* v = value(s.c_str());
      if (!v) return false;
      char* end = nullptr;
      const unsigned long long n = std::strtoull(v, &end, 10);
      if (end == v || *end || (s == "--runs" && (n < 1 || n > 99))) {
        *error = "bad value for " + s + ": " + v;
        return false;
      }
      if (s == "--samples") a->samples = n;
      if (s == "--seed") a->seed = n;
      if (s == "--runs") a->max_runs = int(n);
    } else if (s == "--json-out") {
      const char* v = value("--json-out");
      if (!v) return false;
      a->json_out = v;
    } else if (s == "--skip-pmstream") {
      a->skip_pmstream = true;
    } else if (s == "--skip-meshopt") {
      a->skip_meshopt = true;
    } else if (s == "--skip-openmesh") {
      a->skip_openmesh = true;
    } else if (s == "--skip-cgal") {
      a->skip_cgal = true;
    } else if (s == "--json") {
      a->json = true;
    } else if (s == "--self-test") {
      a->self_test = true;
    } else if (s == "-h" || s == "--help") {
      *error = "";
      return false;
    } else if (!s.empty() && s[0] == '-') {
      *error = "unknown option " + s;
      return false;
    } else {
      a->meshes.push_back(s);
    }
  }
  if (a->meshes.empty() && !a->self_test) {
    *error = "no mesh given";
    return false;
  }
  return true;
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const size_t colon = line.find(':');
      if (colon != std::string::npos) return line.substr(line.find_first_not_of(' ', colon + 1));
    }
  }
  return "unknown";
}

std::string base_name(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

struct LevelScore {
  uint32_t faces = 0;
  MetroResult metro;
  double metro_seconds = 0;
};

struct ToolScore {
  SimplifyResult run;
  std::vector<LevelScore> levels;  // same order as Args::levels
};

struct MeshReport {
  std::string file;
  CleanReport clean;
  uint32_t faces = 0;  // after cleaning: the 100 % of the levels
  uint32_t vertices = 0;
  double diagonal = 0;
  uint64_t samples = 0;
  std::vector<uint32_t> targets;
  std::vector<ToolScore> tools;
  std::string error;  // the mesh could not be prepared
  double prepare_seconds = 0, metro_index_seconds = 0;
};

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Best peer (every tool but pmstream) at level l by `key`; -1 if none has a result.
int best_peer(const MeshReport& m, size_t l, const std::function<double(const LevelScore&)>& key) {
  int best = -1;
  for (size_t t = 0; t < m.tools.size(); ++t) {
    const ToolScore& ts = m.tools[t];
    if (ts.run.tool.rfind("pmstream", 0) == 0 || !ts.run.error.empty()) continue;
    if (best < 0 || key(ts.levels[l]) < key(m.tools[size_t(best)].levels[l])) best = int(t);
  }
  return best;
}

const ToolScore* find_tool(const MeshReport& m, const std::string& name) {
  for (const ToolScore& t : m.tools) {
    if (t.run.tool == name && t.run.error.empty()) return &t;
  }
  return nullptr;
}

MeshReport run_mesh(const std::string& path, const Args& args) {
  MeshReport rep;
  rep.file = base_name(path);
  const double t0 = now_seconds();
  // Same input for every tool: read, clean, quantize to the PM grid, back to floats.
  Result<Mesh> read = read_mesh(path);
  if (!read.is_ok()) {
    rep.error = read.status().message();
    return rep;
  }
  Result<Mesh> cleaned = clean_mesh(*read, &rep.clean);
  if (!cleaned.is_ok()) {
    rep.error = cleaned.status().with_context(path).message();
    return rep;
  }
  Result<Quantizer> quantizer = fit_quantizer(*cleaned, kQuantBits);
  if (!quantizer.is_ok()) {
    rep.error = quantizer.status().with_context(path).message();
    return rep;
  }
  const QuantizedMesh quantized = quantize(*cleaned, *quantizer);
  const Mesh input = dequantize(quantized, *quantizer);
  rep.faces = input.face_count();
  rep.vertices = input.vertex_count();
  for (double p : args.levels) {
    rep.targets.push_back(std::max<uint32_t>(1, uint32_t(std::lround(rep.faces * p / 100.0))));
  }
  rep.prepare_seconds = now_seconds() - t0;

  const double t1 = now_seconds();
  MetroReference metro(input, args.samples, args.seed);
  rep.metro_index_seconds = now_seconds() - t1;
  rep.diagonal = metro.diagonal();
  rep.samples = args.samples ? args.samples : 10 * uint64_t(rep.faces);
  std::fprintf(stderr, "%s: %u faces after cleaning, Metro index %.2f s\n", rep.file.c_str(),
               rep.faces, rep.metro_index_seconds);

  const SimplifyOptions options{args.max_runs};
  std::vector<std::pair<std::string, std::function<SimplifyResult()>>> tools;
  tools.reserve(6);  // (also keeps GCC 12's -Warray-bounds false positive on the first insert away)
  if (!args.skip_pmstream) {
    // The default (quality) options, and the fast preset (plain area-weighted QEM).
    tools.emplace_back("pmstream", [&] {
      return simplify_pmstream(quantized, *quantizer, rep.targets, options, BuildOptions{},
                               "pmstream");
    });
    tools.emplace_back("pmstream-fast", [&] {
      return simplify_pmstream(quantized, *quantizer, rep.targets, options,
                               fast_build_options(), "pmstream-fast");
    });
  }
  if (!args.skip_meshopt) {
    tools.emplace_back("meshopt", [&] { return simplify_meshopt(input, rep.targets, options); });
  }
  if (!args.skip_openmesh) {
    tools.emplace_back("openmesh", [&] { return simplify_openmesh(input, rep.targets, options); });
  }
  if (!args.skip_cgal) {
    tools.emplace_back("cgal-lt", [&] {
      return simplify_cgal(input, rep.targets, CgalPolicy::kLindstromTurk, options);
    });
    tools.emplace_back("cgal-gh", [&] {
      return simplify_cgal(input, rep.targets, CgalPolicy::kGarlandHeckbert, options);
    });
  }

  for (auto& [name, simplify] : tools) {
    ToolScore ts;
    std::fprintf(stderr, "  %-9s ...", name.c_str());
    std::fflush(stderr);
    try {
      ts.run = simplify();
    } catch (const std::exception& e) {
      ts.run = SimplifyResult{};
      ts.run.tool = name;
      ts.run.error = std::string("exception: ") + e.what();
    }
    if (ts.run.error.empty()) {
      std::fprintf(stderr, " %.3f s (%d runs), Metro", ts.run.seconds, ts.run.runs);
      for (size_t l = 0; l < ts.run.levels.size(); ++l) {
        LevelScore ls;
        ls.faces = ts.run.levels[l].face_count();
        const double m0 = now_seconds();
        ls.metro = metro.compare(ts.run.levels[l]);
        ls.metro_seconds = now_seconds() - m0;
        std::fprintf(stderr, " %.2f", ls.metro_seconds);
        ts.levels.push_back(ls);
        ts.run.levels[l] = Mesh{};  // the mesh is no longer needed
      }
      std::fprintf(stderr, " s\n");
    } else {
      std::fprintf(stderr, " error: %s\n", ts.run.error.c_str());
    }
    rep.tools.push_back(std::move(ts));
  }
  return rep;
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

void print_table(const MeshReport& m, const Args& args) {
  std::printf("\n== %s ==\n", m.file.c_str());
  if (!m.error.empty()) {
    std::printf("error: %s\n", m.error.c_str());
    return;
  }
  const CleanReport& c = m.clean;
  std::printf(
      "input %u vertices / %u faces; cleaned %u / %u (welded %u, unreferenced %u, "
      "degenerate %u, duplicate %u, cut edges %u, split vertices %u)\n",
      c.input_vertices, c.input_faces, c.output_vertices, c.output_faces, c.welded_vertices,
      c.unreferenced_vertices, c.degenerate_faces, c.duplicate_faces, c.cut_edges,
      c.split_vertices);
  std::printf(
      "%d-bit grid; bbox diagonal %.6g; Metro %llu samples per direction, seed %llu; "
      "errors relative to the diagonal\n",
      kQuantBits, m.diagonal, (unsigned long long)m.samples, (unsigned long long)args.seed);
  std::printf(
      "wall, cpu: seconds of wall and process CPU time, medians of `runs`; pmstream = full PM "
      "build, peers = run to the smallest level;\nsetup = building the tool's mesh (not in "
      "wall/cpu); "
      "heap = peak heap growth of the first run over the input, MiB (its mesh, work "
      "arrays and output)\n\n");

  std::string head = "tool       runs   setup     wall      cpu    heap";
  std::string sub = "                                                 ";
  for (size_t l = 0; l < args.levels.size(); ++l) {
    char buf[96];
    std::snprintf(buf, sizeof buf, " | %5g%% = %-7u %-9s %-9s", args.levels[l], m.targets[l], "",
                  "");
    head += buf;
    sub += " |     faces       RMS      Haus";
  }
  std::printf("%s\n%s\n", head.c_str(), sub.c_str());
  for (const ToolScore& t : m.tools) {
    if (!t.run.error.empty()) {
      std::printf("%-9s  error: %s\n", t.run.tool.c_str(), t.run.error.c_str());
      continue;
    }
    char buf[128];
    std::snprintf(buf, sizeof buf, "%-9s %5d %7s %8.3f %8.3f %7s", t.run.tool.c_str(), t.run.runs,
                  t.run.setup_seconds > 0 ? fmt("%.3f", t.run.setup_seconds).c_str() : "-",
                  t.run.seconds, t.run.cpu_seconds,
                  t.run.peak_heap_bytes >= 0
                      ? fmt("%.1f", double(t.run.peak_heap_bytes) / (1 << 20)).c_str()
                      : "-");
    std::string row = buf;
    for (size_t l = 0; l < t.levels.size(); ++l) {
      const LevelScore& s = t.levels[l];
      // '*' marks a tool that stayed above the target (it could not simplify further).
      std::snprintf(buf, sizeof buf, " | %9u%c %8.2e %8.2e", s.faces,
                    s.faces > m.targets[l] ? '*' : ' ', s.metro.rms(), s.metro.hausdorff());
      row += buf;
    }
    std::printf("%s\n", row.c_str());
  }

  const ToolScore* ours = find_tool(m, "pmstream");
  std::printf("\npmstream / best peer (below 1 = pmstream better):\n");
  if (!ours) {
    std::printf("  n/a (pmstream has no result)\n");
  } else {
    for (size_t l = 0; l < args.levels.size(); ++l) {
      const int br = best_peer(m, l, [](const LevelScore& s) { return s.metro.rms(); });
      const int bh = best_peer(m, l, [](const LevelScore& s) { return s.metro.hausdorff(); });
      if (br < 0) continue;
      const LevelScore& o = ours->levels[l];
      std::printf("  %5g%%: RMS ratio %.3f (best %s %.2e)   Hausdorff ratio %.3f (best %s %.2e)\n",
                  args.levels[l], o.metro.rms() / m.tools[size_t(br)].levels[l].metro.rms(),
                  m.tools[size_t(br)].run.tool.c_str(), m.tools[size_t(br)].levels[l].metro.rms(),
                  o.metro.hausdorff() / m.tools[size_t(bh)].levels[l].metro.hausdorff(),
                  m.tools[size_t(bh)].run.tool.c_str(),
                  m.tools[size_t(bh)].levels[l].metro.hausdorff());
    }
    if (const ToolScore* mo = find_tool(m, "meshopt")) {
      std::printf(
          "  time: pmstream full build / meshopt to %g%%: wall %.3f / %.3f s = %.1fx, "
          "cpu %.3f / %.3f s = %.1fx\n",
          *std::min_element(args.levels.begin(), args.levels.end()), ours->run.seconds,
          mo->run.seconds, ours->run.seconds / mo->run.seconds, ours->run.cpu_seconds,
          mo->run.cpu_seconds, ours->run.cpu_seconds / mo->run.cpu_seconds);
    }
  }
  bool any_note = false;
  for (const ToolScore& t : m.tools) {
    if (t.run.note.empty()) continue;
    if (!any_note) std::printf("notes:\n");
    any_note = true;
    std::printf("  %s: %s\n", t.run.tool.c_str(), t.run.note.c_str());
  }
}

nlohmann::json to_json(const MeshReport& m, const Args& args) {
  nlohmann::json j;
  j["file"] = m.file;
  if (!m.error.empty()) {
    j["error"] = m.error;
    return j;
  }
  const CleanReport& c = m.clean;
  j["input"] = {{"vertices", c.input_vertices}, {"faces", c.input_faces}};
  j["clean"] = {{"vertices", c.output_vertices},
                {"faces", c.output_faces},
                {"welded_vertices", c.welded_vertices},
                {"unreferenced_vertices", c.unreferenced_vertices},
                {"degenerate_faces", c.degenerate_faces},
                {"duplicate_faces", c.duplicate_faces},
                {"cut_edges", c.cut_edges},
                {"split_vertices", c.split_vertices}};
  j["quant_bits"] = kQuantBits;
  j["diagonal"] = m.diagonal;
  j["metro"] = {{"samples_per_direction", m.samples},
                {"seed", args.seed},
                {"rms", "max of the two one-sided RMS, / diagonal"},
                {"hausdorff", "max of the two one-sided maxima, / diagonal"},
                {"index_seconds", m.metro_index_seconds}};
  j["levels_percent"] = args.levels;
  j["targets"] = m.targets;
  nlohmann::json tools = nlohmann::json::array();
  for (const ToolScore& t : m.tools) {
    nlohmann::json tj;
    tj["tool"] = t.run.tool;
    if (!t.run.error.empty()) {
      tj["error"] = t.run.error;
      tools.push_back(tj);
      continue;
    }
    tj["runs"] = t.run.runs;
    tj["seconds"] = t.run.seconds;
    tj["cpu_seconds"] = t.run.cpu_seconds;
    tj["setup_seconds"] = t.run.setup_seconds;
    tj["peak_heap_bytes"] = t.run.peak_heap_bytes;
    if (!t.run.note.empty()) tj["note"] = t.run.note;
    nlohmann::json levels = nlohmann::json::array();
    for (size_t l = 0; l < t.levels.size(); ++l) {
      const LevelScore& s = t.levels[l];
      const double d = s.metro.diagonal;
      nlohmann::json lj = {{"percent", args.levels[l]},
                           {"target", m.targets[l]},
                           {"faces", s.faces},
                           {"rms", s.metro.rms()},
                           {"hausdorff", s.metro.hausdorff()},
                           {"rms_original_to_simplified", s.metro.reference_to_mesh.rms / d},
                           {"rms_simplified_to_original", s.metro.mesh_to_reference.rms / d},
                           {"max_original_to_simplified", s.metro.reference_to_mesh.max / d},
                           {"max_simplified_to_original", s.metro.mesh_to_reference.max / d},
                           {"mean_original_to_simplified", s.metro.reference_to_mesh.mean / d},
                           {"mean_simplified_to_original", s.metro.mesh_to_reference.mean / d},
                           {"metro_seconds", s.metro_seconds}};
      if (!t.run.level_seconds.empty()) lj["seconds"] = t.run.level_seconds[l];
      levels.push_back(lj);
    }
    tj["levels"] = levels;
    tools.push_back(tj);
  }
  j["tools"] = tools;

  if (const ToolScore* ours = find_tool(m, "pmstream")) {
    nlohmann::json ratios = nlohmann::json::array();
    for (size_t l = 0; l < args.levels.size(); ++l) {
      const int br = best_peer(m, l, [](const LevelScore& s) { return s.metro.rms(); });
      const int bh = best_peer(m, l, [](const LevelScore& s) { return s.metro.hausdorff(); });
      if (br < 0) continue;
      const ToolScore& r = m.tools[size_t(br)];
      const ToolScore& h = m.tools[size_t(bh)];
      ratios.push_back(
          {{"percent", args.levels[l]},
           {"rms_ratio", ours->levels[l].metro.rms() / r.levels[l].metro.rms()},
           {"rms_best_peer", r.run.tool},
           {"hausdorff_ratio", ours->levels[l].metro.hausdorff() / h.levels[l].metro.hausdorff()},
           {"hausdorff_best_peer", h.run.tool}});
    }
    j["ratios"] = ratios;
    if (const ToolScore* mo = find_tool(m, "meshopt")) {
      j["time_ratio_pm_build_vs_meshopt_smallest"] = ours->run.seconds / mo->run.seconds;
      j["cpu_time_ratio_pm_build_vs_meshopt_smallest"] =
          ours->run.cpu_seconds / mo->run.cpu_seconds;
    }
  }
  return j;
}

}  // namespace
}  // namespace pm

int main(int argc, char** argv) {
  using namespace pm;
  Args args;
  std::string error;
  if (!parse_args(argc, argv, &args, &error)) {
    if (!error.empty()) std::fprintf(stderr, "pm_bench_simplify: %s\n", error.c_str());
    std::fputs(kUsage, error.empty() ? stdout : stderr);
    return error.empty() ? 0 : 2;
  }
  if (args.self_test) {
    const int failed = run_metro_self_test();
    if (failed || args.meshes.empty()) return failed ? 1 : 0;
  }
  try {
    std::vector<MeshReport> reports;
    for (const std::string& path : args.meshes) {
      reports.push_back(run_mesh(path, args));
      if (!args.json) print_table(reports.back(), args);
    }
    const uint64_t peak_rss = peak_rss_bytes();
    if (args.json || !args.json_out.empty()) {
      nlohmann::json j;
      std::string cmd;
      for (int i = 0; i < argc; ++i) cmd += (i ? " " : "") + base_name(argv[i]);
      const std::time_t now = std::time(nullptr);
      char date[32];
      std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
      j["date"] = date;
      j["machine"] = {{"hardware_threads", std::thread::hardware_concurrency()},
                      {"cpu", cpu_model()}};
      j["command"] = cmd;
      // Peak of the whole process (all tools and Metro), not of pmstream alone.
      j["process_peak_rss_kib"] = peak_rss / 1024;
      nlohmann::json meshes = nlohmann::json::array();
      for (const MeshReport& r : reports) meshes.push_back(to_json(r, args));
      j["meshes"] = meshes;
      if (args.json) std::cout << j.dump(2) << "\n";
      if (!args.json_out.empty()) {
        std::ofstream out(args.json_out);
        out << j.dump(2) << "\n";
        if (!out) {
          std::fprintf(stderr, "pm_bench_simplify: cannot write %s\n", args.json_out.c_str());
          return 1;
        }
      }
    }
    if (!args.json) {
      std::printf("\nprocess peak RSS (all tools and Metro together): %.1f MiB\n",
                  double(peak_rss) / (1 << 20));
    }
    bool any_error = false;
    for (const MeshReport& r : reports) any_error |= !r.error.empty();
    return any_error ? 1 : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pm_bench_simplify: %s\n", e.what());
    return 1;
  }
}
