#include "server/precompute/build_args.h"

#include <charconv>
#include <cstdint>
#include <limits>
#include <optional>

#include "common/quantize.h"
#include "proto/pm_format.h"

namespace pm {
namespace {

// Whole-string integer parse; from_chars rejects signs, spaces and trailing junk for us.
bool parse_int(const std::string& text, int64_t min, int64_t max, int64_t* out) {
  int64_t v = 0;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, v);
  if (ec != std::errc() || ptr != end || v < min || v > max) return false;
  *out = v;
  return true;
}

}  // namespace

std::string build_usage() {
  return "Usage: pmstream-build INPUT -o OUT.pm [options]\n"
         "\n"
         "Builds a progressive mesh (base mesh + vertex splits) from a triangle mesh and writes\n"
         "it as a .pm file. INPUT is .obj, .ply, .stl, .off, .gltf or .glb; it is cleaned\n"
         "(welded, degenerate and duplicate faces dropped, oriented, made manifold) and\n"
         "quantized first.\n"
         "\n"
         "Options:\n"
         "  -o, --output OUT.pm   output file (required)\n"
         "  --bits B              quantization bits per coordinate, 8..24 (default 14)\n"
         "  --base-faces N|auto   stop simplifying at N faces or fewer; 0: as far as the mesh\n"
         "                        can go; auto (default): 1/200 of the faces, 128 to 4096 (the\n"
         "                        coarsest splits cost more to send than a Draco base)\n"
         "  --metric area|average quadric weighting: area-weighted sum (default) or Chen-Hu\n"
         "                        area-weighted average\n"
         "  --mode full|half|segment\n"
         "                        full: merged vertex at the optimal grid point (default);\n"
         "                        half: merged vertex stays at an endpoint; segment: at one of\n"
         "                        17 points on the edge (about 30 % smaller coded stream)\n"
         "  --lattice S           full mode: merged vertices on the lattice the coder sends\n"
         "                        cheaply (steps of 1/2^S of the edge, S = 4, 5 or 6): with 4,\n"
         "                        15-23 % smaller streams, and more accurate LODs per byte\n"
         "                        received, but +10-100 % RMS at equal vertex counts\n"
         "  --base-encoding draco|raw\n"
         "                        how the base mesh is stored: Draco-compressed (default) or raw\n"
         "  --vsplit-encoding coded|raw\n"
         "                        how the vertex splits are stored: range-coded against the\n"
         "                        current mesh (default) or 44-byte raw records\n"
         "  --format 1.M          write format 1.M, for decoders of that version: only its\n"
         "                        encodings (default: the newest, 1." + std::to_string(kPmVersionMinor) + ")\n"
         "  --json                print the statistics as one JSON object instead of the summary\n"
         "  --fast                plain quadric simplification, 1.3-1.7x faster to build; the\n"
         "                        default adds volume preservation, a memoryless error term and\n"
         "                        a grid search, for 10-25 % lower RMS error (bench/RESULTS.md)\n"
         "  --quiet               no progress bar and no summary (errors and --json still print)\n"
         "  -h, --help            this text\n"
         "\n"
         "Exit status: 0 success, 1 input or output error, 2 usage error, 3 internal error.\n";
}

Result<BuildArgs> parse_build_args(const std::vector<std::string>& args) {
  BuildArgs out;
  bool have_input = false;
  bool have_output = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    // Accept "--opt=value" as well as "--opt value".
    std::string name = a;
    std::string value;
    bool inline_value = false;
    if (a.rfind("--", 0) == 0) {
      const size_t eq = a.find('=');
      if (eq != std::string::npos) {
        name = a.substr(0, eq);
        value = a.substr(eq + 1);
        inline_value = true;
      }
    }
    auto take_value = [&]() -> Status {
      if (inline_value) return Status::ok();
      if (i + 1 >= args.size()) return Status::invalid_argument(name + " needs a value");
      value = args[++i];
      return Status::ok();
    };
    auto no_value = [&]() -> Status {
      if (inline_value) return Status::invalid_argument(name + " takes no value");
      return Status::ok();
    };

    if (name == "-h" || name == "--help") {
      out.help = true;
      return out;
    } else if (name == "-o" || name == "--output") {
      PM_RETURN_IF_ERROR(take_value());
      if (value.empty()) return Status::invalid_argument(name + " needs a file name");
      out.precompute.output = value;
      have_output = true;
    } else if (name == "--bits") {
      PM_RETURN_IF_ERROR(take_value());
      int64_t bits = 0;
      if (!parse_int(value, kMinQuantBits, kMaxQuantBits, &bits)) {
        return Status::invalid_argument("--bits must be an integer in " +
                                        std::to_string(kMinQuantBits) + ".." +
                                        std::to_string(kMaxQuantBits) + " (got '" + value + "')");
      }
      out.precompute.bits = int(bits);
    } else if (name == "--base-faces") {
      PM_RETURN_IF_ERROR(take_value());
      int64_t n = 0;
      if (value == "auto") {
        out.precompute.auto_base_faces = true;
      } else if (parse_int(value, 0, std::numeric_limits<uint32_t>::max(), &n)) {
        out.precompute.auto_base_faces = false;
        out.precompute.build.base_faces = uint32_t(n);
      } else {
        return Status::invalid_argument(
            "--base-faces must be a non-negative integer or auto (got '" + value + "')");
      }
    } else if (name == "--metric") {
      PM_RETURN_IF_ERROR(take_value());
      if (value == "area") {
        out.precompute.build.metric = QuadricMetric::kArea;
      } else if (value == "average") {
        out.precompute.build.metric = QuadricMetric::kAreaAverage;
      } else {
        return Status::invalid_argument("--metric must be 'area' or 'average' (got '" + value +
                                        "')");
      }
    } else if (name == "--mode") {
      PM_RETURN_IF_ERROR(take_value());
      if (value == "full") {
        out.precompute.build.mode = CollapseMode::kFull;
      } else if (value == "half") {
        out.precompute.build.mode = CollapseMode::kHalfEdge;
      } else if (value == "segment") {
        out.precompute.build.mode = CollapseMode::kSegment;
      } else {
        return Status::invalid_argument("--mode must be 'full', 'half' or 'segment' (got '" +
                                        value + "')");
      }
    } else if (name == "--lattice") {
      PM_RETURN_IF_ERROR(take_value());
      int64_t shift = 0;
      if (!parse_int(value, kOffsetStepShift, kMaxLatticeShift, &shift)) {
        return Status::invalid_argument("--lattice must be " + std::to_string(kOffsetStepShift) +
                                        ", " + std::to_string(kOffsetStepShift + 1) + " or " +
                                        std::to_string(kMaxLatticeShift) + " (got '" + value + "')");
      }
      out.precompute.build.lattice_placement = true;
      out.precompute.build.lattice_shift = int(shift);
    } else if (name == "--base-encoding") {
      PM_RETURN_IF_ERROR(take_value());
      if (value == "draco") {
        out.precompute.encode.base_encoding = BaseEncoding::kDraco;
      } else if (value == "raw") {
        out.precompute.encode.base_encoding = BaseEncoding::kRaw;
      } else {
        return Status::invalid_argument("--base-encoding must be 'draco' or 'raw' (got '" + value +
                                        "')");
      }
    } else if (name == "--format") {
      PM_RETURN_IF_ERROR(take_value());
      const std::optional<uint16_t> minor = parse_format_version(value);
      if (!minor || *minor > kPmVersionMinor) {
        return Status::invalid_argument("--format must be a version from 1.0 to " +
                                        version_string(kPmVersionMajor, kPmVersionMinor) +
                                        " (got '" + value + "')");
      }
      out.precompute.encode.format_minor = *minor;
    } else if (name == "--vsplit-encoding") {
      PM_RETURN_IF_ERROR(take_value());
      if (value == "coded") {
        out.precompute.encode.vsplit_encoding = VsplitEncoding::kCoded;
      } else if (value == "raw") {
        out.precompute.encode.vsplit_encoding = VsplitEncoding::kRaw;
      } else {
        return Status::invalid_argument("--vsplit-encoding must be 'coded' or 'raw' (got '" +
                                        value + "')");
      }
    } else if (name == "--fast") {
      // Plain area-weighted QEM: the quality terms off, metric and mode as chosen.
      PM_RETURN_IF_ERROR(no_value());
      const BuildOptions fast = fast_build_options();
      out.precompute.build.preserve_volume = fast.preserve_volume;
      out.precompute.build.memoryless_weight = fast.memoryless_weight;
      out.precompute.build.snap_search = fast.snap_search;
    } else if (name == "--json") {
      PM_RETURN_IF_ERROR(no_value());
      out.json = true;
    } else if (name == "--quiet") {
      PM_RETURN_IF_ERROR(no_value());
      out.quiet = true;
    } else if (a.size() > 1 && a[0] == '-') {
      return Status::invalid_argument("unknown option '" + a + "'");
    } else {
      if (have_input) {
        return Status::invalid_argument("more than one input file ('" + out.precompute.input +
                                        "' and '" + a + "')");
      }
      out.precompute.input = a;
      have_input = true;
    }
  }
  if (!have_input) return Status::invalid_argument("no input mesh file given");
  if (!have_output) return Status::invalid_argument("no output file given (use -o OUT.pm)");
  if (out.precompute.output == out.precompute.input) {
    return Status::invalid_argument("the output file would overwrite the input file");
  }
  return out;
}

}  // namespace pm
