// libFuzzer target for the mesh file parsers (common/mesh_io_*.cpp) and the whole precompute
// pipeline behind them: clean_mesh, quantize, build_progressive_mesh, reconstruction with
// LodMesh, encode_pm and decode_pm.
//
// Input: byte 0 is a control byte, the rest is the file.
//   bits 0-2: format, (value % 6): OBJ, PLY, STL, glTF (JSON), GLB, OFF
//   bit 3:    quadric metric (area / area average); bit 4: collapse mode (full / half-edge)
//   bits 5-7: quantization bits, kBits[value]
// Any Status error is fine. Findings are crashes, sanitizer reports, leaks, timeouts, and
// broken contracts (abort with a message): clean_mesh's output is an oriented manifold and its
// report adds up; a PM built from it is valid, reconstructs the quantized mesh exactly (up to
// vertex and face order) and survives an encode/decode round trip.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "common/checksum.h"
#include "common/lod_mesh.h"
#include "common/mesh_clean.h"
#include "common/mesh_io_internal.h"
#include "common/pm_builder.h"
#include "common/quantize.h"
#include "pm_test_util.h"
#include "proto/pm_file.h"

namespace pm {
namespace {

constexpr size_t kMaxInputSize = 1 << 20;
// clean_mesh is near-linear, but glTF instancing can turn a small file into a huge mesh.
constexpr uint32_t kMaxCleanFaces = 1 << 18;
constexpr uint32_t kMaxBuildFaces = 5000;  // the builder and the round trip are slower
constexpr std::array<int, 8> kBits = {8, 10, 12, 14, 16, 18, 20, 24};
// glTF buffer URIs resolve against this folder, which does not exist: the fuzzer must not read
// the files around it.
constexpr const char* kGltfBaseDir = "/nonexistent-pm-fuzz-dir";

[[noreturn]] void fail(const char* what, const Status& status = Status::ok()) {
  std::fprintf(stderr, "mesh_read_fuzzer: %s %s\n", what, status.message().c_str());
  std::abort();
}

Result<Mesh> parse(std::string_view file, uint8_t format) {
  switch (format) {
    case 0:
      return mesh_io::parse_obj(file);
    case 1:
      return mesh_io::parse_ply(file);
    case 2:
      return mesh_io::parse_stl(file);
    case 3:
      return mesh_io::parse_gltf(file, false, kGltfBaseDir);
    case 4:
      return mesh_io::parse_gltf(file, true, kGltfBaseDir);
    default:
      return mesh_io::parse_off(file);
  }
}

// The checks read_mesh() adds after every parser (mesh_io.cpp validate()): faces, indices in
// range, finite coordinates of the vertices faces use (NaN/Inf in an unused vertex is accepted,
// clean_mesh drops it). The pipeline after read_mesh may rely on them.
bool read_mesh_accepts(const Mesh& m) {
  if (m.indices.empty() || m.indices.size() % 3 != 0 || m.positions.size() % 3 != 0) return false;
  for (uint32_t i : m.indices) {
    if (i >= m.vertex_count()) return false;
    const float* p = &m.positions[size_t(i) * 3];
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) return false;
  }
  return true;
}

void check_clean(const Mesh& in, const Mesh& out, const CleanReport& r) {
  if (!is_oriented_manifold(out.indices.data(), out.face_count(), out.vertex_count())) {
    fail("clean_mesh returned a mesh that is not an oriented manifold");
  }
  const uint64_t vertices =
      uint64_t(r.input_vertices) - r.welded_vertices - r.unreferenced_vertices + r.split_vertices;
  const uint64_t faces = uint64_t(r.input_faces) - r.degenerate_faces - r.duplicate_faces;
  if (r.input_vertices != in.vertex_count() || r.input_faces != in.face_count() ||
      r.output_vertices != out.vertex_count() || r.output_faces != out.face_count() ||
      vertices != r.output_vertices || faces != r.output_faces) {
    fail("clean_mesh report does not add up");
  }
}

void build_and_reconstruct(const Mesh& cleaned, uint8_t control) {
  Result<Quantizer> quantizer = fit_quantizer(cleaned, kBits[control >> 5]);
  if (!quantizer.is_ok()) return;
  const QuantizedMesh grid = quantize(cleaned, *quantizer);
  BuildOptions options;
  options.metric = (control & 8) ? QuadricMetric::kAreaAverage : QuadricMetric::kArea;
  options.mode = (control & 16) ? CollapseMode::kHalfEdge : CollapseMode::kFull;
  Result<ProgressiveMesh> pm = build_progressive_mesh(grid, *quantizer, options);
  if (!pm.is_ok()) return;  // e.g. quantization made the input unusable
  const Status valid = validate_pm(*pm);
  if (!valid.is_ok()) fail("the builder made a PM that validate_pm refuses:", valid);

  // Every split applies, and the finest LOD is the quantized input.
  LodMesh lod;
  Status s = lod.reset(pm->base);
  if (!s.is_ok()) fail("LodMesh refuses the builder's base mesh:", s);
  for (const VertexSplit& split : pm->vsplits) {
    s = lod.refine(split);
    if (!s.is_ok()) fail("LodMesh refuses a split of the builder:", s);
  }
  s = lod.validate();
  if (!s.is_ok()) fail("validate after the full reconstruction:", s);
  if (test::triangle_keys(lod.to_mesh()) != test::triangle_keys(grid)) {
    fail("the finest LOD is not the quantized input");
  }

  // What pmstream-build writes must decode to the same PM.
  const uint32_t checksum = mesh_checksum(lod.to_mesh());
  const std::vector<uint8_t> bytes = encode_pm(*pm, checksum, EncodeOptions{4, 2, 256});
  DecodeInfo info;
  Result<ProgressiveMesh> decoded = decode_pm(bytes.data(), bytes.size(), &info);
  if (!decoded.is_ok()) fail("decode_pm refuses encode_pm's output:", decoded.status());
  if (!info.complete || decoded->vsplits.size() != pm->vsplits.size() ||
      decoded->base.indices != pm->base.indices || decoded->base.positions != pm->base.positions) {
    fail("encode_pm/decode_pm round trip changed the PM");
  }
}

void run(std::string_view file, uint8_t control) {
  Result<Mesh> mesh = parse(file, uint8_t((control & 7) % 6));
  if (!mesh.is_ok() || !read_mesh_accepts(*mesh)) return;
  if (mesh->face_count() > kMaxCleanFaces) return;
  CleanReport report;
  Result<Mesh> cleaned = clean_mesh(*mesh, &report);
  if (!cleaned.is_ok()) return;
  check_clean(*mesh, *cleaned, report);
  if (cleaned->face_count() < kMaxBuildFaces) build_and_reconstruct(*cleaned, control);
}

}  // namespace
}  // namespace pm

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1 || size > pm::kMaxInputSize) return -1;
  // Own copy of exactly the file bytes, so ASan catches any read past the end.
  // (A std::string would hide a 1-byte overread behind its terminating NUL.)
  const std::vector<char> file(data + 1, data + size);
  pm::run(std::string_view(file.data(), file.size()), data[0]);
  return 0;
}
