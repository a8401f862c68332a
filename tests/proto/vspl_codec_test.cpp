#include "proto/vsplit_encoder.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "common/checksum.h"
#include "common/mesh_clean.h"
#include "common/mesh_io.h"
#include "common/pm_builder.h"
#include "pm_test_helpers.h"
#include "proto/pm_file.h"
#include "proto/placement_predict.h"
#include "pm_test_util.h"
#include "proto/range_coder.h"
#include "proto/split_rounds.h"
#include "proto/vsplit_decoder.h"
#include "test_meshes.h"

namespace pm {
namespace {

struct Case {
  std::string name;
  ProgressiveMesh pm;  // as built, before prepare_for_encoding
};

Result<ProgressiveMesh> build(const Mesh& input, int bits = 14, const BuildOptions& options = {}) {
  PM_ASSIGN_OR_RETURN(Mesh clean, clean_mesh(input, nullptr));
  PM_ASSIGN_OR_RETURN(Quantizer q, fit_quantizer(clean, bits));
  return build_progressive_mesh(quantize(clean, q), q, options);
}

bool same_split(const VertexSplit& a, const VertexSplit& b) {
  return a.vs == b.vs && a.vl == b.vl && a.vr == b.vr && a.vs_position == b.vs_position &&
         a.vt_position == b.vt_position &&
         std::bit_cast<uint32_t>(a.error) == std::bit_cast<uint32_t>(b.error) &&
         std::bit_cast<uint32_t>(a.error_model) == std::bit_cast<uint32_t>(b.error_model);
}

void expect_same_pm(const ProgressiveMesh& a, const ProgressiveMesh& b) {
  EXPECT_EQ(a.base.positions, b.base.positions);
  EXPECT_EQ(a.base.indices, b.base.indices);
  ASSERT_EQ(a.vsplits.size(), b.vsplits.size());
  for (size_t i = 0; i < a.vsplits.size(); ++i) {
    ASSERT_TRUE(same_split(a.vsplits[i], b.vsplits[i])) << "vsplit " << i;
  }
}

class VsplCodecTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    cases_ = std::make_unique<test::SuiteCases<Case>>();
    auto add = [](const std::string& name, Result<Mesh> mesh) {
      ASSERT_TRUE(mesh.is_ok()) << name << ": " << mesh.status().message();
      auto pm = build(*mesh);
      ASSERT_TRUE(pm.is_ok()) << name << ": " << pm.status().message();
      cases_->add({name, std::move(pm).value()});
    };
    add("tetrahedron", test::tetrahedron());
    add("sphere", test::uv_sphere(24, 32));
    add("cube", test::subdivided_cube(8));
    add("plane", test::grid_plane(12));        // a border all round
    add("cylinder", test::open_cylinder(10, 24));  // two border loops
    add("bunny-lowres", read_mesh(test::sample_path()));
    for (const std::string& path : test::corpus_files()) add(path, read_mesh(path));
  }
  static void TearDownTestSuite() { cases_.reset(); }
  static const Case& find(const std::string& name) { return cases_->find(name); }
  static inline std::unique_ptr<test::SuiteCases<Case>> cases_;
};

TEST_F(VsplCodecTest, CodedStreamsRoundTripExactly) {
  for (const Case& c : *cases_) {
    SCOPED_TRACE(c.name);
    ProgressiveMesh prepared;
    uint32_t checksum = 0;
    EncodeReport report;
    auto bytes = encode_pm_file(c.pm, {}, &prepared, &checksum, &report);
    ASSERT_TRUE(bytes.is_ok()) << bytes.status().message();
    DecodeInfo info;
    auto decoded = decode_pm(bytes->data(), bytes->size(), &info);
    ASSERT_TRUE(decoded.is_ok()) << decoded.status().message();
    expect_same_pm(*decoded, prepared);
    EXPECT_TRUE(info.complete);
    // Every batch came out smaller coded than raw (else the test would not test the coder).
    if (!c.pm.vsplits.empty()) {
      EXPECT_EQ(report.coded_batches, info.header.batch_count);
    }
    auto rebuilt = finest_lod_checksum(*decoded);
    ASSERT_TRUE(rebuilt.is_ok());
    EXPECT_EQ(*rebuilt, checksum);
  }
}

TEST_F(VsplCodecTest, CodedAndRawDecodeToTheSamePm) {
  for (const Case& c : *cases_) {
    SCOPED_TRACE(c.name);
    ProgressiveMesh prepared;
    auto coded = encode_pm_file(c.pm, {}, &prepared);
    ASSERT_TRUE(coded.is_ok());
    // Raw records of the very PM the coded stream carries.
    EncodeOptions raw_options;
    raw_options.vsplit_encoding = VsplitEncoding::kRaw;
    auto checksum = finest_lod_checksum(prepared);
    ASSERT_TRUE(checksum.is_ok());
    EncodeReport raw_report;
    const std::vector<uint8_t> raw = encode_pm(prepared, *checksum, raw_options, &raw_report);
    EXPECT_EQ(raw_report.coded_batches, 0u);
    auto a = decode_pm(coded->data(), coded->size());
    auto b = decode_pm(raw.data(), raw.size());
    ASSERT_TRUE(a.is_ok() && b.is_ok());
    expect_same_pm(*a, *b);
    EncodeReport coded_report;
    ASSERT_TRUE(encode_pm_file(c.pm, {}, nullptr, nullptr, &coded_report).is_ok());
    if (c.pm.vsplits.size() > 100) {
      EXPECT_LT(coded_report.vsplit_chunk_bytes * 4, raw_report.vsplit_chunk_bytes);
    }
  }
}

TEST_F(VsplCodecTest, StreamDecoderTracksTheFinestMesh) {
  const Case& c = find("bunny-lowres");
  ProgressiveMesh prepared;
  auto bytes = encode_pm_file(c.pm, {}, &prepared);
  ASSERT_TRUE(bytes.is_ok());
  PmStreamDecoder decoder;
  ASSERT_TRUE(decoder.feed(bytes->data(), bytes->size()).is_ok());
  ASSERT_TRUE(decoder.finish().is_ok());
  ASSERT_NE(decoder.current_mesh(), nullptr);
  const QuantizedMesh tracked = decoder.current_mesh()->to_mesh();
  EXPECT_EQ(mesh_checksum(tracked), decoder.header()->finest_checksum);
}

// take_mesh() hands the tracked mesh over without a copy; the decoder then refuses further
// coded batches with an error instead of decoding against a mesh it no longer has.
TEST_F(VsplCodecTest, StreamDecoderHandsItsMeshOverAndThenRefusesBatches) {
  const Case& c = find("bunny-lowres");
  auto bytes = encode_pm_file(c.pm, {});
  ASSERT_TRUE(bytes.is_ok());
  PmStreamDecoder whole;
  ASSERT_TRUE(whole.feed(bytes->data(), bytes->size()).is_ok());
  size_t cut = 0, vspl_seen = 0;  // the end of the second VSPL chunk
  for (const ChunkSpan& span : whole.chunks()) {
    if (span.type == kChunkVspl && ++vspl_seen == 2) cut = span.offset + span.size;
  }
  ASSERT_GT(cut, 0u);
  ASSERT_LT(cut, bytes->size());

  PmStreamDecoder decoder;
  ASSERT_TRUE(decoder.feed(bytes->data(), cut).is_ok());
  ASSERT_NE(decoder.current_mesh(), nullptr);
  const QuantizedMesh copy = decoder.current_mesh()->to_mesh();
  std::optional<QuantizedMesh> taken = decoder.take_mesh();
  ASSERT_TRUE(taken.has_value());
  EXPECT_EQ(taken->positions, copy.positions);
  EXPECT_EQ(taken->indices, copy.indices);
  EXPECT_EQ(decoder.current_mesh(), nullptr);
  EXPECT_FALSE(decoder.take_mesh().has_value());
  const Status rest = decoder.feed(bytes->data() + cut, bytes->size() - cut);
  EXPECT_FALSE(rest.is_ok());
  EXPECT_NE(rest.message().find("handed over"), std::string::npos) << rest.message();
}

TEST_F(VsplCodecTest, ErrorsAreRoundedMonotonically) {
  const Case& c = find("bunny-lowres");
  ProgressiveMesh pm = c.pm;
  round_errors_for_coding(pm);
  for (size_t i = 0; i < pm.vsplits.size(); ++i) {
    const float original = c.pm.vsplits[i].error;
    EXPECT_LE(pm.vsplits[i].error, original);
    EXPECT_GE(pm.vsplits[i].error, original * (1 - 1.0f / 128));
    if (i > 0) {
      EXPECT_LE(pm.vsplits[i].error, pm.vsplits[i - 1].error);
    }
  }
}

// How many splits of a closed fan have vl after vr in vs's canonical fan (replaying pm).
size_t backwards_wings(const ProgressiveMesh& pm) {
  LodMesh mesh;
  EXPECT_TRUE(mesh.reset(pm.base).is_ok());
  std::vector<uint32_t> corners, nb;
  size_t backwards = 0;
  for (const VertexSplit& s : pm.vsplits) {
    if (canonical_fan(mesh, s.vs, corners, nb)) {
      const auto l = std::find(nb.begin(), nb.end(), s.vl), r = std::find(nb.begin(), nb.end(), s.vr);
      EXPECT_TRUE(l != nb.end() && r != nb.end());
      backwards += l > r;
    }
    EXPECT_TRUE(mesh.refine(s).is_ok());
  }
  return backwards;
}

// The builder's rounds come out as long runs sorted by vs, with every closed fan's wings in
// canonical order, and the reordered PM rebuilds the same mesh; the strict order (rounds off) still codes exactly, only larger.
TEST_F(VsplCodecTest, RoundsAreSortedAndRebuildTheSameMesh) {
  const Case& c = find("bunny-lowres");
  ProgressiveMesh sorted = c.pm;
  auto rounds = order_rounds_by_vs(sorted);
  ASSERT_TRUE(rounds.is_ok()) << rounds.status().message();
  EXPECT_LT(rounds->size() * 8, c.pm.vsplits.size());
  size_t at = 0;
  for (uint32_t n : *rounds) {
    for (size_t k = at + 1; k < at + n; ++k) EXPECT_LT(sorted.vsplits[k - 1].vs, sorted.vsplits[k].vs);
    at += n;
  }
  EXPECT_EQ(at, sorted.vsplits.size());
  auto a = extract_lod(c.pm, c.pm.vsplits.size());
  auto b = extract_lod(sorted, sorted.vsplits.size());
  ASSERT_TRUE(a.is_ok() && b.is_ok());
  EXPECT_EQ(test::triangle_keys(*a), test::triangle_keys(*b));
  // Every split of a closed fan now has vl before vr in vs's canonical fan (encoding 4), which
  // about half of the builder's splits did not.
  EXPECT_EQ(backwards_wings(sorted), 0u);
  EXPECT_GT(backwards_wings(c.pm) * 4, c.pm.vsplits.size());

  auto mesh = read_mesh(test::sample_path());
  ASSERT_TRUE(mesh.is_ok());
  auto clean = clean_mesh(*mesh, nullptr);
  ASSERT_TRUE(clean.is_ok());
  auto q = fit_quantizer(*clean, 14);
  ASSERT_TRUE(q.is_ok());
  BuildOptions strict;
  strict.independent_rounds = false;
  auto strict_pm = build_progressive_mesh(quantize(*clean, *q), *q, strict);
  ASSERT_TRUE(strict_pm.is_ok());
  ProgressiveMesh prepared;
  EncodeReport strict_report, rounds_report;
  auto bytes = encode_pm_file(*strict_pm, {}, &prepared, nullptr, &strict_report);
  ASSERT_TRUE(bytes.is_ok());
  auto decoded = decode_pm(bytes->data(), bytes->size());
  ASSERT_TRUE(decoded.is_ok());
  expect_same_pm(*decoded, prepared);
  ASSERT_TRUE(encode_pm_file(c.pm, {}, nullptr, nullptr, &rounds_report).is_ok());
  // Independent rounds make the coded splits smaller (on bunny-lowres by 5 %, on bunny by 10 %).
  EXPECT_LT(rounds_report.vsplit_chunk_bytes, strict_report.vsplit_chunk_bytes);
}

// The checksum taken from the coded encoder's own rebuild: the same bytes as encode_pm with
// finest_lod_checksum's value, coded or raw.
TEST_F(VsplCodecTest, EncodeWithChecksumWritesTheSameBytes) {
  for (const Case& c : *cases_) {
    SCOPED_TRACE(c.name);
    for (VsplitEncoding encoding : {VsplitEncoding::kCoded, VsplitEncoding::kRaw}) {
      EncodeOptions options;
      options.vsplit_encoding = encoding;
      ProgressiveMesh pm = c.pm;
      Result<EncodedBase> base = prepare_for_encoding(pm, options);
      ASSERT_TRUE(base.is_ok()) << base.status().message();
      Result<uint32_t> checksum = finest_lod_checksum(pm);
      ASSERT_TRUE(checksum.is_ok());
      const std::vector<uint8_t> expected = encode_pm(pm, *checksum, options, *base);
      uint32_t taken = ~*checksum;
      Result<std::vector<uint8_t>> bytes = encode_pm_with_checksum(pm, options, *base, &taken);
      ASSERT_TRUE(bytes.is_ok()) << bytes.status().message();
      EXPECT_EQ(taken, *checksum);
      EXPECT_TRUE(*bytes == expected);
    }
  }
}

// A PM whose splits do not apply to its base cannot be coded: encode_pm writes it raw.
TEST(VsplCodecFallbackTest, SplitsThatDoNotApplyAreWrittenRaw) {
  const ProgressiveMesh pm = test::format_valid_pm(40);
  EncodeReport report;
  const std::vector<uint8_t> bytes = encode_pm(pm, 0, EncodeOptions{}, &report);
  EXPECT_EQ(report.coded_batches, 0u);
  auto decoded = decode_pm(bytes.data(), bytes.size());
  ASSERT_TRUE(decoded.is_ok()) << decoded.status().message();
  expect_same_pm(*decoded, pm);
}

// Every prefix fails except those ending on a chunk boundary after BASE (partial streams).
TEST_F(VsplCodecTest, EveryPrefixIsRejectedOrAPartialStream) {
  const Case& c = find("cylinder");
  EncodeOptions options;
  options.first_batch = 16;
  auto bytes = encode_pm_file(c.pm, options);
  ASSERT_TRUE(bytes.is_ok());
  DecodeInfo info;
  ASSERT_TRUE(decode_pm(bytes->data(), bytes->size(), &info).is_ok());
  std::vector<uint64_t> boundaries;
  for (const ChunkSpan& s : info.chunks) {
    if (s.type != kChunkHead) boundaries.push_back(s.offset + s.size);
  }
  for (size_t n = 0; n < bytes->size(); ++n) {
    const std::vector<uint8_t> prefix(bytes->begin(), bytes->begin() + ptrdiff_t(n));
    const bool boundary = std::find(boundaries.begin(), boundaries.end(), n) != boundaries.end();
    EXPECT_EQ(decode_pm(prefix.data(), prefix.size()).is_ok(), boundary) << "prefix " << n;
  }
}

// Byte offsets of the coded VSPL payloads of a stream (after the 28-byte prefix).
std::vector<test::RawChunk> coded_batches(const std::vector<uint8_t>& bytes) {
  std::vector<test::RawChunk> out;
  for (const test::RawChunk& c : test::walk_chunks(bytes)) {
    if (c.type == kChunkVspl && bytes[c.payload() + 24] != kVsplitEncodingRaw) out.push_back(c);
  }
  return out;
}

// Damage inside a coded payload under a correct CRC (a crafted stream): never a crash, and
// whatever decodes is still a valid PM.
TEST_F(VsplCodecTest, BitFlipsUnderAValidCrcNeverCrash) {
  const Case& c = find("sphere");
  auto bytes = encode_pm_file(c.pm, EncodeOptions{.first_batch = 32});
  ASSERT_TRUE(bytes.is_ok());
  const std::vector<test::RawChunk> batches = coded_batches(*bytes);
  ASSERT_FALSE(batches.empty());
  std::mt19937 rng(7);
  int rejected = 0;
  for (int trial = 0; trial < 400; ++trial) {
    std::vector<uint8_t> damaged = *bytes;
    const test::RawChunk& b = batches[rng() % batches.size()];
    const size_t at = b.payload() + kVsplPrefixSize + rng() % (b.length - kVsplPrefixSize);
    damaged[at] ^= uint8_t(1u << (rng() % 8));
    test::fix_crc(damaged, b.offset);
    auto r = decode_pm(damaged.data(), damaged.size());
    if (!r.is_ok()) {
      ++rejected;
      EXPECT_NE(r.status().message().find("VSPL chunk at byte"), std::string::npos)
          << r.status().message();
    } else {
      EXPECT_TRUE(validate_pm(*r).is_ok());
    }
  }
  EXPECT_GT(rejected, 300);
}

// A coded payload cut short, or with a byte appended, under a valid CRC and length.
TEST_F(VsplCodecTest, CodedPayloadMustBeConsumedExactly) {
  const Case& c = find("sphere");
  auto bytes = encode_pm_file(c.pm);
  ASSERT_TRUE(bytes.is_ok());
  const test::RawChunk b = coded_batches(*bytes).front();
  for (int delta : {-1, -3, +1, +2}) {
    SCOPED_TRACE(delta);
    std::vector<uint8_t> payload(bytes->begin() + ptrdiff_t(b.payload()),
                                 bytes->begin() + ptrdiff_t(b.payload() + b.length));
    if (delta < 0) {
      payload.resize(payload.size() - size_t(-delta));
    } else {
      payload.insert(payload.end(), size_t(delta), 0);
    }
    std::vector<uint8_t> damaged(bytes->begin(), bytes->begin() + ptrdiff_t(b.offset));
    test::insert_at(damaged, damaged.size(), test::make_chunk(kChunkVspl, payload));
    damaged.insert(damaged.end(), bytes->begin() + ptrdiff_t(b.end()), bytes->end());
    auto r = decode_pm(damaged.data(), damaged.size());
    ASSERT_FALSE(r.is_ok());
    EXPECT_NE(r.status().message().find("VSPL chunk at byte " + std::to_string(b.offset)),
              std::string::npos)
        << r.status().message();
  }
}

// The placement lattice shift of encodings 2 to 6 is bounded: 32 is refused, naming the field.
TEST_F(VsplCodecTest, OffsetShiftAbove31IsRefused) {
  const Case& c = find("sphere");
  auto bytes = encode_pm_file(c.pm);
  ASSERT_TRUE(bytes.is_ok());
  const test::RawChunk b = coded_batches(*bytes).front();
  const uint8_t encoding = (*bytes)[b.payload() + 24];
  ASSERT_TRUE(encoding >= kVsplitEncodingFrame && encoding <= kVsplitEncodingGrouped);
  std::vector<uint8_t> damaged = *bytes;
  damaged[b.payload() + kVsplPrefixSize + 4] = 32;
  test::fix_crc(damaged, b.offset);
  auto r = decode_pm(damaged.data(), damaged.size());
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("offset shift 32"), std::string::npos) << r.status().message();
}

// A coded batch applied to the wrong mesh (the base instead of the mesh after batch 0): the
// decoder's index and topology checks catch it, naming the split and record.
TEST_F(VsplCodecTest, CodedBatchAgainstTheWrongMeshIsAnError) {
  const Case& c = find("bunny-lowres");
  ProgressiveMesh prepared;
  auto bytes = encode_pm_file(c.pm, {}, &prepared);
  ASSERT_TRUE(bytes.is_ok());
  const std::vector<test::RawChunk> batches = coded_batches(*bytes);
  ASSERT_GE(batches.size(), 3u);
  DecodeInfo info;
  ASSERT_TRUE(decode_pm(bytes->data(), bytes->size(), &info).is_ok());
  const test::RawChunk& b = batches[2];
  const uint8_t* payload = bytes->data() + b.payload();
  const uint32_t first = load_u32_le(payload), count = load_u32_le(payload + 4);
  VsplitDecoder decoder;
  ASSERT_TRUE(decoder.reset(prepared.base).is_ok());
  std::vector<VertexSplit> out;
  const Status s = decoder.decode_batch(payload[24], payload + kVsplPrefixSize, b.length - kVsplPrefixSize,
                                        b.payload() + kVsplPrefixSize, first, count, info.header,
                                        0, 0, &out);
  ASSERT_FALSE(s.is_ok());
  EXPECT_NE(s.message().find("record"), std::string::npos) << s.message();
  EXPECT_FALSE(decoder.usable() && out.size() == count);
}

// Codes a prepared PM's splits with VsplitEncoder in `encoding` (batches of plan_batches) and
// decodes them back with VsplitDecoder; returns the coded bytes (0 on a failure, reported).
// With `skip_trials` false encoding 3 tries both encodings on every batch; *skipped (if not
// null) receives how many trials were skipped.
size_t coded_round_trip(const ProgressiveMesh& pm, uint8_t encoding, bool skip_trials = true,
                        uint32_t* skipped = nullptr) {
  VsplitEncoder enc;
  enc.set_encoding(encoding);
  enc.set_trial_skipping(skip_trials);
  VsplitDecoder dec;
  if (!enc.reset(pm.base, pm.quantizer.bits).is_ok() || !dec.reset(pm.base).is_ok()) return 0;
  const std::vector<uint32_t> plan = plan_batches(pm.base_vertices(), uint32_t(pm.vsplits.size()), {});
  const PmHeader header = make_header(pm, 0, uint32_t(plan.size()));
  size_t total = 0;
  uint32_t first = 0;
  float error = pm.base_error, error_model = pm.base_error_model;
  std::vector<uint8_t> bytes;
  std::vector<VertexSplit> out;
  for (uint32_t count : plan) {
    bytes.clear();
    EXPECT_TRUE(enc.encode_batch(pm.vsplits, first, count, error, error_model, &bytes).is_ok());
    if (bytes.empty()) {  // not smaller than raw: the stream would carry it raw
      EXPECT_TRUE(dec.apply_raw({pm.vsplits.begin() + first, pm.vsplits.begin() + first + count}, first).is_ok());
    } else {
      out.clear();
      // (Encodings 3 and 4 code each batch in that or 2: the chunk would say which.)
      const Status s = dec.decode_batch(enc.batch_encoding(), bytes.data(), bytes.size(), 0, first, count,
                                        header, error, error_model, &out);
      EXPECT_TRUE(s.is_ok()) << s.message();
      if (!s.is_ok()) return 0;
      for (uint32_t k = 0; k < count; ++k) {
        EXPECT_TRUE(same_split(out[k], pm.vsplits[first + k])) << "vsplit " << first + k;
      }
      total += bytes.size();
    }
    error = pm.vsplits[first + count - 1].error;
    error_model = pm.vsplits[first + count - 1].error_model;
    first += count;
  }
  if (skipped != nullptr) *skipped = enc.trials_skipped();
  return total;
}

// Both coded encodings round-trip (1.1 streams stay readable), and encoding 2's local frame
// makes the records smaller on curved surfaces.
TEST_F(VsplCodecTest, BothCodedEncodingsRoundTripAndTheFrameIsSmaller) {
  for (const char* name : {"sphere", "cylinder", "plane", "bunny-lowres"}) {
    SCOPED_TRACE(name);
    ProgressiveMesh prepared;
    ASSERT_TRUE(encode_pm_file(find(name).pm, {}, &prepared).is_ok());
    const size_t v1 = coded_round_trip(prepared, kVsplitEncodingCoded);
    const size_t v2 = coded_round_trip(prepared, kVsplitEncodingFrame);
    ASSERT_GT(v1, 0u);
    ASSERT_GT(v2, 0u);
    if (std::string(name) == "sphere" || std::string(name) == "bunny-lowres") {
      EXPECT_LT(v2, v1);
    }
  }
}

// Encoding 3 round-trips, and on curved meshes built with the default options its predicted
// placements code smaller than encoding 2's segment points and offsets.
TEST_F(VsplCodecTest, PredictedPlacementsRoundTripAndCodeSmaller) {
  for (const char* name : {"sphere", "cylinder", "plane", "bunny-lowres"}) {
    SCOPED_TRACE(name);
    ProgressiveMesh prepared;
    ASSERT_TRUE(encode_pm_file(find(name).pm, {}, &prepared).is_ok());
    const size_t v2 = coded_round_trip(prepared, kVsplitEncodingFrame);
    const size_t v3 = coded_round_trip(prepared, kVsplitEncodingPredicted);
    ASSERT_GT(v2, 0u);
    ASSERT_GT(v3, 0u);
    if (std::string(name) == "sphere" || std::string(name) == "bunny-lowres") {
      EXPECT_LT(v3, v2);
    }
  }
}

// Encodings 4 and 5 round-trip on prepared PMs (canonical wings) and code smaller than
// encodings 3 and 2; on a PM whose wings are not canonical they fall back to 3 and 2.
TEST_F(VsplCodecTest, CanonicalWingsRoundTripAndCodeSmaller) {
  for (const char* name : {"sphere", "cylinder", "plane", "bunny-lowres"}) {
    SCOPED_TRACE(name);
    ProgressiveMesh prepared;
    ASSERT_TRUE(encode_pm_file(find(name).pm, {}, &prepared).is_ok());
    ASSERT_EQ(backwards_wings(prepared), 0u);
    const size_t v2 = coded_round_trip(prepared, kVsplitEncodingFrame);
    const size_t v3 = coded_round_trip(prepared, kVsplitEncodingPredicted);
    const size_t v4 = coded_round_trip(prepared, kVsplitEncodingWings);
    const size_t v5 = coded_round_trip(prepared, kVsplitEncodingFrameWings);
    ASSERT_GT(v2 * v3 * v4 * v5, 0u);
    EXPECT_LT(v4, v3);
    EXPECT_LT(v5, v2);
  }
  // The builder's own order: wings both ways round, so encodings 4 and 5 are never used.
  const ProgressiveMesh& raw = find("bunny-lowres").pm;
  ASSERT_GT(backwards_wings(raw), 0u);
  EXPECT_EQ(coded_round_trip(raw, kVsplitEncodingWings), coded_round_trip(raw, kVsplitEncodingPredicted));
  EXPECT_EQ(coded_round_trip(raw, kVsplitEncodingFrameWings), coded_round_trip(raw, kVsplitEncodingFrame));
}

// Encoding 6 is encoding 4 in another order (a round's records in groups of 4: fronts, then
// placements): it round-trips, codes within half a percent of encoding 4 (the adaptive
// contexts see the same symbols), and is what the encoder writes by default. On the builder's
// own order it falls back to encoding 3, as encoding 4 does.
TEST_F(VsplCodecTest, GroupedRecordsRoundTripAtTheSizeOfEncoding4) {
  for (const char* name : {"sphere", "cylinder", "plane", "bunny-lowres"}) {
    SCOPED_TRACE(name);
    ProgressiveMesh prepared;
    auto bytes = encode_pm_file(find(name).pm, {}, &prepared);
    ASSERT_TRUE(bytes.is_ok());
    const size_t v4 = coded_round_trip(prepared, kVsplitEncodingWings);
    const size_t v6 = coded_round_trip(prepared, kVsplitEncodingGrouped);
    ASSERT_GT(v4 * v6, 0u);
    EXPECT_LE(v6 * 1000, v4 * 1005);
    EXPECT_LE(v4 * 1000, v6 * 1005);
    // (The plane's and the cylinder's batches code smaller plain: 5 or 2.)
    if (std::string(name) == "sphere" || std::string(name) == "bunny-lowres") {
      uint32_t grouped = 0;
      for (const test::RawChunk& b : coded_batches(*bytes)) {
        grouped += (*bytes)[b.payload() + 24] == kVsplitEncodingGrouped;
      }
      EXPECT_GT(grouped, 0u);
    }
  }
  const ProgressiveMesh& raw = find("bunny-lowres").pm;
  EXPECT_EQ(coded_round_trip(raw, kVsplitEncodingGrouped), coded_round_trip(raw, kVsplitEncodingPredicted));
}

// Encoding 4 skips its trial of encoding 2 after clear wins: on the meshes where encoding 4
// wins every batch it skips most trials, and the stream stays within 0.5 % of trying both
// encodings on every batch (round-tripping either way).
TEST_F(VsplCodecTest, SkippedEncodingTrialsCostAlmostNothing) {
  uint32_t skipped_in_all = 0;
  for (const char* name : {"sphere", "cylinder", "plane", "bunny-lowres"}) {
    SCOPED_TRACE(name);
    ProgressiveMesh prepared;
    ASSERT_TRUE(encode_pm_file(find(name).pm, {}, &prepared).is_ok());
    uint32_t skipped = 0, never = 0;
    const size_t tried = coded_round_trip(prepared, kVsplitEncodingWings, false, &never);
    const size_t quick = coded_round_trip(prepared, kVsplitEncodingWings, true, &skipped);
    ASSERT_GT(tried, 0u);
    ASSERT_GT(quick, 0u);
    EXPECT_EQ(never, 0u);
    EXPECT_LE(quick * 1000, tried * 1005);
    skipped_in_all += skipped;
    if (std::string(name) == "bunny-lowres") {
      const uint32_t batches = uint32_t(
          plan_batches(prepared.base_vertices(), uint32_t(prepared.vsplits.size()), {}).size());
      EXPECT_GE(2 * skipped, batches) << skipped << " of " << batches << " trials skipped";
    }
  }
  EXPECT_GT(skipped_in_all, 0u);
}

// The prediction follows the builder: over the closed-fan splits of a default build of a
// curved mesh it is defined for most of them, and it lands far closer to vs(after) than the
// segment point that encoding 2 codes the offset from. On a plane it is never defined (any
// point of the plane is as good, so the builder's choice there is not the faces' to make).
TEST_F(VsplCodecTest, PlacementPredictionLandsNearTheBuildersPlacement) {
  for (const char* name : {"sphere", "bunny-lowres", "plane"}) {
    SCOPED_TRACE(name);
    const ProgressiveMesh& pm = find(name).pm;
    LodMesh mesh;
    ASSERT_TRUE(mesh.reset(pm.base).is_ok());
    std::vector<uint32_t> corners, nb;
    uint32_t closed_splits = 0, predicted = 0;
    double residual = 0, offset = 0;
    for (const VertexSplit& s : pm.vsplits) {
      const bool closed = canonical_fan(mesh, s.vs, corners, nb);
      const auto at = [&](uint32_t v) { return uint32_t(std::find(nb.begin(), nb.end(), v) - nb.begin()); };
      const int32_t* before = &mesh.positions()[3 * size_t(s.vs)];
      const std::array<int64_t, 3> d{int64_t(s.vt_position[0]) - s.vs_position[0],
                                     int64_t(s.vt_position[1]) - s.vs_position[1],
                                     int64_t(s.vt_position[2]) - s.vs_position[2]};
      std::array<int64_t, 3> q;
      if (closed) {
        ++closed_splits;
        if (predict_placement(before, d, mesh.positions().data(), nb, at(s.vl), at(s.vr),
                              pm.quantizer.max_value(), &q)) {
          ++predicted;
          const int j = int(nearest_segment_index(before, s.vs_position.data(), s.vt_position.data()));
          for (int a = 0; a < 3; ++a) {
            residual += std::abs(double(s.vs_position[a] - q[a]));
            offset += std::abs(double(before[a] - segment_point(s.vs_position[a], s.vt_position[a], j)));
          }
        }
      }
      ASSERT_TRUE(mesh.refine(s).is_ok());
    }
    ASSERT_GT(closed_splits, 40u);
    if (std::string(name) == "plane") {
      EXPECT_EQ(predicted, 0u);
    } else {
      EXPECT_GT(predicted, closed_splits * 3 / 4);
      EXPECT_LT(residual, 0.6 * offset) << residual / predicted << " against " << offset / predicted;
    }
  }
}

// predict_placements() is predict_placement() four at a time: the same verdict and the same
// bits for every query, whatever else shares its group. Before each split of four builds, a
// group of 1 to 4 queries on the mesh as it is: the split's own, and others of random vertices
// with random wings (fans of every size, open ones, some made to fail with an edge vector far
// off the grid or both wings at one place); then every vertex of the finest mesh, four at a
// time (a sphere's poles of 40 faces among them: fans past what the lanes take).
TEST_F(VsplCodecTest, GroupedPlacementPredictionsMatchTheScalarOnes) {
  std::mt19937 rng(5);
  uint32_t compared = 0, defined = 0, full_groups = 0, large_fans = 0;
  auto poles = build(test::uv_sphere(10, 40));
  ASSERT_TRUE(poles.is_ok());
  for (const char* name : {"sphere", "bunny-lowres", "plane", "sphere-40"}) {
    SCOPED_TRACE(name);
    const ProgressiveMesh& pm = std::string(name) == "sphere-40" ? *poles : find(name).pm;
    const int32_t max_value = pm.quantizer.max_value();
    LodMesh mesh;
    ASSERT_TRUE(mesh.reset(pm.base).is_ok());
    std::vector<uint32_t> corners;
    std::vector<std::vector<uint32_t>> rings(kPlacementLanes);
    PlacementQuery group[kPlacementLanes];
    // Asks predict_placements() about vertices[0, count) (the first with split s's wings) on
    // the mesh as it is, and compares each answer with predict_placement()'s.
    auto check = [&](const uint32_t* vertices, uint32_t count, const VertexSplit& s, bool own) {
      full_groups += count == kPlacementLanes;
      for (uint32_t slot = 0; slot < count; ++slot) {
        std::vector<uint32_t>& nb = rings[slot];
        PlacementQuery& q = group[slot];
        canonical_fan(mesh, vertices[slot], corners, nb);
        const uint32_t k = uint32_t(nb.size());
        large_fans += k > 32;
        q.p = &mesh.positions()[3 * size_t(vertices[slot])];
        q.nb = &nb;
        for (int a = 0; a < 3; ++a) q.d[size_t(a)] = int64_t(s.vt_position[a]) - s.vs_position[a];
        const auto at = [&](uint32_t w) { return uint32_t(std::find(nb.begin(), nb.end(), w) - nb.begin()); };
        q.il = q.ir = 0;
        if (own && slot == 0) {
          q.il = s.vl == kInvalidIndex ? 0 : at(s.vl);
          q.ir = s.vr == kInvalidIndex ? 0 : at(s.vr);
        } else if (k >= 2) {
          q.il = uint32_t(rng() % k);
          q.ir = (q.il + 1 + uint32_t(rng() % (k - 1))) % k;
        }
        const uint32_t twist = rng() % 16;
        if (twist == 0) q.d = {int64_t(max_value) * 40, -int64_t(max_value) * 40, 3};
        if (twist == 1) q.ir = q.il;
      }
      bool ok[kPlacementLanes];
      std::array<int64_t, 3> out[kPlacementLanes];
      predict_placements(group, count, mesh.positions().data(), max_value, ok, out);
      for (uint32_t i = 0; i < count; ++i) {
        std::array<int64_t, 3> expected{};
        const bool want = predict_placement(group[i].p, group[i].d, mesh.positions().data(),
                                            *group[i].nb, group[i].il, group[i].ir, max_value,
                                            &expected);
        ASSERT_EQ(ok[i], want) << "query " << compared;
        if (want) {
          EXPECT_EQ(out[i], expected) << "query " << compared;
          ++defined;
        }
        ++compared;
      }
    };
    for (const VertexSplit& s : pm.vsplits) {
      uint32_t vertices[kPlacementLanes] = {s.vs};
      const uint32_t count = 1 + uint32_t(rng() % kPlacementLanes);
      for (uint32_t slot = 1; slot < count; ++slot) vertices[slot] = uint32_t(rng() % mesh.vertex_count());
      check(vertices, count, s, true);
      ASSERT_TRUE(mesh.refine(s).is_ok());
    }
    for (uint32_t v = 0; v < mesh.vertex_count(); v += kPlacementLanes) {
      uint32_t vertices[kPlacementLanes];
      const uint32_t count = std::min(kPlacementLanes, mesh.vertex_count() - v);
      for (uint32_t slot = 0; slot < count; ++slot) vertices[slot] = v + slot;
      check(vertices, count, pm.vsplits[rng() % pm.vsplits.size()], false);
    }
  }
  EXPECT_GT(full_groups, 100u);
  EXPECT_GT(defined, compared / 4);
  EXPECT_GT(large_fans, 0u);
}

// The finest mesh's positions, sorted (numbering-independent).
std::vector<std::array<int32_t, 3>> finest_positions(const ProgressiveMesh& pm) {
  auto full = extract_lod(pm, pm.vsplits.size());
  EXPECT_TRUE(full.is_ok());
  std::vector<std::array<int32_t, 3>> out;
  for (size_t v = 0; full.is_ok() && v < full->vertex_count(); ++v) {
    out.push_back({full->positions[3 * v], full->positions[3 * v + 1], full->positions[3 * v + 2]});
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Snapping moves only coarse positions: the stream round-trips, the finest mesh keeps its
// positions, and the placement offsets (now whole steps) code smaller.
TEST_F(VsplCodecTest, SnappedPlacementsKeepTheFinestMeshAndShrinkTheStream) {
  for (const char* name : {"sphere", "bunny-lowres"}) {
    SCOPED_TRACE(name);
    EncodeOptions snap;
    snap.snap_placements = true;
    ProgressiveMesh plain_pm, snapped_pm;
    auto plain = encode_pm_file(find(name).pm, {}, &plain_pm);
    auto snapped = encode_pm_file(find(name).pm, snap, &snapped_pm);
    ASSERT_TRUE(plain.is_ok() && snapped.is_ok());
    auto decoded = decode_pm(snapped->data(), snapped->size());
    ASSERT_TRUE(decoded.is_ok()) << decoded.status().message();
    expect_same_pm(*decoded, snapped_pm);
    EXPECT_EQ(finest_positions(snapped_pm), finest_positions(plain_pm));
    EXPECT_NE(snapped_pm.base.positions, plain_pm.base.positions);  // something moved
    EXPECT_LT(snapped->size(), plain->size());
  }
}

// A PM built with lattice placement: the encoder finds the builder's lattice in every coded
// batch (offset_shift in the payload header: the builder's shift at kOffsetStepShift, some
// lattice at the finer shifts), the stream decodes to exactly the PM it carries, the finest
// mesh is the input's, and the stream is smaller than with the free placement.
TEST_F(VsplCodecTest, LatticePlacementIsCodedOnItsLatticeAndRoundTrips) {
  for (const char* name : {"sphere", "bunny-lowres"}) {
    SCOPED_TRACE(name);
    const Result<Mesh> mesh =
        std::string(name) == "sphere" ? Result<Mesh>(test::uv_sphere(24, 32)) : read_mesh(test::sample_path());
    ASSERT_TRUE(mesh.is_ok());
    ProgressiveMesh free_pm;
    auto free_bytes = encode_pm_file(find(name).pm, {}, &free_pm);
    ASSERT_TRUE(free_bytes.is_ok());
    for (int shift : {kOffsetStepShift, kMaxLatticeShift}) {
      SCOPED_TRACE(shift);
      BuildOptions o;
      o.lattice_placement = true;
      o.lattice_shift = shift;
      auto pm = build(*mesh, 14, o);
      ASSERT_TRUE(pm.is_ok()) << pm.status().message();
      ProgressiveMesh prepared;
      auto bytes = encode_pm_file(*pm, {}, &prepared);
      ASSERT_TRUE(bytes.is_ok()) << bytes.status().message();
      const std::vector<test::RawChunk> batches = coded_batches(*bytes);
      ASSERT_FALSE(batches.empty());
      for (const test::RawChunk& b : batches) {
        // (Encodings 3 and 4 where their predictions code smaller: they keep encoding 2's
        // lattice for the records they do not predict.)
        const uint8_t encoding = (*bytes)[b.payload() + 24];
        ASSERT_TRUE(encoding >= kVsplitEncodingFrame && encoding <= kVsplitEncodingGrouped);
        const int offset_shift = (*bytes)[b.payload() + kVsplPrefixSize + 4];
        if (shift == kOffsetStepShift) {
          EXPECT_EQ(offset_shift, shift) << "batch at byte " << b.offset;
        } else {
          EXPECT_GE(offset_shift, kOffsetStepShift) << "batch at byte " << b.offset;
        }
      }
      auto decoded = decode_pm(bytes->data(), bytes->size());
      ASSERT_TRUE(decoded.is_ok()) << decoded.status().message();
      expect_same_pm(*decoded, prepared);
      EXPECT_EQ(finest_positions(*decoded), finest_positions(free_pm));
      if (shift == kOffsetStepShift) {
        EXPECT_LT(bytes->size(), free_bytes->size());
      }
    }
  }
}

// The builder's nearest_segment_index (common/pm_builder.h) is the coder's j.
// A fuzzer finding: a pentagon fanned into 3 triangles, at 24 bits, where the edge vectors are
// millions of grid units long. Every coded batch must decode, at every bit depth.
TEST(VsplCodecBitsTest, LongEdgesRoundTripAtEveryBitDepth) {
  Mesh pentagon;
  pentagon.positions = {1, 0, 0, 1, 1, 0, 0, 1, 0, 0, 0, 1, 1, 0, 1};
  pentagon.indices = {0, 1, 2, 0, 2, 3, 0, 3, 4};
  for (int bits : {8, 14, 20, 24}) {
    for (CollapseMode mode : {CollapseMode::kFull, CollapseMode::kHalfEdge}) {
      SCOPED_TRACE(std::to_string(bits) + " bits, mode " + std::to_string(int(mode)));
      BuildOptions options;
      options.mode = mode;
      Result<ProgressiveMesh> pm = build(pentagon, bits, options);
      ASSERT_TRUE(pm.is_ok()) << pm.status().message();
      ASSERT_FALSE(pm->vsplits.empty());
      for (const EncodeOptions& encode : {EncodeOptions{}, EncodeOptions{4, 2, 256}}) {
        auto checksum = finest_lod_checksum(*pm);
        ASSERT_TRUE(checksum.is_ok());
        const std::vector<uint8_t> bytes = encode_pm(*pm, *checksum, encode);
        DecodeInfo info;
        auto decoded = decode_pm(bytes.data(), bytes.size(), &info);
        ASSERT_TRUE(decoded.is_ok()) << decoded.status().message();
        EXPECT_TRUE(info.complete);
        EXPECT_EQ(decoded->vsplits.size(), pm->vsplits.size());
      }
    }
  }
}

TEST(VsplitPlacementTest, NearestSegmentIndexIsTheCodersPlacement) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int32_t> any(0, 16383), near(-40, 40);
  for (int trial = 0; trial < 20000; ++trial) {
    std::array<int32_t, 3> a, b, p;
    for (int k = 0; k < 3; ++k) {
      a[size_t(k)] = any(rng);
      // Short edges too, where segment points coincide and ties decide.
      b[size_t(k)] = trial % 2 ? any(rng) : a[size_t(k)] + near(rng) / 8;
      p[size_t(k)] = (a[size_t(k)] + b[size_t(k)]) / 2 + near(rng);
    }
    ASSERT_EQ(nearest_segment_index(p.data(), a.data(), b.data()), nearest_segment_point(p.data(), a, b));
  }
}

TEST(VsplitFrameTest, FanNormalAndTangentPlane) {
  // A vertex in the plane z = 7 with a closed ring of 4: the normal is along +z (fan order is
  // counter-clockwise seen from +z), and in-plane vectors need no normal-axis component.
  QuantizedMesh m;
  m.positions = {10, 10, 7, 20, 10, 7, 10, 20, 7, 0, 10, 7, 10, 0, 7};
  m.indices = {0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 1};
  LodMesh mesh;
  ASSERT_TRUE(mesh.reset(m).is_ok());
  std::vector<uint32_t> corners, nb;
  const bool closed = canonical_fan(mesh, 0, corners, nb);
  ASSERT_TRUE(closed);
  const LocalFrame f = fan_frame(mesh, 0, nb, closed);
  EXPECT_EQ(f.axis, 2);
  EXPECT_EQ(f.t1, 0);
  EXPECT_EQ(f.t2, 1);
  EXPECT_GT(f.normal[2], 0);
  EXPECT_EQ(f.normal[0], 0);
  EXPECT_EQ(tangent_complete(f, 13, -5), 0);
  // Tilted normal (1, 0, 2): the tangent plane has z = -x / 2, rounded half up.
  LocalFrame tilted;
  tilted.normal = {1, 0, 2};
  EXPECT_EQ(tangent_complete(tilted, 4, 3), -2);
  EXPECT_EQ(tangent_complete(tilted, 3, 0), -1);   // -1.5 rounds to -1
  EXPECT_EQ(tangent_complete(tilted, -3, 0), 2);   // 1.5 rounds to 2
  EXPECT_EQ(div_round(-7, 2), -3);
  EXPECT_EQ(div_round(7, 2), 4);
  // No frame: no prediction.
  EXPECT_EQ(tangent_complete(LocalFrame{}, 100, 100), 0);
}

// wing_start_at(rank) is order[rank] of wing_start_order, for every gap and rank of every
// closed fan of the base and the half-way LOD of two builds (ties included: a grid's rings
// are symmetric) and of a sphere with 40-face poles.
TEST(VsplitWingsTest, StartAtRankIsTheSortedOrdersEntry) {
  uint32_t checked = 0;
  auto poles = build(test::uv_sphere(10, 40));
  ASSERT_TRUE(poles.is_ok());
  auto sphere = extract_lod(*poles, poles->vsplits.size());
  ASSERT_TRUE(sphere.is_ok());
  for (Result<Mesh> input : {Result<Mesh>(test::grid_plane(10)), read_mesh(test::sample_path())}) {
    ASSERT_TRUE(input.is_ok());
    auto pm = build(*input);
    ASSERT_TRUE(pm.is_ok());
    for (const QuantizedMesh& m : {pm->base, *extract_lod(*pm, pm->vsplits.size() / 2), *sphere}) {
      LodMesh mesh;
      ASSERT_TRUE(mesh.reset(m).is_ok());
      std::vector<uint32_t> corners, nb;
      for (uint32_t v = 0; v < mesh.vertex_count(); ++v) {
        if (!canonical_fan(mesh, v, corners, nb)) continue;
        const uint32_t k = uint32_t(nb.size());
        for (uint32_t gap = 1; gap < k; ++gap) {
          if (!ranks_wing_starts(k, gap)) continue;
          uint32_t order[kMaxTreeSize];
          wing_start_order(mesh, v, nb, gap, order);
          for (uint32_t r = 0; r < k - gap; ++r) {
            ASSERT_EQ(wing_start_at(mesh, v, nb, gap, r), order[r]) << "vertex " << v << " gap " << gap;
            ++checked;
          }
        }
      }
    }
  }
  EXPECT_GT(checked, 1000u);
}

// Encoding 4's wing starts: for a ring of 6 around vertex 0 with neighbours 2 and 5 nearest,
// the pair (2, 5) three apart comes first, then by distance, ties by position.
TEST(VsplitWingsTest, StartsOfNearerWingPairsComeFirst) {
  // Vertex 0 at (100, 100, 0); ring 1..6 counter-clockwise at distances 40, 10, 40, 40, 10, 40
  // (squared: 1600, 100, ...), in the plane.
  QuantizedMesh m;
  m.positions = {100, 100, 0, 140, 100, 0, 105, 109, 0, 80, 135, 0,
                 60, 100, 0, 95, 91, 0, 120, 65, 0};
  m.indices = {0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 5, 0, 5, 6, 0, 6, 1};
  LodMesh mesh;
  ASSERT_TRUE(mesh.reset(m).is_ok());
  std::vector<uint32_t> corners, nb;
  ASSERT_TRUE(canonical_fan(mesh, 0, corners, nb));
  ASSERT_EQ(nb.size(), 6u);
  EXPECT_EQ(nb[0], 1u);  // the smallest neighbour first
  std::array<uint32_t, kMaxTreeSize> order{};
  wing_start_order(mesh, 0, nb, 3, order.data());
  // Starts 0, 1, 2 pair opposite vertices: the near pair (2, 5) first, then the two far ones
  // in position order; each key is the pair's summed squared distances.
  auto sq = [&](uint32_t v) {
    int64_t s = 0;
    for (int a = 0; a < 3; ++a) s += int64_t(m.positions[3 * v + a] - m.positions[a]) * (m.positions[3 * v + a] - m.positions[a]);
    return s;
  };
  const uint32_t at2 = uint32_t(std::find(nb.begin(), nb.end(), 2u) - nb.begin());
  const uint32_t at5 = uint32_t(std::find(nb.begin(), nb.end(), 5u) - nb.begin());
  const uint32_t near_start = std::min(at2, at5);
  ASSERT_EQ(std::max(at2, at5), near_start + 3);
  EXPECT_EQ(order[0], near_start);
  for (uint32_t i = 1; i < 3; ++i) {
    const int64_t before = sq(nb[order[i - 1]]) + sq(nb[order[i - 1] + 3]);
    const int64_t here = sq(nb[order[i]]) + sq(nb[order[i] + 3]);
    EXPECT_TRUE(before < here || (before == here && order[i - 1] < order[i])) << i;
  }
  ASSERT_TRUE(ranks_wing_starts(6, 3));
  EXPECT_FALSE(ranks_wing_starts(40, 3));
}

TEST(RangeCoderTest, RoundTripsBitsAndIntegersAndConsumesExactly) {
  std::mt19937 rng(3);
  std::vector<uint8_t> out;
  std::vector<int64_t> values;
  {
    RangeEncoder rc(&out);
    SIntModel m;
    BitModel bit;
    for (int i = 0; i < 5000; ++i) {
      const int64_t v = int64_t(rng() % 2001) - 1000 + (i % 97 == 0 ? (int64_t(1) << 38) : 0);
      values.push_back(v);
      encode_sint(rc, m, v);
      rc.encode(bit, uint32_t(i % 3 == 0));
    }
    rc.flush();
  }
  RangeDecoder rc(out.data(), out.size());
  ASSERT_TRUE(rc.init_ok());
  SIntModel m;
  BitModel bit;
  for (int i = 0; i < 5000; ++i) {
    ASSERT_EQ(decode_sint(rc, m), values[size_t(i)]) << i;
    ASSERT_EQ(rc.decode(bit), uint32_t(i % 3 == 0));
  }
  EXPECT_TRUE(rc.consumed_exactly());
  // A byte short: the decoder reads zeros past the end and says so.
  RangeDecoder short_rc(out.data(), out.size() - 1);
  SIntModel m2;
  BitModel bit2;
  for (int i = 0; i < 5000; ++i) {
    (void)decode_sint(short_rc, m2);
    (void)short_rc.decode(bit2);
  }
  EXPECT_FALSE(short_rc.consumed_exactly());
}

}  // namespace
}  // namespace pm
