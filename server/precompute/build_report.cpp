#include "server/precompute/build_report.h"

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

}  // namespace

std::string format_build_summary(const BuildArgs& args, const PrecomputeReport& r,
                                 uint64_t peak_memory_bytes) {
  const PrecomputeOptions& o = args.precompute;
  const StageSeconds& s = r.seconds;
  std::ostringstream out;
  out << "input       " << o.input << ": " << r.clean.input_vertices << " vertices, "
      << r.clean.input_faces << " faces\n";
  out << "cleaned     " << r.clean.output_vertices << " vertices, " << r.clean.output_faces
      << " faces (" << describe_clean(r.clean) << ")\n";
  out << "quantized   " << o.bits << " bits, grid step " << fmt("%.6g", r.quantizer.step)
      << " model units\n";
  out << "options     metric " << metric_name(o.build.metric) << ", mode "
      << mode_name(o.build.mode) << ", base encoding " << encoding_name(o.encode.base_encoding)
      << ", vsplit encoding " << vsplit_encoding_name(o.encode.vsplit_encoding) << ", base faces "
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
  return out.str();
}

nlohmann::json build_report_json(const BuildArgs& args, const PrecomputeReport& r,
                                 uint64_t peak_memory_bytes) {
  const PrecomputeOptions& o = args.precompute;
  nlohmann::json clean = nlohmann::json::object();
  for (const auto& [name, n] : clean_counters(r.clean)) clean[name] = n;
  const StageSeconds& s = r.seconds;
  return {
      {"input", o.input},
      {"output", o.output},
      {"input_vertices", r.clean.input_vertices},
      {"input_faces", r.clean.input_faces},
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
        {"vsplit_encoding", vsplit_encoding_name(o.encode.vsplit_encoding)}}},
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
