// pmstream-client decode: .pm file -> mesh file of one LOD.
#include <cinttypes>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "client/cli/cli_common.h"
#include "client/cli/commands.h"
#include "client/cli/lod_select.h"
#include "client/cli/lod_writer.h"
#include "client/cli/pm_reader.h"

namespace pm::cli {
namespace {

constexpr const char* kCommand = "decode";

const char* kDecodeUsage =
    "Usage: pmstream-client decode MODEL.pm [--faces N | --vertices N | --error E] -o OUT\n"
    "\n"
    "Rebuilds one level of detail of a progressive mesh and writes it as binary PLY (.ply) or\n"
    "OBJ (.obj), with positions in model units.\n"
    "\n"
    "  --faces N      the finest LOD with at most N faces\n"
    "  --vertices N   the finest LOD with at most N vertices\n"
    "  --error E      the coarsest LOD (fewest vertex splits) whose error estimate, in model\n"
    "                 units (RMS distance, see 'info'), is at most E\n"
    "  (none)         the full mesh; its checksum is verified against the file header\n"
    "  -o, --output OUT.ply|OUT.obj   output file (required)\n"
    "  -h, --help     this text\n"
    "\n"
    "If even the base mesh has more faces or vertices than asked for, the base mesh is written\n"
    "and a warning printed. A file cut off at a chunk boundary after the base mesh decodes as\n"
    "far as it goes (with a warning); any other damage is an error.\n"
    "Exit status: 0 success, 1 input or output error, 2 usage error, 3 internal error.\n";

struct DecodeArgs {
  std::string input;
  std::string output;
  LodTarget target;
};

// Returns 0 to go on, or the exit code (help printed, usage error).
int parse(const std::vector<std::string>& args, DecodeArgs* out) {
  ArgCursor cur(args);
  int targets = 0;
  while (cur.next()) {
    const std::string& name = cur.name();
    if (name == "-h" || name == "--help") {
      std::fputs(kDecodeUsage, stdout);
      return -1;
    }
    if (name == "-o" || name == "--output") {
      Result<std::string> v = cur.value();
      if (!v) return usage_error(kCommand, v.status().message());
      out->output = *v;
    } else if (name == "--faces" || name == "--vertices") {
      Result<std::string> v = cur.value();
      if (!v) return usage_error(kCommand, v.status().message());
      Result<uint64_t> n = parse_count(name, *v);
      if (!n) return usage_error(kCommand, n.status().message());
      out->target.kind =
          name == "--faces" ? LodTarget::Kind::kMaxFaces : LodTarget::Kind::kMaxVertices;
      out->target.count = *n;
      ++targets;
    } else if (name == "--error") {
      Result<std::string> v = cur.value();
      if (!v) return usage_error(kCommand, v.status().message());
      Result<double> e = parse_non_negative(name, *v);
      if (!e) return usage_error(kCommand, e.status().message());
      out->target.kind = LodTarget::Kind::kMaxError;
      out->target.error = *e;
      ++targets;
    } else if (cur.is_option()) {
      return usage_error(kCommand, "unknown option '" + name + "'");
    } else if (!out->input.empty()) {
      return usage_error(kCommand,
                         "more than one input file ('" + out->input + "' and '" + name + "')");
    } else {
      out->input = name;
    }
  }
  if (out->input.empty()) return usage_error(kCommand, "no .pm file given");
  if (out->output.empty()) return usage_error(kCommand, "no output file given (use -o OUT.ply)");
  if (targets > 1) {
    return usage_error(kCommand, "give at most one of --faces, --vertices and --error");
  }
  const std::string ext = file_extension(out->output);
  if (ext != ".ply" && ext != ".obj") {
    return usage_error(kCommand, out->output + ": output must end in .ply or .obj");
  }
  return 0;
}

const char* target_text(const LodTarget& t) {
  switch (t.kind) {
    case LodTarget::Kind::kMaxFaces:
      return "faces";
    case LodTarget::Kind::kMaxVertices:
      return "vertices";
    default:
      return "error";
  }
}

}  // namespace

int run_decode(const std::vector<std::string>& args) {
  DecodeArgs a;
  if (const int rc = parse(args, &a); rc != 0) return rc < 0 ? kExitOk : rc;

  // The full mesh is the decoder's own (last_mesh), so the split records need not be kept (a
  // third of the memory on large meshes), unless the decoder could not track the mesh.
  const bool all = a.target.kind == LodTarget::Kind::kAll;
  Result<PmFile> file = read_pm_file(a.input, a.target, /*keep_splits=*/!all);
  if (file && all && !file->last_mesh) file = read_pm_file(a.input, a.target, true);
  if (!file) return fail(kCommand, file.status());
  const PmFile& f = *file;
  const ProgressiveMesh& pm = f.pm;
  const size_t received = f.vsplits_received;
  if (!f.complete && !f.stopped) {
    std::fprintf(stderr,
                 "%s %s: warning: %s is a partial stream (%zu of %u vertex splits, no DONE "
                 "chunk); decoding what is there\n",
                 kProgram, kCommand, a.input.c_str(), received, f.header.vsplit_count);
  }

  const LodChoice choice = all ? LodChoice{received, true} : choose_lod(pm, a.target);
  // A batch's error_model_after is its last record's (PROTOCOL.md 3.3).
  const double error = choice.vsplits < received ? lod_error_model(pm, choice.vsplits)
                       : f.batches.empty()         ? double(f.header.base_error_model)
                                                   : double(f.batches.back().error_model_after);
  if (!choice.satisfied) {
    if (a.target.kind == LodTarget::Kind::kMaxError) {
      std::fprintf(stderr,
                   "%s %s: warning: no LOD in %s has error <= %g; writing the finest one there "
                   "is (error %g)\n",
                   kProgram, kCommand, a.input.c_str(), a.target.error, error);
    } else {
      std::fprintf(stderr,
                   "%s %s: warning: the base mesh of %s already has more than %" PRIu64
                   " %s; writing the base mesh\n",
                   kProgram, kCommand, a.input.c_str(), a.target.count, target_text(a.target));
    }
  }

  // The decoder already holds the mesh after every split received; other LODs are rebuilt.
  const bool tracked = choice.vsplits == received && f.last_mesh.has_value();
  Result<QuantizedMesh> rebuilt = tracked ? Result<QuantizedMesh>(std::move(*(*file).last_mesh))
                                          : rebuild_lod(pm, choice.vsplits, a.input);
  if (!rebuilt) return fail(kCommand, rebuilt.status());
  const QuantizedMesh& grid = *rebuilt;

  // Only the finest LOD has a checksum in the header; it proves the whole stream rebuilt.
  const bool finest = f.complete && choice.vsplits == f.header.vsplit_count;
  if (finest) {
    if (Status s = check_finest_checksum(grid, f.header.finest_checksum, a.input); !s) {
      return fail(kCommand, s);
    }
  }

  const uint32_t vertices = grid.vertex_count(), faces = grid.face_count();
  if (Status s = write_lod(std::move(*rebuilt), pm, a.output); !s) return fail(kCommand, s);
  std::printf("%s: %u vertices, %u faces (%zu of %zu vertex splits%s), error %.6g model units%s\n",
              a.output.c_str(), vertices, faces, choice.vsplits,
              f.stopped ? size_t(f.header.vsplit_count) : received,
              f.complete || f.stopped ? "" : " received", error, finest ? ", checksum ok" : "");
  return kExitOk;
}

}  // namespace pm::cli
