#include "server/precompute/build_report.h"

#include <algorithm>
#include <cstdio>
#include <sstream>
#include <utility>
#include <vector>

namespace pm {
namespace {

const char* metric_name(QuadricMetric m) { return m == QuadricMetric::kArea ? "area" : "average"; }
const char* mode_name(CollapseMode m) {
  return m == CollapseMode::kFull ? "full" : m == CollapseMode::kHalfEdge ? "half" : "segment";
}
const char* vsplit_encoding_name(VsplitEncoding e) {
  return e == VsplitEncoding::kCoded ? "coded" : "raw";
}
const char* encoding_name(BaseEncoding e) { return e == BaseEncoding::kDraco ? "draco" : "raw"; }

std::string fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}

// The non-zero clean-up counters, in the order clean_mesh applies them.
std::vector<std::pair<const char*, uint32_t>> clean_counters(const CleanReport& c) {
  return {
      {"welded_vertices", c.welded_vertices},   {"unreferenced_vertices", c.unreferenced_vertices},
      {"degenerate_faces", c.degenerate_faces}, {"duplicate_faces", c.duplicate_faces},
      {"flipped_faces", c.flipped_faces},       {"cut_edges", c.cut_edges},
      {"split_vertices", c.split_vertices}};
}

std::string describe_clean(const CleanReport& c) {
  const std::vector<std::pair<uint32_t, const char*>> parts = {
      {c.welded_vertices, "vertices welded"},
      {c.unreferenced_vertices, "unreferenced vertices dropped"},
      {c.degenerate_faces, "degenerate faces dropped"},
      {c.duplicate_faces, "duplicate faces dropped"},
      {c.flipped_faces, "faces flipped to a consistent orientation"},
      {c.cut_edges, "non-manifold edges cut"},
      {c.split_vertices, "non-manifold vertices split"}};
  std::string out;
  for (const auto& [n, what] : parts) {
    if (n == 0) continue;
    out += out.empty() ? "" : ", ";
    out += std::to_string(n) + " " + what;
  }
  return out.empty() ? "nothing to fix" : out;
}

std::string hex32(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%08x", unsigned(v));
  return buf;
}

double bytes_per_vsplit(const PrecomputeReport& r) {
  return r.vsplits == 0 ? 0.0 : double(r.bytes) / r.vsplits;
}

std::string percent(uint64_t part, uint64_t whole) {
  return fmt("%.0f %%", whole == 0 ? 0.0 : 100.0 * double(part) / double(whole));
}

// "1 closed component" / "500 closed components".
std::string count_of(uint64_t n, const char* one, const char* many) {
  return std::to_string(n) + " " + (n == 1 ? one : many);
}

}  // namespace

SimplificationCheck check_simplification(const PrecomputeReport& r, int bits) {
  SimplificationCheck out;
  const BuildStats& b = r.build;
  const uint64_t base = r.base_faces, faces = r.clean.output_faces;
  const uint64_t asked = r.base_faces_asked;
  out.poor = base > asked && base > kPoorBaseMinFaces &&
             (double(base) > kPoorBaseShare * double(faces) ||
              (asked > 0 && base > kPoorBaseTargetRatio * asked));
  if (!out.poor) return out;
  // A cause is named when it accounts for at least a quarter of the base mesh's faces.
  auto explains = [&](uint64_t n) { return 4 * n >= base; };
  std::vector<std::string> reasons, hints;

  // Separate parts never merge, and each keeps 4 faces (closed) or 1 (open) at the least.
  const uint64_t at_minimum = 4 * uint64_t(b.closed_at_minimum) + b.open_at_minimum;
  const uint64_t open = b.components - b.closed_components;
  const uint64_t least = 4 * uint64_t(b.closed_components) + open;
  if (b.components > 1 && explains(at_minimum)) {
    // "500 of 500 components are closed and at their minimum of 4 faces each (2000 faces)"
    std::string s = std::to_string(b.closed_at_minimum + b.open_at_minimum) + " of " +
                    std::to_string(b.components) + " components are ";
    if (b.open_at_minimum == 0) {
      s += "closed and at their minimum of 4 faces each";
    } else if (b.closed_at_minimum == 0) {
      s += "open and down to one triangle each";
    } else {
      s += "at their minimum: " + std::to_string(b.closed_at_minimum) +
           " closed ones of 4 faces each and " + std::to_string(b.open_at_minimum) +
           " open ones of one triangle";
    }
    reasons.push_back(s + " (" + std::to_string(at_minimum) + " faces)");
    out.causes.push_back("components_at_minimum");
  } else if (b.components > 1 && explains(least)) {
    reasons.push_back("the mesh has " + std::to_string(b.components) + " separate components (" +
                      std::to_string(b.closed_components) + " closed), which keep at least " +
                      std::to_string(least) + " faces");
    out.causes.push_back("components");
  }
  if (!out.causes.empty()) {
    hints.push_back("separate parts never merge: join or drop small parts to simplify further");
  }
  // Parts a few grid steps across: the grid has few points to move a vertex to.
  if (b.small_components > 0 && explains(b.small_component_faces)) {
    reasons.push_back(count_of(b.small_components, "component spans", "components span") +
                      " at most " + std::to_string(kSmallComponentSteps) +
                      " grid steps and keep " + std::to_string(b.small_component_faces) +
                      " faces");
    out.causes.push_back("small_components");
  }
  if (b.unsimplified_components > 0 && explains(b.unsimplified_faces) && reasons.empty()) {
    reasons.push_back(count_of(b.unsimplified_components, "component", "components") + " (" +
                      std::to_string(b.unsimplified_faces) + " faces) had no legal collapse");
    out.causes.push_back("unsimplified_components");
  }
  // Slivers: named when the geometry checks refused collapses for degenerate triangles.
  const uint64_t refusals = uint64_t(b.rejected_link) + b.rejected_geometry;
  if (b.zero_area_faces > 0 && b.rejected_degenerate > 0 &&
      2 * (uint64_t(b.rejected_degenerate) + b.rejected_needle) >= refusals) {
    reasons.push_back(std::to_string(b.zero_area_faces) + " input faces have zero area on the grid, and " +
                      std::to_string(b.rejected_degenerate + b.rejected_needle) +
                      " collapses were refused for degenerate or needle triangles");
    out.causes.push_back("zero_area_faces");
  }
  // Both causes above are the grid being too coarse for the part: one hint for either.
  const bool small = std::find(out.causes.begin(), out.causes.end(), "small_components") !=
                     out.causes.end();
  const bool flat = std::find(out.causes.begin(), out.causes.end(), "zero_area_faces") !=
                    out.causes.end();
  if ((small || flat) && bits < kMaxQuantBits) {
    const char* parts = small && flat ? "small and thin parts"
                        : small       ? "small parts"
                                      : "thin parts";
    hints.push_back("more --bits (now " + std::to_string(bits) + ", up to " +
                    std::to_string(kMaxQuantBits) + ") gives " + parts + " room to simplify");
  }
  // Non-manifold input: the clean-up's cuts and splits leave borders that must not be pinched.
  if ((r.clean.cut_edges > 0 || r.clean.split_vertices > 0) && b.rejected_border > 0) {
    reasons.push_back("the clean-up cut " + std::to_string(r.clean.cut_edges) +
                      " non-manifold edges and split " + std::to_string(r.clean.split_vertices) +
                      " vertices, and " + std::to_string(b.rejected_border) +
                      " collapses were refused for joining two borders");
    out.causes.push_back("non_manifold_input");
  }

  out.summary = "the base mesh keeps " + std::to_string(base) + " of " + std::to_string(faces) +
                " faces (" + percent(base, faces) + ", asked for " +
                (r.base_faces_asked == 0 ? std::string("as few as possible")
                                         : "<= " + std::to_string(r.base_faces_asked)) +
                ")";
  if (reasons.empty()) reasons.push_back("no single cause in the counts");
  for (size_t i = 0; i < reasons.size(); ++i) out.summary += (i == 0 ? ": " : "; ") + reasons[i];

  // The refusals, largest first (at most three).
  std::vector<std::pair<uint32_t, const char*>> refused = {
      {b.rejected_wing, "would leave a vertex too few faces"},
      {b.rejected_common, "failed the link condition"},
      {b.rejected_border, "would join two borders"},
      {b.rejected_valence, "had an end of over 1024 faces"},
      {b.rejected_degenerate, "would make a zero-area triangle"},
      {b.rejected_foldover, "would flip a triangle"},
      {b.rejected_needle, "would make a needle"}};
  std::stable_sort(refused.begin(), refused.end(),
                   [](const auto& x, const auto& y) { return x.first > y.first; });
  for (size_t i = 0; i < 3 && refused[i].first > 0; ++i) {
    out.refused += (i == 0 ? "refused collapses: " : ", ") + std::to_string(refused[i].first) +
                   " " + refused[i].second;
  }
  for (size_t i = 0; i < hints.size(); ++i) out.hint += (i == 0 ? "" : "; ") + hints[i];
  return out;
}

std::string format_build_summary(const BuildArgs& args, const PrecomputeReport& r,
                                 uint64_t peak_memory_bytes) {
  const PrecomputeOptions& o = args.precompute;
  const StageSeconds& s = r.seconds;
  std::ostringstream out;
  out << "input       " << o.input << ": " << r.clean.input_vertices << " vertices, "
      << r.clean.input_faces << " faces\n";
  if (!r.ignored.empty()) {
    // A textured or coloured model streams as its shape only: say so before anyone wonders.
    out << "ignored     ";
    for (size_t i = 0; i < r.ignored.size(); ++i) out << (i == 0 ? "" : ", ") << r.ignored[i];
    out << " (only positions and faces are kept)\n";
  }
  out << "cleaned     " << r.clean.output_vertices << " vertices, " << r.clean.output_faces
      << " faces (" << describe_clean(r.clean) << ")\n";
  out << "quantized   " << o.bits << " bits, grid step " << fmt("%.6g", r.quantizer.step)
      << " model units\n";
  out << "options     metric " << metric_name(o.build.metric) << ", mode "
      << mode_name(o.build.mode) << ", base encoding " << encoding_name(o.encode.base_encoding)
      << ", vsplit encoding " << vsplit_encoding_name(o.encode.vsplit_encoding) << ", format "
      << version_string(kPmVersionMajor, o.encode.format_minor) << ", base faces "
      << (r.base_faces_asked == 0 ? std::string("as few as possible")
                                  : "<= " + std::to_string(r.base_faces_asked))
      << (o.auto_base_faces ? " (auto)" : "")
      << "\n";
  out << "base mesh   " << r.base_vertices << " vertices, " << r.base_faces << " faces, error "
      << fmt("%.6g", r.base_error)
      << " (quadric, grid units^2) = " << fmt("%.6g", r.base_error_model) << " model units\n";
  out << "            stored " << encoding_name(r.base_encoding) << " in a " << r.base_chunk_bytes
      << "-byte BASE chunk\n";
  out << "vsplits     " << r.vsplits << " in " << r.batches
      << " batches; collapses rejected: " << r.build.rejected_link << " by the link condition, "
      << r.build.rejected_geometry << " by geometry checks\n";
  const BuildStats& b = r.build;
  out << "            link: " << b.rejected_wing << " wing, " << b.rejected_common
      << " common neighbour, " << b.rejected_border << " border, " << b.rejected_valence
      << " valence; geometry: " << b.rejected_degenerate << " degenerate, "
      << b.rejected_foldover << " foldover, " << b.rejected_needle << " needle\n";
  out << "components  " << b.components << " (" << b.closed_components << " closed), "
      << b.closed_at_minimum + b.open_at_minimum << " at their minimum, "
      << b.unsimplified_components << " not simplified; " << b.zero_area_faces
      << " zero-area faces\n";
  out << "full mesh   " << r.full_vertices << " vertices, " << r.full_faces << " faces, checksum "
      << hex32(r.finest_checksum) << "\n";
  out << "output      " << o.output << ": " << r.bytes << " bytes, "
      << fmt("%.2f", bytes_per_vsplit(r)) << " bytes per vsplit\n";
  out << "seconds     read " << fmt("%.3f", s.read) << ", clean " << fmt("%.3f", s.clean)
      << ", quantize " << fmt("%.3f", s.quantize) << ", build " << fmt("%.3f", s.build) << ", base "
      << fmt("%.3f", s.base) << ", checksum " << fmt("%.3f", s.checksum) << ", encode "
      << fmt("%.3f", s.encode) << ", write " << fmt("%.3f", s.write) << "; total "
      << fmt("%.3f", s.total()) << "\n";
  out << "peak memory " << fmt("%.1f", double(peak_memory_bytes) / (1 << 20)) << " MiB (RSS)\n";
  const SimplificationCheck check = check_simplification(r, o.bits);
  if (check.poor) {
    out << "warning: " << check.summary << "\n";
    if (!check.refused.empty()) out << "         " << check.refused << "\n";
    if (!check.hint.empty()) out << "hint:    " << check.hint << "\n";
  }
  return out.str();
}

nlohmann::json build_report_json(const BuildArgs& args, const PrecomputeReport& r,
                                 uint64_t peak_memory_bytes) {
  const PrecomputeOptions& o = args.precompute;
  nlohmann::json clean = nlohmann::json::object();
  for (const auto& [name, n] : clean_counters(r.clean)) clean[name] = n;
  const StageSeconds& s = r.seconds;
  const BuildStats& b = r.build;
  const SimplificationCheck check = check_simplification(r, o.bits);
  return {
      {"input", o.input},
      {"output", o.output},
      {"input_vertices", r.clean.input_vertices},
      {"input_faces", r.clean.input_faces},
      {"ignored", r.ignored},
      {"cleaned_vertices", r.clean.output_vertices},
      {"cleaned_faces", r.clean.output_faces},
      {"clean", clean},
      {"options",
       {{"bits", o.bits},
        {"base_faces", r.base_faces_asked},
        {"base_faces_auto", o.auto_base_faces},
        {"metric", metric_name(o.build.metric)},
        {"mode", mode_name(o.build.mode)},
        {"fast", o.build.memoryless_weight == 0 && !o.build.preserve_volume && !o.build.snap_search},
        {"base_encoding", encoding_name(o.encode.base_encoding)},
        {"vsplit_encoding", vsplit_encoding_name(o.encode.vsplit_encoding)},
        {"format", version_string(kPmVersionMajor, o.encode.format_minor)}}},
      {"quantization_step", r.quantizer.step},
      {"base_vertices", r.base_vertices},
      {"base_faces", r.base_faces},
      {"base_encoding", encoding_name(r.base_encoding)},
      {"base_chunk_bytes", r.base_chunk_bytes},
      {"vsplits", r.vsplits},
      {"full_vertices", r.full_vertices},
      {"full_faces", r.full_faces},
      {"batches", r.batches},
      {"collapses", r.build.collapses},
      {"rejected_link", r.build.rejected_link},
      {"rejected_geometry", r.build.rejected_geometry},
      {"rejected",
       {{"border", b.rejected_border},
        {"common_neighbour", b.rejected_common},
        {"wing", b.rejected_wing},
        {"valence", b.rejected_valence},
        {"degenerate", b.rejected_degenerate},
        {"foldover", b.rejected_foldover},
        {"needle", b.rejected_needle}}},
      {"components",
       {{"count", b.components},
        {"closed", b.closed_components},
        {"closed_at_minimum", b.closed_at_minimum},
        {"open_at_minimum", b.open_at_minimum},
        {"unsimplified", b.unsimplified_components},
        {"unsimplified_faces", b.unsimplified_faces},
        {"small", b.small_components},
        {"small_faces", b.small_component_faces}}},
      {"zero_area_faces", b.zero_area_faces},
      {"base_face_share",
       r.clean.output_faces == 0 ? 0.0 : double(r.base_faces) / r.clean.output_faces},
      {"poor_simplification", check.poor},
      {"warning", check.summary},
      {"warning_causes", check.causes},
      {"warning_hint", check.hint},
      {"base_error", r.base_error},
      {"base_error_model", r.base_error_model},
      {"finest_checksum", r.finest_checksum},
      {"bytes", r.bytes},
      {"bytes_per_vsplit", bytes_per_vsplit(r)},
      {"seconds", s.total()},
      {"stage_seconds",
       {{"read", s.read},
        {"clean", s.clean},
        {"quantize", s.quantize},
        {"build", s.build},
        {"base", s.base},
        {"checksum", s.checksum},
        {"encode", s.encode},
        {"write", s.write}}},
      {"peak_memory_bytes", peak_memory_bytes},
  };
}

}  // namespace pm
