// pmstream-client info: what is in a .pm file, and its rate-distortion table.
#include <algorithm>
#include <array>
#include <cstdio>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "client/cli/cli_common.h"
#include "client/cli/commands.h"
#include "client/cli/pm_reader.h"
#include "proto/pm_format.h"

namespace pm::cli {
namespace {

constexpr const char* kCommand = "info";

const char* kInfoUsage =
    "Usage: pmstream-client info MODEL.pm [--json]\n"
    "\n"
    "Prints the header of a .pm file (version, counts, quantization, bounding box, checksum),\n"
    "the bytes of each part (signature, HEAD, BASE, VSPL batches, DONE), bits per vertex, and\n"
    "the LOD table: for the base mesh and after each batch of vertex splits, the vertex and\n"
    "face counts, the error (quadric, in squared grid units, and the RMS distance estimate in\n"
    "model units) and the bytes a client has received by then (a rate-distortion table).\n"
    "\n"
    "  --json       print one JSON object instead\n"
    "  -h, --help   this text\n"
    "\n"
    "Exit status: 0 success, 1 input error, 2 usage error, 3 internal error.\n";

struct Parts {
  uint64_t signature = kPmSignature.size();
  uint64_t head = 0, base = 0, vspl = 0, done = 0, other = 0;
  uint32_t vspl_chunks = 0;
};

Parts count_parts(const PmFile& f) {
  Parts p;
  for (const ChunkSpan& c : f.chunks) {
    if (c.type == kChunkHead) {
      p.head += c.size;
    } else if (c.type == kChunkBase) {
      p.base += c.size;
    } else if (c.type == kChunkVspl) {
      p.vspl += c.size;
      ++p.vspl_chunks;
    } else if (c.type == kChunkDone) {
      p.done += c.size;
    } else {
      p.other += c.size;
    }
  }
  return p;
}

struct Box {
  std::array<double, 3> min{0, 0, 0}, max{0, 0, 0};
};

// Bounding box, in model units, of the finest LOD received: vertex positions after every
// split (a split moves vs and adds vt).
Box finest_box(const ProgressiveMesh& pm) {
  std::vector<int32_t> pos = pm.base.positions;
  pos.resize(size_t(pm.full_vertices()) * 3);
  for (size_t i = 0; i < pm.vsplits.size(); ++i) {
    const VertexSplit& s = pm.vsplits[i];
    const size_t vt = pm.base_vertices() + i;
    for (int k = 0; k < 3; ++k) {
      pos[3 * size_t(s.vs) + k] = s.vs_position[k];
      pos[3 * vt + k] = s.vt_position[k];
    }
  }
  std::array<int32_t, 3> lo, hi;
  lo.fill(std::numeric_limits<int32_t>::max());
  hi.fill(std::numeric_limits<int32_t>::min());
  for (size_t v = 0; v < pos.size() / 3; ++v) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], pos[3 * v + k]);
      hi[k] = std::max(hi[k], pos[3 * v + k]);
    }
  }
  Box box;
  if (pos.empty()) return box;
  for (int k = 0; k < 3; ++k) {
    box.min[k] = pm.quantizer.to_model(lo[k], k);
    box.max[k] = pm.quantizer.to_model(hi[k], k);
  }
  return box;
}

struct LodRow {
  std::string batch;  // "base" or the 1-based batch number
  uint32_t vsplits = 0, vertices = 0, faces = 0;
  double error = 0, error_model = 0;
  uint64_t bytes = 0;  // stream bytes needed for this LOD
};

std::vector<LodRow> lod_rows(const PmFile& f) {
  std::vector<LodRow> rows;
  rows.push_back({"base", 0, f.pm.base_vertices(), f.pm.base_faces(), f.pm.base_error,
                  f.pm.base_error_model, f.base_end_offset});
  for (size_t k = 0; k < f.batches.size(); ++k) {
    const BatchSummary& b = f.batches[k];
    rows.push_back({std::to_string(k + 1), b.first_index + b.count, b.vertices_after, b.faces_after,
                    b.error_after, b.error_model_after, b.end_offset});
  }
  return rows;
}

std::string encoding_name(uint8_t id) {
  if (id == kBaseEncodingRaw) return "raw";
  if (id == kBaseEncodingDraco) return "draco";
  return "encoding " + std::to_string(id);
}

double bits_per_vertex(const PmFile& f) {
  const uint32_t v = f.pm.full_vertices();
  return v == 0 ? 0.0 : 8.0 * double(f.file_bytes) / v;
}

double bits_per_vsplit(const PmFile& f, const Parts& p) {
  return f.pm.vsplits.empty() ? 0.0 : 8.0 * double(p.vspl) / double(f.pm.vsplits.size());
}

nlohmann::json to_json(const PmFile& f) {
  const PmHeader& h = f.header;
  const Parts p = count_parts(f);
  const Box box = finest_box(f.pm);
  nlohmann::json chunks = nlohmann::json::array();
  for (const ChunkSpan& c : f.chunks) {
    chunks.push_back({{"type", chunk_type_name(c.type)}, {"offset", c.offset}, {"size", c.size}});
  }
  nlohmann::json lods = nlohmann::json::array();
  for (const LodRow& r : lod_rows(f)) {
    lods.push_back({{"batch", r.batch},
                    {"vsplits", r.vsplits},
                    {"vertices", r.vertices},
                    {"faces", r.faces},
                    {"error", r.error},
                    {"error_model", r.error_model},
                    {"bytes", r.bytes}});
  }
  return {
      {"file", f.path},
      {"file_bytes", f.file_bytes},
      {"complete", f.complete},
      {"header",
       {{"version_major", h.version_major},
        {"version_minor", h.version_minor},
        {"flags", h.flags},
        {"bits", h.quantizer.bits},
        {"origin", h.quantizer.origin},
        {"step", h.quantizer.step},
        {"base_vertices", h.base_vertices},
        {"base_faces", h.base_faces},
        {"vsplit_count", h.vsplit_count},
        {"full_vertices", h.full_vertices},
        {"full_faces", h.full_faces},
        {"batch_count", h.batch_count},
        {"finest_checksum", h.finest_checksum},
        {"base_error", h.base_error},
        {"base_error_model", h.base_error_model}}},
      {"bbox", {{"min", box.min}, {"max", box.max}}},
      {"received", {{"vsplits", f.pm.vsplits.size()}, {"batches", f.batches.size()}}},
      {"bytes",
       {{"total", f.file_bytes},
        {"signature", p.signature},
        {"header", p.head},
        {"base", p.base},
        {"vsplits", p.vspl},
        {"done", p.done},
        {"other", p.other}}},
      {"chunks", chunks},
      {"base_encoding", encoding_name(f.base_encoding)},
      {"bits_per_vertex", bits_per_vertex(f)},
      {"vsplit_bits_per_split", bits_per_vsplit(f, p)},
      {"lods", lods},
  };
}

void print_human(const PmFile& f) {
  const PmHeader& h = f.header;
  const Parts p = count_parts(f);
  const Box box = finest_box(f.pm);
  const Quantizer& q = h.quantizer;
  std::printf("file         %s: %llu bytes, %s\n", f.path.c_str(), (unsigned long long)f.file_bytes,
              f.complete ? "complete" : "PARTIAL (no DONE chunk)");
  std::printf("format       .pm version %u.%u, flags 0x%08x\n", unsigned(h.version_major),
              unsigned(h.version_minor), unsigned(h.flags));
  std::printf("quantizer    %d bits, grid step %.6g, origin (%.6g, %.6g, %.6g)\n", q.bits, q.step,
              q.origin[0], q.origin[1], q.origin[2]);
  std::printf("bbox         (%.6g, %.6g, %.6g) to (%.6g, %.6g, %.6g)%s\n", box.min[0], box.min[1],
              box.min[2], box.max[0], box.max[1], box.max[2],
              f.complete ? "" : " (finest LOD received)");
  std::printf("base mesh    %u vertices, %u faces, %s, error %.6g (quadric) = %.6g model units\n",
              h.base_vertices, h.base_faces, encoding_name(f.base_encoding).c_str(),
              double(h.base_error), double(h.base_error_model));
  std::printf("vsplits      %u in %u batches", h.vsplit_count, h.batch_count);
  if (!f.complete) std::printf(" (received %zu in %zu)", f.pm.vsplits.size(), f.batches.size());
  std::printf("\nfull mesh    %u vertices, %u faces, checksum 0x%08x\n", h.full_vertices,
              h.full_faces, unsigned(h.finest_checksum));
  std::printf("bytes        signature %llu, HEAD %llu, BASE %llu, VSPL %llu (%u chunks), DONE %llu",
              (unsigned long long)p.signature, (unsigned long long)p.head,
              (unsigned long long)p.base, (unsigned long long)p.vspl, p.vspl_chunks,
              (unsigned long long)p.done);
  if (p.other != 0) std::printf(", other %llu", (unsigned long long)p.other);
  std::printf("\nbits/vertex  %.1f (file over full vertices); %.1f bits per vertex split\n",
              bits_per_vertex(f), bits_per_vsplit(f, p));
  std::printf("\nLODs (base mesh, then after each batch; bytes = stream bytes needed):\n");
  std::printf("%6s %9s %9s %9s %14s %14s %11s\n", "batch", "vsplits", "vertices", "faces",
              "error(quad)", "error(model)", "bytes");
  for (const LodRow& r : lod_rows(f)) {
    std::printf("%6s %9u %9u %9u %14.6g %14.6g %11llu\n", r.batch.c_str(), r.vsplits, r.vertices,
                r.faces, r.error, r.error_model, (unsigned long long)r.bytes);
  }
}

}  // namespace

int run_info(const std::vector<std::string>& args) {
  ArgCursor cur(args);
  std::string input;
  bool json = false;
  while (cur.next()) {
    const std::string& name = cur.name();
    if (name == "-h" || name == "--help") {
      std::fputs(kInfoUsage, stdout);
      return kExitOk;
    }
    if (name == "--json") {
      if (Status s = cur.no_value(); !s) return usage_error(kCommand, s.message());
      json = true;
    } else if (cur.is_option()) {
      return usage_error(kCommand, "unknown option '" + name + "'");
    } else if (!input.empty()) {
      return usage_error(kCommand, "more than one input file ('" + input + "' and '" + name + "')");
    } else {
      input = name;
    }
  }
  if (input.empty()) return usage_error(kCommand, "no .pm file given");

  Result<PmFile> file = read_pm_file(input);
  if (!file) return fail(kCommand, file.status());
  if (json) {
    std::cout << to_json(*file).dump(2) << "\n";
  } else {
    print_human(*file);
  }
  std::fflush(stdout);
  std::cout.flush();
  return kExitOk;
}

}  // namespace pm::cli
