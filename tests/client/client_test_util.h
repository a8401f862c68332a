// Shared by the client tests: progressive meshes of real and generated meshes, render buffers
// rebuilt from scratch (the reference), and a renderer's copy that applies a ChangeSet.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "client/lib/render_mesh.h"
#include "common/lod_mesh.h"
#include "common/mesh_clean.h"
#include "common/mesh_io.h"
#include "common/pm.h"
#include "common/pm_builder.h"
#include "common/quantize.h"
#include "proto/pm_file.h"
#include "test_meshes.h"

namespace pm::test {

struct NamedPm {
  std::string name;
  ProgressiveMesh pm;  // as a client decodes it (renumbered for the Draco base)
  std::vector<uint8_t> bytes;  // its .pm stream
};

// Cleans, quantizes (14 bits) and builds with the fast options, then encodes (small batches, so
// that even small meshes have several; Draco base, raw splits) and decodes back: the PM is
// exactly what a client gets.
inline NamedPm make_named_pm(const std::string& name, const Mesh& input) {
  NamedPm out;
  out.name = name;
  CleanReport report;
  Result<Mesh> clean = clean_mesh(input, &report);
  EXPECT_TRUE(clean.is_ok()) << name << ": " << clean.status().message();
  if (!clean) return out;
  Result<Quantizer> q = fit_quantizer(*clean, 14);
  EXPECT_TRUE(q.is_ok()) << q.status().message();
  Result<ProgressiveMesh> built = build_progressive_mesh(quantize(*clean, *q), *q, fast_build_options());
  EXPECT_TRUE(built.is_ok()) << name << ": " << built.status().message();
  if (!built) return out;
  EncodeOptions options;
  options.first_batch = 16;
  options.max_batch = 1024;
  // Raw records: these tests are about the client mesh, not the vsplit codec (proto_tests),
  // so a codec change cannot break them; the events are the same either way.
  options.vsplit_encoding = VsplitEncoding::kRaw;
  Result<std::vector<uint8_t>> bytes = encode_pm_file(std::move(built).value(), options);
  EXPECT_TRUE(bytes.is_ok()) << name << ": " << bytes.status().message();
  if (!bytes) return out;
  out.bytes = std::move(bytes).value();
  Result<ProgressiveMesh> decoded = decode_pm(out.bytes.data(), out.bytes.size());
  EXPECT_TRUE(decoded.is_ok()) << name << ": " << decoded.status().message();
  if (decoded) out.pm = std::move(decoded).value();
  return out;
}

// The PM straight from the builder, without the encode / decode round trip (no bytes).
inline ProgressiveMesh make_built_pm(const Mesh& input) {
  Result<Quantizer> q = fit_quantizer(input, 14);
  EXPECT_TRUE(q.is_ok()) << q.status().message();
  if (!q) return {};
  Result<ProgressiveMesh> built = build_progressive_mesh(quantize(input, *q), *q, fast_build_options());
  EXPECT_TRUE(built.is_ok()) << built.status().message();
  return built ? std::move(built).value() : ProgressiveMesh{};
}

inline NamedPm make_named_pm_from_file(const std::string& path) {
  Result<Mesh> mesh = read_mesh(path);
  EXPECT_TRUE(mesh.is_ok()) << path << ": " << mesh.status().message();
  if (!mesh) return {};
  return make_named_pm(path.substr(path.find_last_of('/') + 1), *mesh);
}

// Render buffers of a mesh computed from nothing but its faces and positions: model-unit float
// positions, area-weighted normals summed in 64-bit integers on the grid (the RenderMesh
// contract, computed independently), faces as they are.
struct Buffers {
  std::vector<float> positions;
  std::vector<float> normals;
  std::vector<uint32_t> faces;
};

inline Buffers rebuild(const QuantizedMesh& m, const Quantizer& q) {
  Buffers b;
  const uint32_t nv = m.vertex_count();
  for (uint32_t v = 0; v < nv; ++v) {
    for (int a = 0; a < 3; ++a) b.positions.push_back(float(q.to_model(m.positions[3 * v + a], a)));
  }
  std::vector<int64_t> sum(size_t(nv) * 3, 0);
  for (uint32_t f = 0; f < m.face_count(); ++f) {
    const int32_t* p[3];
    for (int k = 0; k < 3; ++k) p[k] = &m.positions[3 * size_t(m.indices[3 * f + k])];
    int64_t e1[3], e2[3];
    for (int a = 0; a < 3; ++a) {
      e1[a] = int64_t(p[1][a]) - p[0][a];
      e2[a] = int64_t(p[2][a]) - p[0][a];
    }
    const int64_t n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                          e1[0] * e2[1] - e1[1] * e2[0]};
    for (int k = 0; k < 3; ++k) {
      for (int a = 0; a < 3; ++a) sum[3 * size_t(m.indices[3 * f + k]) + a] += n[a];
    }
  }
  for (uint32_t v = 0; v < nv; ++v) {
    const double x = double(sum[3 * v]), y = double(sum[3 * v + 1]), z = double(sum[3 * v + 2]);
    const double len = std::sqrt(x * x + y * y + z * z);
    for (double c : {x, y, z}) b.normals.push_back(len == 0 ? 0.0f : float(c / len));
  }
  b.faces = m.indices;
  return b;
}

// Area-weighted normals in double precision in model space, for a tolerance check of the
// integer ones. Vertices whose face normals nearly cancel (|sum| below 1e-3 of the sum of
// |face normal|) get a zero normal and are skipped by the comparison.
inline std::vector<double> model_space_normals(const QuantizedMesh& m, const Quantizer& q) {
  const uint32_t nv = m.vertex_count();
  std::vector<double> sum(size_t(nv) * 3, 0), mag(nv, 0), out(size_t(nv) * 3, 0);
  for (uint32_t f = 0; f < m.face_count(); ++f) {
    double p[3][3];
    for (int k = 0; k < 3; ++k) {
      for (int a = 0; a < 3; ++a) p[k][a] = q.to_model(m.positions[3 * size_t(m.indices[3 * f + k]) + a], a);
    }
    double e1[3], e2[3];
    for (int a = 0; a < 3; ++a) {
      e1[a] = p[1][a] - p[0][a];
      e2[a] = p[2][a] - p[0][a];
    }
    const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                         e1[0] * e2[1] - e1[1] * e2[0]};
    const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = m.indices[3 * f + k];
      for (int a = 0; a < 3; ++a) sum[3 * size_t(v) + a] += n[a];
      mag[v] += len;
    }
  }
  for (uint32_t v = 0; v < nv; ++v) {
    const double len = std::sqrt(sum[3 * v] * sum[3 * v] + sum[3 * v + 1] * sum[3 * v + 1] +
                                 sum[3 * v + 2] * sum[3 * v + 2]);
    if (len <= 1e-3 * mag[v]) continue;
    for (int a = 0; a < 3; ++a) out[3 * size_t(v) + a] = sum[3 * size_t(v) + a] / len;
  }
  return out;
}

// A renderer's copy of the buffers, updated only through ChangeSets. apply() checks that every
// listed element below the previous count really differs from what the copy had (nothing
// listed for nothing) and returns how many did not.
struct RendererCopy {
  std::vector<float> positions, normals;
  std::vector<uint32_t> faces;
  uint32_t vertex_count = 0, face_count = 0;

  template <typename T>
  static uint32_t apply_ranges(std::vector<T>& dst, const std::vector<T>& src,
                               const std::vector<IndexRange>& ranges, uint32_t prev,
                               uint32_t cur) {
    uint32_t spurious = 0;
    dst.resize(size_t(std::max(prev, cur)) * 3);
    for (const IndexRange& r : ranges) {
      EXPECT_LT(r.begin, r.end);
      EXPECT_LE(r.end, cur);
      for (uint32_t i = r.begin; i < r.end && i < cur; ++i) {
        bool differs = false;
        for (int k = 0; k < 3; ++k) differs |= std::memcmp(&dst[3 * size_t(i) + k], &src[3 * size_t(i) + k], sizeof(T)) != 0;
        if (i < prev && !differs) ++spurious;
        for (int k = 0; k < 3; ++k) dst[3 * size_t(i) + k] = src[3 * size_t(i) + k];
      }
    }
    dst.resize(size_t(cur) * 3);
    return spurious;
  }

  uint32_t apply(const ChangeSet& ch, const RenderMesh& mesh) {
    EXPECT_EQ(ch.previous_vertex_count, vertex_count);
    EXPECT_EQ(ch.previous_face_count, face_count);
    for (const auto* ranges : {&ch.positions, &ch.normals, &ch.faces}) {
      for (size_t i = 1; i < ranges->size(); ++i) {
        EXPECT_LT((*ranges)[i - 1].end, (*ranges)[i].begin) << "ranges not sorted and merged";
      }
    }
    uint32_t spurious = 0;
    spurious += apply_ranges(positions, mesh.positions(), ch.positions, vertex_count, ch.vertex_count);
    spurious += apply_ranges(normals, mesh.normals(), ch.normals, vertex_count, ch.vertex_count);
    spurious += apply_ranges(faces, mesh.faces(), ch.faces, face_count, ch.face_count);
    vertex_count = ch.vertex_count;
    face_count = ch.face_count;
    return spurious;
  }
};

// Bitwise comparison of float buffers (for reporting the first difference).
inline ::testing::AssertionResult same_floats(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size()) {
    return ::testing::AssertionFailure() << "sizes " << a.size() << " vs " << b.size();
  }
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::memcmp(&a[i], &b[i], sizeof(float)) != 0) {
      return ::testing::AssertionFailure() << "element " << i << ": " << a[i] << " vs " << b[i];
    }
  }
  return ::testing::AssertionSuccess();
}

// The PMs every client test runs on: generated meshes with and without borders, the bundled
// sample, and the corpus (PMSTREAM_TEST_MESHES) when it is set.
inline const std::vector<NamedPm>& test_pms() {
  static const std::vector<NamedPm> pms = [] {
    std::vector<NamedPm> v;
    v.push_back(make_named_pm("subdivided_cube(6)", subdivided_cube(6)));
    v.push_back(make_named_pm("grid_plane(12)", grid_plane(12)));
    v.push_back(make_named_pm("open_cylinder(10,16)", open_cylinder(10, 16)));
    v.push_back(make_named_pm_from_file(sample_path()));
    for (const std::string& file : corpus_files()) {
      // ctest runs each test in its own process, which builds these again: the corpus meshes
      // under 150 KB (up to ~7k faces: borders, several components, genus 3) cover the cases
      // at a fraction of the cost.
      if (std::filesystem::file_size(file) > 150'000) continue;
      if (file.find("bunny-lowres") != std::string::npos) continue;  // the sample already
      v.push_back(make_named_pm_from_file(file));
    }
    return v;
  }();
  return pms;
}

}  // namespace pm::test
