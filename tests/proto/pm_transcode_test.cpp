#include "proto/pm_transcode.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cstring>
#include <string>
#include <vector>

#include "common/checksum.h"
#include "common/mesh_clean.h"
#include "common/mesh_io.h"
#include "common/pm_builder.h"
#include "proto/pm_file.h"
#include "proto/pm_format.h"
#include "test_meshes.h"

namespace pm {
namespace {

struct Stream {
  std::string name;
  std::vector<uint8_t> bytes;  // as pmstream-build writes it (format 1.5, default options)
};

Stream make_stream(const std::string& name, const Mesh& input) {
  Result<Mesh> clean = clean_mesh(input, nullptr);
  EXPECT_TRUE(clean.is_ok());
  Result<Quantizer> q = fit_quantizer(*clean, 14);
  EXPECT_TRUE(q.is_ok());
  Result<ProgressiveMesh> pm = build_progressive_mesh(quantize(*clean, *q), *q, BuildOptions{});
  EXPECT_TRUE(pm.is_ok());
  Result<std::vector<uint8_t>> bytes = encode_pm_file(*pm);
  EXPECT_TRUE(bytes.is_ok()) << bytes.status().message();
  return {name, *bytes};
}

std::vector<Stream> streams() {
  std::vector<Stream> out;
  out.push_back(make_stream("sphere", test::uv_sphere(24, 32)));
  out.push_back(make_stream("plane", test::grid_plane(12)));        // open: vr absent
  out.push_back(make_stream("cylinder", test::open_cylinder(10, 24)));
  Result<Mesh> bunny = read_mesh(test::sample_path());
  EXPECT_TRUE(bunny.is_ok());
  out.push_back(make_stream("bunny-lowres", *bunny));
  return out;
}

struct Batch {
  uint32_t first = 0, count = 0;
  uint8_t encoding = 0;
};

std::vector<Batch> batches_of(const std::vector<uint8_t>& bytes, const DecodeInfo& info) {
  std::vector<Batch> out;
  for (const ChunkSpan& c : info.chunks) {
    if (c.type != kChunkVspl) continue;
    const uint8_t* p = bytes.data() + c.offset + kChunkPrefixSize;
    Batch b;
    std::memcpy(&b.first, p, 4);
    std::memcpy(&b.count, p + 4, 4);
    b.encoding = p[24];
    out.push_back(b);
  }
  return out;
}

bool same_splits(const ProgressiveMesh& a, const ProgressiveMesh& b) {
  if (a.vsplits.size() != b.vsplits.size()) return false;
  for (size_t i = 0; i < a.vsplits.size(); ++i) {
    const VertexSplit &x = a.vsplits[i], &y = b.vsplits[i];
    if (x.vs != y.vs || x.vl != y.vl || x.vr != y.vr || x.vs_position != y.vs_position ||
        x.vt_position != y.vt_position ||
        std::bit_cast<uint32_t>(x.error) != std::bit_cast<uint32_t>(y.error) ||
        std::bit_cast<uint32_t>(x.error_model) != std::bit_cast<uint32_t>(y.error_model)) {
      return false;
    }
  }
  return true;
}

TEST(PmTranscodeTest, EveryOlderFormatCarriesTheSameSplitsInTheSameBatches) {
  for (const Stream& s : streams()) {
    SCOPED_TRACE(s.name);
    DecodeInfo info;
    Result<ProgressiveMesh> original = decode_pm(s.bytes.data(), s.bytes.size(), &info);
    ASSERT_TRUE(original.is_ok()) << original.status().message();
    ASSERT_GT(original->vsplits.size(), 50u);
    const std::vector<Batch> original_batches = batches_of(s.bytes, info);
    // Canonical wings everywhere (encodings 4 to 6); flat meshes take 5 rather than 6.
    uint16_t newest = 0;
    for (const Batch& b : original_batches) newest = std::max(newest, minor_of_vsplit_encoding(b.encoding));
    EXPECT_GE(newest, 4);
    EXPECT_EQ(minor_needed(s.bytes.data(), info.chunks), newest);

    for (uint16_t minor = 0; minor < kPmVersionMinor; ++minor) {
      SCOPED_TRACE("format 1." + std::to_string(minor));
      Result<std::vector<uint8_t>> out = transcode_pm(s.bytes.data(), s.bytes.size(), minor);
      ASSERT_TRUE(out.is_ok()) << out.status().message();
      DecodeInfo out_info;
      Result<ProgressiveMesh> decoded = decode_pm(out->data(), out->size(), &out_info);
      ASSERT_TRUE(decoded.is_ok()) << decoded.status().message();
      EXPECT_TRUE(out_info.complete);
      EXPECT_EQ(out_info.header.version_minor, minor);
      EXPECT_EQ(out_info.header.finest_checksum, info.header.finest_checksum);
      EXPECT_EQ(out_info.header.batch_count, info.header.batch_count);
      EXPECT_EQ(decoded->base.positions, original->base.positions);
      EXPECT_EQ(decoded->base.indices, original->base.indices);
      EXPECT_TRUE(same_splits(*decoded, *original));
      Result<uint32_t> finest = finest_lod_checksum(*decoded);
      ASSERT_TRUE(finest.is_ok());
      EXPECT_EQ(*finest, info.header.finest_checksum);

      // Same batch boundaries (so from_batch means the same), none in a newer encoding, and
      // coded wherever the version has a coded encoding.
      const std::vector<Batch> b = batches_of(*out, out_info);
      ASSERT_EQ(b.size(), original_batches.size());
      uint32_t coded = 0;
      for (size_t k = 0; k < b.size(); ++k) {
        EXPECT_EQ(b[k].first, original_batches[k].first);
        EXPECT_EQ(b[k].count, original_batches[k].count);
        EXPECT_LE(minor_of_vsplit_encoding(b[k].encoding), minor) << "batch " << k;
        coded += b[k].encoding != kVsplitEncodingRaw;
      }
      EXPECT_EQ(coded, minor == 0 ? 0u : uint32_t(b.size()));
      EXPECT_LE(minor_needed(out->data(), out_info.chunks), minor);
      // The BASE chunk is the original's, byte for byte (a Draco base is not re-encoded).
      const auto base_of = [](const std::vector<uint8_t>& bytes, const DecodeInfo& i) {
        for (const ChunkSpan& c : i.chunks) {
          if (c.type == kChunkBase) {
            return std::vector<uint8_t>(bytes.begin() + c.offset, bytes.begin() + c.offset + c.size);
          }
        }
        return std::vector<uint8_t>();
      };
      EXPECT_EQ(base_of(*out, out_info), base_of(s.bytes, info));
    }
  }
}

TEST(PmTranscodeTest, OlderFormatsCostBytesAndTheCurrentOneIsTheStreamItself) {
  const std::vector<Stream> all = streams();
  const Stream& s = all.back();  // bunny-lowres
  Result<std::vector<uint8_t>> same = transcode_pm(s.bytes.data(), s.bytes.size(), kPmVersionMinor);
  ASSERT_TRUE(same.is_ok());
  EXPECT_EQ(*same, s.bytes);  // the encoder is deterministic, and the plan is the stream's
  Result<std::vector<uint8_t>> raw = transcode_pm(s.bytes.data(), s.bytes.size(), 0);
  Result<std::vector<uint8_t>> first = transcode_pm(s.bytes.data(), s.bytes.size(), 1);
  ASSERT_TRUE(raw.is_ok() && first.is_ok());
  EXPECT_LT(first->size(), raw->size());
  EXPECT_LT(s.bytes.size(), first->size());
}

TEST(PmTranscodeTest, RefusesWhatItCannotRewrite) {
  const Stream s = make_stream("sphere", test::uv_sphere(12, 16));
  Result<std::vector<uint8_t>> newer = transcode_pm(s.bytes.data(), s.bytes.size(), kPmVersionMinor + 1);
  ASSERT_FALSE(newer.is_ok());
  EXPECT_EQ(newer.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(newer.status().message().find("newer than this encoder"), std::string::npos);

  // Cut after the last VSPL chunk: a valid partial stream, but not one to serve in full.
  DecodeInfo info;
  ASSERT_TRUE(decode_pm(s.bytes.data(), s.bytes.size(), &info).is_ok());
  const ChunkSpan done = info.chunks.back();
  ASSERT_EQ(done.type, kChunkDone);
  Result<std::vector<uint8_t>> partial = transcode_pm(s.bytes.data(), done.offset, 2);
  ASSERT_FALSE(partial.is_ok());
  EXPECT_NE(partial.status().message().find("without DONE"), std::string::npos);

  // Cut inside a chunk, and a damaged byte: the decoder's errors.
  Result<std::vector<uint8_t>> cut = transcode_pm(s.bytes.data(), done.offset - 3, 2);
  ASSERT_FALSE(cut.is_ok());
  EXPECT_EQ(cut.status().code(), StatusCode::kTruncated);
  std::vector<uint8_t> damaged = s.bytes;
  damaged[damaged.size() / 2] ^= 0x10;
  Result<std::vector<uint8_t>> bad = transcode_pm(damaged.data(), damaged.size(), 2);
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().message().find("CRC"), std::string::npos) << bad.status().message();
}

}  // namespace
}  // namespace pm
