#include "proto/draco_base.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "alloc_hooks.h"
#include "common/checksum.h"
#include "common/lod_mesh.h"
#include "common/mesh_clean.h"
#include "common/mesh_io.h"
#include "common/pm_builder.h"
#include "common/pm_renumber.h"
#include "pm_test_helpers.h"
#include "pm_test_util.h"
#include "proto/pm_file.h"
#include "test_meshes.h"

namespace pm {
namespace {

constexpr int kBits = 14;

struct Case {
  std::string name;
  QuantizedMesh mesh;  // the full input mesh, on the grid
  ProgressiveMesh pm;  // built with base_faces = 200
};

// Two closed cubes touching at one corner: clean-up splits the shared corner into two vertices
// at one position, and the builder keeps cube corners, so the base has a duplicate position.
Mesh cubes_sharing_a_corner() {
  Mesh a = test::subdivided_cube(4);
  Mesh m = a;
  const uint32_t offset = a.vertex_count();
  for (uint32_t v = 0; v < a.vertex_count(); ++v) {
    for (int k = 0; k < 3; ++k) m.positions.push_back(a.positions[3 * v + k] + 1.0f);
  }
  for (uint32_t i : a.indices) m.indices.push_back(i + offset);
  return m;
}

Result<Case> make_case(const std::string& name, const Mesh& input, uint32_t base_faces) {
  CleanReport report;
  PM_ASSIGN_OR_RETURN(Mesh clean, clean_mesh(input, &report));
  PM_ASSIGN_OR_RETURN(Quantizer q, fit_quantizer(clean, kBits));
  Case c{name, quantize(clean, q), {}};
  BuildOptions options;
  options.base_faces = base_faces;
  PM_ASSIGN_OR_RETURN(c.pm, build_progressive_mesh(c.mesh, q, options));
  return c;
}

bool has_duplicate_positions(const QuantizedMesh& m) {
  std::vector<Int3> p;
  for (uint32_t v = 0; v < m.vertex_count(); ++v) {
    p.push_back({m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]});
  }
  std::sort(p.begin(), p.end());
  return std::adjacent_find(p.begin(), p.end()) != p.end();
}

class DracoBaseTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    cases_ = std::make_unique<test::SuiteCases<Case>>();
    auto add = [](const std::string& name, Result<Mesh> mesh) {
      ASSERT_TRUE(mesh.is_ok()) << name << ": " << mesh.status().message();
      auto c = make_case(name, *mesh, 200);
      ASSERT_TRUE(c.is_ok()) << name << ": " << c.status().message();
      cases_->add(std::move(c).value());
    };
    add("sphere", test::uv_sphere(24, 32));
    add("cylinder", test::open_cylinder(12, 40));
    add("grid", test::grid_plane(30));
    add("cubes", cubes_sharing_a_corner());
    add("bunny-lowres", read_mesh(test::sample_path()));
  }
  static void TearDownTestSuite() { cases_.reset(); }
  static const Case& find(const std::string& name) { return cases_->find(name); }
  static inline std::unique_ptr<test::SuiteCases<Case>> cases_;
};


std::vector<uint8_t> encode_ok(const QuantizedMesh& base, int level = 7) {
  auto bytes = encode_base_draco(base, kBits, level);
  EXPECT_TRUE(bytes.is_ok()) << bytes.status().message();
  return bytes.is_ok() ? *bytes : std::vector<uint8_t>{};
}

Result<QuantizedMesh> decode(const std::vector<uint8_t>& b, const QuantizedMesh& base) {
  return decode_base_draco(b.data(), b.size(), kBits, base.vertex_count(), base.face_count());
}

QuantizedMesh full_mesh(const ProgressiveMesh& pm) {
  auto m = extract_lod(pm, pm.vsplits.size());
  EXPECT_TRUE(m.is_ok()) << m.status().message();
  return m.is_ok() ? *m : QuantizedMesh{};
}

// A random renumbering of pm's base with random face rotations.
BaseRenumbering random_renumbering(const ProgressiveMesh& pm, uint32_t seed) {
  std::mt19937 rng(seed);
  BaseRenumbering r;
  r.new_index_of_old_vertex.resize(pm.base_vertices());
  std::iota(r.new_index_of_old_vertex.begin(), r.new_index_of_old_vertex.end(), 0u);
  std::shuffle(r.new_index_of_old_vertex.begin(), r.new_index_of_old_vertex.end(), rng);
  r.face_order.resize(pm.base_faces());
  std::iota(r.face_order.begin(), r.face_order.end(), 0u);
  std::shuffle(r.face_order.begin(), r.face_order.end(), rng);
  for (uint32_t f = 0; f < pm.base_faces(); ++f) r.face_rotation.push_back(uint8_t(rng() % 3));
  return r;
}

// --- The codec -------------------------------------------------------------------------------

TEST_F(DracoBaseTest, BasesRoundTripExactlyUpToRenumbering) {
  for (const Case& c : *cases_) {
    SCOPED_TRACE(c.name);
    const QuantizedMesh& base = c.pm.base;
    EXPECT_GT(base.face_count(), 100u);
    const std::vector<uint8_t> bytes = encode_ok(base);
    auto decoded = decode(bytes, base);
    ASSERT_TRUE(decoded.is_ok()) << decoded.status().message();
    EXPECT_EQ(test::triangle_keys(*decoded), test::triangle_keys(base));
    auto r = match_base_mesh(base, *decoded);
    ASSERT_TRUE(r.is_ok()) << r.status().message();
    EXPECT_LT(bytes.size(), (base.positions.size() + base.indices.size()) * 4 / 4);
  }
}

TEST_F(DracoBaseTest, KeepsDistinctVerticesAtOnePosition) {
  const Case& c = find("cubes");
  ASSERT_TRUE(has_duplicate_positions(c.pm.base)) << "the test needs a duplicate position";
  auto decoded = decode(encode_ok(c.pm.base), c.pm.base);
  ASSERT_TRUE(decoded.is_ok()) << decoded.status().message();
  EXPECT_EQ(decoded->vertex_count(), c.pm.base_vertices());
  EXPECT_TRUE(has_duplicate_positions(*decoded));
  EXPECT_TRUE(match_base_mesh(c.pm.base, *decoded).is_ok());
  // And a hand-made one: two tetrahedra with one corner at the same place, nothing else shared.
  QuantizedMesh two = test::grid_tetrahedron();
  const QuantizedMesh t = test::grid_tetrahedron();
  // A smaller copy whose vertex 4 is at vertex 0's position (the origin).
  for (int32_t p : t.positions) two.positions.push_back(p == 0 ? 0 : p / 2 + 100);
  for (uint32_t i : t.indices) two.indices.push_back(i + 4);
  auto bytes = encode_base_draco(two, 10);
  ASSERT_TRUE(bytes.is_ok()) << bytes.status().message();
  auto d2 = decode_base_draco(bytes->data(), bytes->size(), 10, 8, 8);
  ASSERT_TRUE(d2.is_ok()) << d2.status().message();
  EXPECT_TRUE(match_base_mesh(two, *d2).is_ok());
}

TEST_F(DracoBaseTest, EveryCompressionLevelRoundTrips) {
  const QuantizedMesh& base = find("bunny-lowres").pm.base;
  for (int level = 0; level <= 10; ++level) {
    auto bytes = encode_base_draco(base, kBits, level);
    ASSERT_TRUE(bytes.is_ok()) << "level " << level << ": " << bytes.status().message();
    auto decoded = decode(*bytes, base);
    ASSERT_TRUE(decoded.is_ok()) << "level " << level << ": " << decoded.status().message();
    EXPECT_TRUE(match_base_mesh(base, *decoded).is_ok()) << "level " << level;
  }
  EXPECT_FALSE(encode_base_draco(base, kBits, 11).is_ok());
  EXPECT_FALSE(encode_base_draco(base, kBits, -1).is_ok());
  EXPECT_FALSE(encode_base_draco(base, 7, 7).is_ok());
  EXPECT_FALSE(encode_base_draco(QuantizedMesh{{0, 0, 0}, {}}, kBits, 7).is_ok());
  QuantizedMesh off_grid = base;
  off_grid.positions[5] = 1 << kBits;
  EXPECT_FALSE(encode_base_draco(off_grid, kBits, 7).is_ok());
}

TEST_F(DracoBaseTest, StockDracoDecoderReadsTheBitstream) {
  if (std::system("command -v draco_decoder > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "draco_decoder not installed";
  }
  const QuantizedMesh& base = find("bunny-lowres").pm.base;
  const std::vector<uint8_t> bytes = encode_ok(base);
  auto ours = decode(bytes, base);
  ASSERT_TRUE(ours.is_ok()) << ours.status().message();
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("draco_base_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string drc = (dir / "base.drc").string(), ply = (dir / "base.ply").string();
  std::FILE* f = std::fopen(drc.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(std::fwrite(bytes.data(), 1, bytes.size(), f), bytes.size());
  std::fclose(f);
  const std::string cmd = "draco_decoder -i '" + drc + "' -o '" + ply + "' > /dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  auto mesh = read_mesh(ply);
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(mesh.is_ok()) << mesh.status().message();
  // Same points in the same order: the integer grid survives exactly (as PLY int properties).
  ASSERT_EQ(mesh->vertex_count(), base.vertex_count());
  ASSERT_EQ(mesh->indices, ours->indices);
  for (size_t i = 0; i < ours->positions.size(); ++i) {
    ASSERT_EQ(mesh->positions[i], float(ours->positions[i])) << "coordinate " << i;
  }
}

// --- Hostile bitstreams ------------------------------------------------------------------------

TEST_F(DracoBaseTest, EveryTruncationIsRejected) {
  const QuantizedMesh& base = find("sphere").pm.base;
  const std::vector<uint8_t> bytes = encode_ok(base);
  for (size_t n = 0; n < bytes.size(); ++n) {
    std::vector<uint8_t> prefix(bytes.begin(), bytes.begin() + n);
    auto r = decode(prefix, base);
    EXPECT_FALSE(r.is_ok()) << "prefix " << n;
    if (!r.is_ok()) {
      EXPECT_EQ(r.status().message().find("Draco base mesh"), 0u) << n;
    }
  }
  EXPECT_TRUE(decode(bytes, base).is_ok());
}

TEST_F(DracoBaseTest, WrongCountsAndExtraBytesAreRejected) {
  const QuantizedMesh& base = find("sphere").pm.base;
  std::vector<uint8_t> bytes = encode_ok(base);
  const uint32_t nv = base.vertex_count(), nf = base.face_count();
  auto expect_error = [&](const std::vector<uint8_t>& b, uint32_t v, uint32_t f,
                          const std::string& text) {
    auto r = decode_base_draco(b.data(), b.size(), kBits, v, f);
    ASSERT_FALSE(r.is_ok()) << text;
    EXPECT_NE(r.status().message().find(text), std::string::npos) << r.status().message();
  };
  expect_error(bytes, nv + 1, nf, "bitstream has " + std::to_string(nv) + " vertices");
  expect_error(bytes, nv, nf - 1, "bitstream has " + std::to_string(nf) + " faces");
  expect_error(bytes, 0, 0, "vertices, the BASE chunk says 0");
  std::vector<uint8_t> longer = bytes;
  longer.push_back(0);
  expect_error(longer, nv, nf, "1 bytes after the end of the bitstream");
  std::vector<uint8_t> other = bytes;
  other[5] = 1;  // bitstream version 1.2
  expect_error(other, nv, nf, "bitstream version 1.2, expected 2.2");
  other = bytes;
  other[0] = 'd';
  expect_error(other, nv, nf, "not a Draco bitstream");
  other = bytes;
  other[10] = 0x80;  // the metadata flag
  expect_error(other, nv, nf, "metadata");
  // Positions outside the grid the header announces.
  const std::vector<uint8_t> wide = encode_ok(find("sphere").mesh);
  auto r = decode_base_draco(wide.data(), wide.size(), 8, find("sphere").mesh.vertex_count(),
                             find("sphere").mesh.face_count());
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("is outside [0, 255]"), std::string::npos)
      << r.status().message();
}

// Draco 1.5 is not hardened, but on this bitstream every single bit flip either fails cleanly or
// gives a mesh that passes every check (sizes, indices, grid range); none crashed when this test
// was written (see the report in draco_base.h). Run under ASan in CI for more.
TEST_F(DracoBaseTest, BitFlipsFailCleanlyOrGiveAValidMesh) {
  const QuantizedMesh& base = find("sphere").pm.base;
  const std::vector<uint8_t> bytes = encode_ok(base);
  size_t rejected = 0;
  for (size_t bit = 0; bit < bytes.size() * 8; bit += 3) {
    std::vector<uint8_t> flipped = bytes;
    flipped[bit / 8] ^= uint8_t(1u << (bit % 8));
    auto r = decode(flipped, base);
    if (!r.is_ok()) {
      ++rejected;
      continue;
    }
    EXPECT_EQ(r->vertex_count(), base.vertex_count());
    EXPECT_EQ(r->face_count(), base.face_count());
  }
  EXPECT_GT(rejected, 0u);
}

// --- Renumbering -------------------------------------------------------------------------------

TEST_F(DracoBaseTest, FaceRotationAndOrderDoNotChangeTheReconstruction) {
  for (const Case& c : *cases_) {
    SCOPED_TRACE(c.name);
    ProgressiveMesh pm = c.pm;
    BaseRenumbering r = random_renumbering(pm, 7);
    // Faces only: vertices keep their numbers.
    std::iota(r.new_index_of_old_vertex.begin(), r.new_index_of_old_vertex.end(), 0u);
    ASSERT_TRUE(renumber_base(pm, r).is_ok());
    const QuantizedMesh full = full_mesh(pm);
    EXPECT_EQ(test::triangle_keys(full), test::triangle_keys(c.mesh));
    EXPECT_EQ(full.positions, full_mesh(c.pm).positions);
  }
}

TEST_F(DracoBaseTest, RenumberedPmReconstructsTheInput) {
  for (const Case& c : *cases_) {
    SCOPED_TRACE(c.name);
    ProgressiveMesh pm = c.pm;
    const BaseRenumbering r = random_renumbering(pm, 11);
    ASSERT_TRUE(renumber_base(pm, r).is_ok());
    for (uint32_t v = 0; v < c.pm.base_vertices(); ++v) {
      for (int a = 0; a < 3; ++a) {
        ASSERT_EQ(pm.base.positions[3 * r.new_index_of_old_vertex[v] + a],
                  c.pm.base.positions[3 * v + a]);
      }
    }
    for (size_t i = 0; i < pm.vsplits.size(); ++i) {
      const VertexSplit &a = c.pm.vsplits[i], &b = pm.vsplits[i];
      // Vertices made by splits keep their numbers (kInvalidIndex stays too).
      for (auto [x, y] : {std::pair{a.vs, b.vs}, {a.vl, b.vl}, {a.vr, b.vr}}) {
        if (x >= c.pm.base_vertices()) {
          EXPECT_EQ(x, y);
        } else {
          EXPECT_EQ(r.new_index_of_old_vertex[x], y);
        }
      }
    }
    EXPECT_EQ(test::triangle_keys(full_mesh(pm)), test::triangle_keys(c.mesh));
    // The matcher finds a renumbering back to the original.
    ProgressiveMesh back = pm;
    ASSERT_TRUE(renumber_base_to_match(back, c.pm.base).is_ok());
    EXPECT_EQ(back.base.indices, c.pm.base.indices);
    EXPECT_EQ(back.base.positions, c.pm.base.positions);
  }
}

TEST(PmRenumberTest, RejectsBadPermutations) {
  ProgressiveMesh pm = test::tetrahedron_pm();
  const ProgressiveMesh before = pm;
  EXPECT_FALSE(renumber_base(pm, {0, 1, 2}, {0, 1, 2, 3}).is_ok());
  EXPECT_FALSE(renumber_base(pm, {0, 1, 2, 2}, {0, 1, 2, 3}).is_ok());
  EXPECT_FALSE(renumber_base(pm, {0, 1, 2, 4}, {0, 1, 2, 3}).is_ok());
  EXPECT_FALSE(renumber_base(pm, {0, 1, 2, 3}, {0, 1, 1, 3}).is_ok());
  EXPECT_FALSE(renumber_base(pm, {0, 1, 2, 3}, {0, 1, 2, 3}, {0, 1, 3, 0}).is_ok());
  EXPECT_EQ(pm.base.indices, before.base.indices);
  ASSERT_TRUE(renumber_base(pm, {3, 2, 1, 0}, {3, 2, 1, 0}, {1, 2, 0, 1}).is_ok());
  EXPECT_EQ(pm.vsplits[0].vs, 3u);
  EXPECT_EQ(pm.vsplits[0].vl, 2u);
  EXPECT_EQ(pm.vsplits[0].vr, 1u);
}

TEST(PmRenumberTest, MatchRefusesAMeshThatIsNotARenumbering) {
  const QuantizedMesh t = test::grid_tetrahedron();
  QuantizedMesh flipped = t;
  std::swap(flipped.indices[1], flipped.indices[2]);  // one face turned over
  auto r = match_base_mesh(t, flipped);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kCorrupt);
  QuantizedMesh moved = t;
  moved.positions[0] = 1;
  EXPECT_FALSE(match_base_mesh(t, moved).is_ok());
  QuantizedMesh fewer = t;
  fewer.indices.resize(9);
  EXPECT_FALSE(match_base_mesh(t, fewer).is_ok());
  EXPECT_TRUE(match_base_mesh(t, t).is_ok());
}

// --- The .pm stream ----------------------------------------------------------------------------

TEST_F(DracoBaseTest, EncodePmFileWritesADracoBaseThatRebuildsTheInput) {
  for (const Case& c : *cases_) {
    SCOPED_TRACE(c.name);
    ProgressiveMesh prepared;
    uint32_t checksum = 0;
    EncodeReport report;
    auto bytes = encode_pm_file(c.pm, {}, &prepared, &checksum, &report);
    ASSERT_TRUE(bytes.is_ok()) << bytes.status().message();
    EXPECT_EQ(report.base_encoding, BaseEncoding::kDraco);
    EXPECT_EQ(report.total_bytes, bytes->size());
    DecodeInfo info;
    auto decoded = decode_pm(bytes->data(), bytes->size(), &info);
    ASSERT_TRUE(decoded.is_ok()) << decoded.status().message();
    // Draco did renumber (else this test would prove nothing), and the client's PM is the
    // prepared one, byte for byte.
    EXPECT_NE(prepared.base.indices, c.pm.base.indices);
    EXPECT_EQ(decoded->base.positions, prepared.base.positions);
    EXPECT_EQ(decoded->base.indices, prepared.base.indices);
    ASSERT_EQ(decoded->vsplits.size(), c.pm.vsplits.size());
    // The checksum is of the renumbered PM, which a client rebuilds exactly.
    const QuantizedMesh full = full_mesh(*decoded);
    EXPECT_EQ(mesh_checksum(full), info.header.finest_checksum);
    EXPECT_EQ(checksum, info.header.finest_checksum);
    EXPECT_EQ(test::triangle_keys(full), test::triangle_keys(c.mesh));

    // Raw asked: the PM is written as it is.
    EncodeOptions raw;
    raw.base_encoding = BaseEncoding::kRaw;
    EncodeReport raw_report;
    auto raw_bytes = encode_pm_file(c.pm, raw, nullptr, nullptr, &raw_report);
    ASSERT_TRUE(raw_bytes.is_ok());
    EXPECT_EQ(raw_report.base_encoding, BaseEncoding::kRaw);
    EXPECT_LT(report.base_chunk_bytes * 4, raw_report.base_chunk_bytes);
    auto raw_decoded = decode_pm(raw_bytes->data(), raw_bytes->size());
    ASSERT_TRUE(raw_decoded.is_ok());
    EXPECT_EQ(raw_decoded->base.indices, c.pm.base.indices);
  }
}

TEST_F(DracoBaseTest, PrepareThenEncodePmGivesTheSameStream) {
  const Case& c = find("bunny-lowres");
  ProgressiveMesh pm = c.pm;
  auto base = prepare_for_encoding(pm);
  ASSERT_TRUE(base.is_ok()) << base.status().message();
  EXPECT_EQ(base->encoding, BaseEncoding::kDraco);
  auto checksum = finest_lod_checksum(pm);
  ASSERT_TRUE(checksum.is_ok());
  const std::vector<uint8_t> bytes = encode_pm(pm, *checksum, {}, *base);
  auto one_call = encode_pm_file(c.pm);
  ASSERT_TRUE(one_call.is_ok());
  EXPECT_EQ(bytes, *one_call);
  // Without the prepared base, encode_pm writes raw (and the stream is still exactly pm).
  EncodeReport report;
  const std::vector<uint8_t> raw = encode_pm(pm, *checksum, {}, &report);
  EXPECT_EQ(report.base_encoding, BaseEncoding::kRaw);
  auto decoded = decode_pm(raw.data(), raw.size());
  ASSERT_TRUE(decoded.is_ok());
  EXPECT_EQ(decoded->base.indices, pm.base.indices);
}

// Walks to the Draco bitstream inside a stream's BASE chunk.
size_t draco_offset(const std::vector<uint8_t>& bytes) {
  return test::walk_chunks(bytes)[1].payload() + kBasePrefixSize;
}

TEST_F(DracoBaseTest, StreamWithBadDracoBaseIsRejected) {
  auto good = encode_pm_file(find("sphere").pm);
  ASSERT_TRUE(good.is_ok());
  const test::RawChunk base = test::walk_chunks(*good)[1];
  ASSERT_EQ(base.type, kChunkBase);
  ASSERT_EQ((*good)[base.payload()], kBaseEncodingDraco);

  // A flipped byte in the bitstream: the CRC catches it before Draco runs.
  std::vector<uint8_t> bad = *good;
  bad[draco_offset(bad) + 20] ^= 0x10;
  auto r = decode_pm(bad.data(), bad.size());
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("CRC-32C mismatch"), std::string::npos);

  // A peer that fixes the CRC: the Draco checks answer, in the BASE chunk's context.
  bad = *good;
  const size_t vertex_count_at = draco_offset(bad) + 12;  // "DRACO" 2 2 1 1 flags type, varint
  bad[vertex_count_at] ^= 0x01;
  test::fix_crc(bad, base.offset);
  r = decode_pm(bad.data(), bad.size());
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("BASE chunk at byte"), std::string::npos);
  EXPECT_NE(r.status().message().find("Draco base mesh"), std::string::npos)
      << r.status().message();

  // Truncated bitstream inside a well-formed chunk.
  bad = *good;
  bad.erase(bad.begin() + std::ptrdiff_t(draco_offset(bad) + 40), bad.begin() + base.end() - 4);
  test::put_u32(bad, base.offset + 4, uint32_t(kBasePrefixSize + 40));
  test::fix_crc(bad, base.offset);
  r = decode_pm(bad.data(), bad.size());
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("Draco base mesh"), std::string::npos)
      << r.status().message();
}

TEST(DracoStreamTest, HugeDracoCountsAreRefusedBeforeDraco) {
  // HEAD and BASE agree on 5M vertices and 10M faces, behind a 30-byte "Draco" payload.
  ProgressiveMesh pm = test::format_valid_pm(0);
  std::vector<uint8_t> bytes = encode_pm(pm, 0);
  const std::vector<test::RawChunk> chunks = test::walk_chunks(bytes);
  const size_t head = chunks[0].payload();
  test::put_u32(bytes, head + 44, 5000000);
  test::put_u32(bytes, head + 48, 10000000);
  test::put_u32(bytes, head + 56, 5000000);
  test::put_u32(bytes, head + 60, 10000000);
  test::fix_crc(bytes, chunks[0].offset);
  std::vector<uint8_t> payload = {kBaseEncodingDraco, 0, 0, 0};
  for (uint32_t v : {5000000u, 10000000u}) {
    for (int i = 0; i < 4; ++i) payload.push_back(uint8_t(v >> (8 * i)));
  }
  // clang-format off
  const uint8_t draco[] = {'D', 'R', 'A', 'C', 'O', 2, 2, 1, 1, 0, 0, 2,
                           0xC0, 0x96, 0xB1, 0x02, 0x80, 0xAD, 0xE2, 0x04, 0, 0, 0};
  // clang-format on
  payload.insert(payload.end(), std::begin(draco), std::end(draco));
  std::vector<uint8_t> stream(bytes.begin(), bytes.begin() + std::ptrdiff_t(chunks[1].offset));
  const std::vector<uint8_t> chunk = test::make_chunk(kChunkBase, payload);
  stream.insert(stream.end(), chunk.begin(), chunk.end());
  test::reset_largest_allocation();
  DecodeOptions small;
  small.max_chunk_payload = 1 << 20;
  auto r = decode_pm(stream.data(), stream.size(), nullptr, small);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("larger than a 1048576-byte raw base could hold"),
            std::string::npos)
      << r.status().message();
  EXPECT_LT(test::largest_allocation(), size_t(1) << 20);
}

}  // namespace
}  // namespace pm
