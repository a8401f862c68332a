#include "server/precompute/precompute.h"

#include <algorithm>
#include <chrono>
#include <utility>

#include "common/checksum.h"
#include "common/mesh_io.h"
#include "common/pm.h"
#include "proto/pm_format.h"

namespace pm {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

}  // namespace

uint32_t default_base_faces(uint32_t faces) {
  return std::min(std::clamp(faces / 200, 128u, 4096u), faces / 4);
}

Status run_precompute(const PrecomputeOptions& options, PrecomputeReport* report,
                      const PrecomputeProgress& progress) {
  PrecomputeReport local;
  PrecomputeReport& r = report ? *report : local;
  r = PrecomputeReport{};
  auto tick = [&](const char* stage, double fraction) {
    if (progress) progress(stage, fraction);
  };

  tick("read", 0);
  Clock::time_point t = Clock::now();
  // read_mesh names the file in its messages already.
  PM_ASSIGN_OR_RETURN(Mesh input, read_mesh(options.input));
  r.seconds.read = seconds_since(t);
  r.clean.input_vertices = input.vertex_count();
  r.clean.input_faces = input.face_count();
  r.ignored = input.ignored;

  tick("clean", 0);
  t = Clock::now();
  Result<Mesh> cleaned = clean_mesh(input, &r.clean);
  if (!cleaned) return cleaned.status().with_context(options.input);
  r.seconds.clean = seconds_since(t);
  input = Mesh{};  // the raw soup is no longer needed; keep peak memory down

  tick("quantize", 0);
  t = Clock::now();
  Result<Quantizer> quantizer = fit_quantizer(*cleaned, options.bits);
  if (!quantizer) return quantizer.status().with_context(options.input);
  r.quantizer = *quantizer;
  QuantizedMesh grid = quantize(*cleaned, *quantizer);
  cleaned = Mesh{};
  r.seconds.quantize = seconds_since(t);

  tick("build", 0);
  t = Clock::now();
  BuildOptions build = options.build;
  if (options.auto_base_faces) build.base_faces = default_base_faces(grid.face_count());
  r.base_faces_asked = build.base_faces;
  build.progress = [&](double f) { tick("build", f); };
  Result<ProgressiveMesh> pm = build_progressive_mesh(grid, *quantizer, build, &r.build);
  if (!pm) return pm.status().with_context(options.input);
  r.seconds.build = seconds_since(t);
  grid = QuantizedMesh{};
  r.base_vertices = pm->base_vertices();
  r.base_faces = pm->base_faces();
  r.vsplits = uint32_t(pm->vsplits.size());
  r.full_vertices = pm->full_vertices();
  r.full_faces = lod_face_counts(*pm).back();
  r.base_error = pm->base_error;
  r.base_error_model = pm->base_error_model;

  // Draco renumbers the base mesh, and the PM must follow before the checksum is taken
  // (see prepare_for_encoding); raw needs nothing.
  tick("base", 0);
  t = Clock::now();
  Result<EncodedBase> base = prepare_for_encoding(*pm, options.encode);
  if (!base) return base.status().with_context(options.input + ": base mesh encoding");
  r.seconds.base = seconds_since(t);

  // The header carries the checksum of the finest LOD as a client rebuilds it. The coded
  // encoder applies every split to the base, as a client does (which also proves every split
  // applies), so the checksum comes from its mesh (encode_pm_with_checksum): no rebuild of its
  // own. The "checksum" stage is kept for the progress and the report (its time is in encode).
  tick("checksum", 0);
  tick("encode", 0);
  t = Clock::now();
  const auto not_reconstructed = [&](const Status& s) {
    return Status::internal("the built PM does not reconstruct: " + s.message())
        .with_context(options.input);
  };
  // encode_pm asserts validity only in debug builds; check here so release builds fail cleanly.
  Status valid = validate_pm(*pm);
  if (!valid) {
    // As before: a PM that does not reconstruct says so first.
    Result<uint32_t> checksum = finest_lod_checksum(*pm);
    if (!checksum) return not_reconstructed(checksum.status());
    return Status::internal("the built PM is invalid: " + valid.message())
        .with_context(options.input);
  }
  EncodeReport encoded;
  Result<std::vector<uint8_t>> written =
      encode_pm_with_checksum(*pm, options.encode, *base, &r.finest_checksum, &encoded);
  if (!written) return not_reconstructed(written.status());
  const std::vector<uint8_t>& bytes = *written;
  r.base_encoding = encoded.base_encoding;
  r.base_chunk_bytes = encoded.base_chunk_bytes;
  r.batches = uint32_t(plan_batches(r.base_vertices, r.vsplits, options.encode).size());
  r.bytes = bytes.size();
  r.seconds.encode = seconds_since(t);

  tick("write", 0);
  t = Clock::now();
  PM_RETURN_IF_ERROR(write_pm_file(options.output, bytes));
  r.seconds.write = seconds_since(t);
  tick("write", 1);
  return Status::ok();
}

}  // namespace pm
