#include "net_test_models.h"

#include <gtest/gtest.h>

#include "common/checksum.h"
#include "common/mesh_clean.h"
#include "common/mesh_io.h"
#include "common/pm_builder.h"
#include "common/quantize.h"
#include "test_meshes.h"

namespace pm::test {

EncodedModel encode_model(const Mesh& mesh, const EncodeOptions& options) {
  EncodedModel out;
  CleanReport report;
  Result<Mesh> clean = clean_mesh(mesh, &report);
  if (!clean) {
    ADD_FAILURE() << clean.status().message();
    return out;
  }
  Result<Quantizer> q = fit_quantizer(*clean, 12);
  if (!q) {
    ADD_FAILURE() << q.status().message();
    return out;
  }
  Result<ProgressiveMesh> pm = build_progressive_mesh(quantize(*clean, *q), *q, fast_build_options());
  if (!pm) {
    ADD_FAILURE() << pm.status().message();
    return out;
  }
  Result<std::vector<uint8_t>> bytes =
      encode_pm_file(std::move(*pm), options, &out.pm, &out.checksum);
  if (!bytes) {
    ADD_FAILURE() << bytes.status().message();
    return out;
  }
  out.bytes = std::move(*bytes);
  return out;
}

EncodedModel sphere_model(int rings, int segments, const EncodeOptions& options) {
  return encode_model(uv_sphere(rings, segments), options);
}

EncodedModel bunny_model(const EncodeOptions& options) {
  Result<Mesh> mesh = read_mesh(sample_path());
  if (!mesh) {
    ADD_FAILURE() << mesh.status().message();
    return {};
  }
  return encode_model(*mesh, options);
}

}  // namespace pm::test
