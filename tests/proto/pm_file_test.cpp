#include "proto/pm_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "alloc_hooks.h"
#include "common/checksum.h"
#include "common/lod_mesh.h"
#include "pm_test_helpers.h"

namespace pm {
namespace {

using test::fix_crc;
using test::put_u32;
using test::RawChunk;
using test::walk_chunks;

constexpr uint32_t kTestChecksum = 0xC0FFEE11u;
constexpr uint32_t kTestVsplits = 37;
// Batches of 4, 8, 16, 9 records.
const EncodeOptions kTestOptions{.first_batch = 4, .growth = 2, .max_batch = 16};

// Byte offsets in the test stream (see proto/PROTOCOL.md): signature, HEAD (80-byte payload),
// BASE (tetrahedron: 12 + 4 * 12 + 4 * 12 bytes), then the first VSPL.
constexpr size_t kHeadAt = 8;
constexpr size_t kBaseAt = kHeadAt + kChunkOverhead + kHeadPayloadSize;  // 100
constexpr size_t kFirstVsplAt = kBaseAt + kChunkOverhead + 108;          // 220

std::vector<uint8_t> test_stream() {
  return encode_pm(test::format_valid_pm(kTestVsplits), kTestChecksum, kTestOptions);
}

bool same_float(float a, float b) {
  return std::bit_cast<uint32_t>(a) == std::bit_cast<uint32_t>(b);
}

void expect_same_vsplit(const VertexSplit& a, const VertexSplit& b, size_t i) {
  EXPECT_EQ(a.vs, b.vs) << "vsplit " << i;
  EXPECT_EQ(a.vl, b.vl) << "vsplit " << i;
  EXPECT_EQ(a.vr, b.vr) << "vsplit " << i;
  EXPECT_EQ(a.vs_position, b.vs_position) << "vsplit " << i;
  EXPECT_EQ(a.vt_position, b.vt_position) << "vsplit " << i;
  EXPECT_TRUE(same_float(a.error, b.error)) << "vsplit " << i;
  EXPECT_TRUE(same_float(a.error_model, b.error_model)) << "vsplit " << i;
}

// b must equal a, except that b may have only the first `vsplits` splits.
void expect_same_pm(const ProgressiveMesh& a, const ProgressiveMesh& b, size_t vsplits) {
  EXPECT_EQ(a.quantizer.bits, b.quantizer.bits);
  EXPECT_EQ(a.quantizer.origin, b.quantizer.origin);
  EXPECT_EQ(a.quantizer.step, b.quantizer.step);
  EXPECT_EQ(a.base.positions, b.base.positions);
  EXPECT_EQ(a.base.indices, b.base.indices);
  EXPECT_TRUE(same_float(a.base_error, b.base_error));
  EXPECT_TRUE(same_float(a.base_error_model, b.base_error_model));
  ASSERT_EQ(b.vsplits.size(), vsplits);
  for (size_t i = 0; i < vsplits; ++i) expect_same_vsplit(a.vsplits[i], b.vsplits[i], i);
}

Result<ProgressiveMesh> decode(const std::vector<uint8_t>& bytes, DecodeInfo* info = nullptr,
                               const DecodeOptions& options = {}) {
  return decode_pm(bytes.data(), bytes.size(), info, options);
}

// Decodes `bytes`, expects an error of `code` whose message contains `text`.
void expect_error(const std::vector<uint8_t>& bytes, StatusCode code, const std::string& text) {
  auto r = decode(bytes);
  ASSERT_FALSE(r.is_ok()) << "expected: " << text;
  EXPECT_EQ(r.status().code(), code) << r.status().message();
  EXPECT_NE(r.status().message().find(text), std::string::npos)
      << "message: " << r.status().message() << "\nexpected to contain: " << text;
}

// Collects a decoder's events back into a PM.
struct Collected {
  ProgressiveMesh pm;
  int headers = 0, bases = 0, batches = 0, dones = 0;
  std::vector<uint32_t> batch_firsts;
};

void drain(PmStreamDecoder& d, Collected& c) {
  while (auto e = d.next_event()) {
    if (auto* h = std::get_if<PmHeader>(&*e)) {
      ++c.headers;
      c.pm.quantizer = h->quantizer;
      c.pm.base_error = h->base_error;
      c.pm.base_error_model = h->base_error_model;
    } else if (auto* m = std::get_if<QuantizedMesh>(&*e)) {
      ++c.bases;
      c.pm.base = *m;
    } else if (auto* b = std::get_if<VsplitBatch>(&*e)) {
      ++c.batches;
      c.batch_firsts.push_back(b->first_index);
      c.pm.vsplits.insert(c.pm.vsplits.end(), b->vsplits.begin(), b->vsplits.end());
    } else {
      ++c.dones;
    }
  }
}

// --- Encoding and layout -------------------------------------------------------------------

TEST(PmFileTest, BatchPlanStartsSmallGrowsAndCaps) {
  // After a base of 4 vertices (the test stream's tetrahedron).
  EXPECT_EQ(plan_batches(4, 0, kTestOptions), std::vector<uint32_t>{});
  EXPECT_EQ(plan_batches(4, 3, kTestOptions), (std::vector<uint32_t>{3}));
  EXPECT_EQ(plan_batches(4, 37, kTestOptions), (std::vector<uint32_t>{4, 8, 16, 9}));
  EXPECT_EQ(plan_batches(4, 60, kTestOptions), (std::vector<uint32_t>{4, 8, 16, 16, 16}));
  // The default: at least 16, then half the vertices so far (rounded down), capped at 1024.
  const std::vector<uint32_t> d = plan_batches(4, 20000, EncodeOptions{});
  ASSERT_GE(d.size(), 14u);
  EXPECT_EQ(std::vector<uint32_t>(d.begin(), d.begin() + 14),
            (std::vector<uint32_t>{16, 16, 18, 27, 40, 60, 90, 135, 203, 304, 456, 684, 1024, 1024}));
  uint64_t sum = 0;
  for (uint32_t n : d) sum += n;
  EXPECT_EQ(sum, 20000u);
  // The steps follow the mesh, not the batch count: a large base starts with large batches.
  EXPECT_EQ(plan_batches(100, 100, EncodeOptions{}), (std::vector<uint32_t>{50, 50}));
  EXPECT_EQ(plan_batches(10000, 5000, EncodeOptions{}),
            (std::vector<uint32_t>{1024, 1024, 1024, 1024, 904}));
  // growth 1 keeps a constant size; first_batch above the cap is capped.
  EXPECT_EQ(plan_batches(4, 5, {.first_batch = 2, .growth = 1, .max_batch = 9}),
            (std::vector<uint32_t>{2, 2, 1}));
  EXPECT_EQ(plan_batches(4, 5, {.first_batch = 8, .growth = 2, .max_batch = 3}),
            (std::vector<uint32_t>{3, 2}));
}

TEST(PmFileTest, RefusesBatchOptionsThatMakeNoProgress) {
  const ProgressiveMesh pm = test::format_valid_pm(kTestVsplits);
  for (const EncodeOptions& bad :
       {EncodeOptions{.first_batch = 0}, EncodeOptions{.growth = 0.5},
        EncodeOptions{.growth = std::nan("")},
        EncodeOptions{.growth = HUGE_VAL}, EncodeOptions{.max_batch = 0}}) {
    auto r = encode_pm_file(pm, bad);
    ASSERT_FALSE(r.is_ok());
    EXPECT_NE(r.status().message().find("batch"), std::string::npos) << r.status().message();
  }
}

TEST(PmFileTest, LayoutMatchesProtocolDocument) {
  const std::vector<uint8_t> bytes = test_stream();
  ASSERT_EQ(std::vector<uint8_t>(bytes.begin(), bytes.begin() + 8),
            (std::vector<uint8_t>{0x89, 'P', 'M', 'S', '\r', '\n', 0x1A, '\n'}));
  const std::vector<RawChunk> chunks = walk_chunks(bytes);
  ASSERT_EQ(chunks.size(), 7u);
  EXPECT_EQ(chunks[0].type, kChunkHead);
  EXPECT_EQ(chunks[0].offset, kHeadAt);
  EXPECT_EQ(chunks[0].length, kHeadPayloadSize);
  EXPECT_EQ(std::string(bytes.begin() + 8, bytes.begin() + 12), "HEAD");
  EXPECT_EQ(chunks[1].type, kChunkBase);
  EXPECT_EQ(chunks[1].offset, kBaseAt);
  for (int i = 2; i < 6; ++i) EXPECT_EQ(chunks[i].type, kChunkVspl);
  EXPECT_EQ(chunks[2].offset, kFirstVsplAt);
  EXPECT_EQ(chunks[2].length, kVsplPrefixSize + 4 * kRawVsplitSize);
  EXPECT_EQ(chunks[5].length, kVsplPrefixSize + 9 * kRawVsplitSize);
  EXPECT_EQ(chunks[6].type, kChunkDone);
  EXPECT_EQ(chunks[6].length, 0u);
  EXPECT_EQ(chunks[6].end(), bytes.size());
  // The CRC covers type, length and payload.
  for (const RawChunk& c : chunks) {
    EXPECT_EQ(load_u32_le(&bytes[c.end() - 4]), crc32c(&bytes[c.offset], 8 + c.length));
  }
  // HEAD fields at their documented payload offsets.
  const uint8_t* head = &bytes[chunks[0].payload()];
  EXPECT_EQ(head[0] | head[1] << 8, kPmVersionMajor);
  EXPECT_EQ(head[8], 10);  // quantization bits
  EXPECT_EQ(load_u32_le(head + 44), 4u);
  EXPECT_EQ(load_u32_le(head + 52), kTestVsplits);
  EXPECT_EQ(load_u32_le(head + 56), 4 + kTestVsplits);
  EXPECT_EQ(load_u32_le(head + 64), 4u);  // batches
  EXPECT_EQ(load_u32_le(head + 68), kTestChecksum);
  // Total: signature, framing, HEAD, BASE, 4 batch prefixes, 44 bytes per vsplit.
  EXPECT_EQ(bytes.size(), 8 + 7 * kChunkOverhead + 80 + 108 + 4 * kVsplPrefixSize +
                              kTestVsplits * kRawVsplitSize);
}

TEST(PmFileTest, RoundTripKeepsEveryField) {
  const ProgressiveMesh pm = test::format_valid_pm(kTestVsplits);
  ASSERT_TRUE(validate_pm(pm).is_ok());
  const std::vector<uint8_t> bytes = encode_pm(pm, kTestChecksum, kTestOptions);
  DecodeInfo info;
  auto r = decode(bytes, &info);
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  expect_same_pm(pm, *r, pm.vsplits.size());
  EXPECT_TRUE(info.complete);
  EXPECT_EQ(info.batches_received, 4u);
  EXPECT_EQ(info.vsplits_received, kTestVsplits);
  EXPECT_EQ(info.skipped_chunks, 0u);
  const PmHeader& h = info.header;
  EXPECT_EQ(h.version_major, kPmVersionMajor);
  EXPECT_EQ(h.version_minor, kPmVersionMinor);
  EXPECT_EQ(h.flags, 0u);
  EXPECT_EQ(h.base_vertices, 4u);
  EXPECT_EQ(h.base_faces, 4u);
  EXPECT_EQ(h.vsplit_count, kTestVsplits);
  EXPECT_EQ(h.full_vertices, 4 + kTestVsplits);
  EXPECT_EQ(h.full_faces, lod_face_counts(pm).back());
  EXPECT_EQ(h.batch_count, 4u);
  EXPECT_EQ(h.finest_checksum, kTestChecksum);
  // Chunk spans tile the stream after the signature.
  ASSERT_EQ(info.chunks.size(), 7u);
  uint64_t at = kPmSignature.size();
  for (const ChunkSpan& c : info.chunks) {
    EXPECT_EQ(c.offset, at);
    at += c.size;
  }
  EXPECT_EQ(at, bytes.size());
}

TEST(PmFileTest, RoundTripWithoutVsplits) {
  const ProgressiveMesh pm = test::format_valid_pm(0);
  const std::vector<uint8_t> bytes = encode_pm(pm, 0, kTestOptions);
  EXPECT_EQ(walk_chunks(bytes).size(), 3u);  // HEAD, BASE, DONE
  DecodeInfo info;
  auto r = decode(bytes, &info);
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  expect_same_pm(pm, *r, 0);
  EXPECT_TRUE(info.complete);
  EXPECT_EQ(info.header.batch_count, 0u);
}

TEST(PmFileTest, BatchesCarryCountsAndErrorsAfterThem) {
  const ProgressiveMesh pm = test::format_valid_pm(kTestVsplits);
  const std::vector<uint8_t> bytes = encode_pm(pm, kTestChecksum, kTestOptions);
  PmStreamDecoder d;
  ASSERT_TRUE(d.feed(bytes.data(), bytes.size()).is_ok());
  ASSERT_TRUE(d.finish().is_ok());
  const std::vector<uint32_t> faces = lod_face_counts(pm);
  uint32_t expected_first = 0;
  int batches = 0;
  while (auto e = d.next_event()) {
    const VsplitBatch* b = std::get_if<VsplitBatch>(&*e);
    if (b == nullptr) continue;
    ++batches;
    const uint32_t end = b->first_index + uint32_t(b->vsplits.size());
    EXPECT_EQ(b->first_index, expected_first);
    EXPECT_EQ(b->vertices_after, pm.base_vertices() + end);
    EXPECT_EQ(b->faces_after, faces[end]);
    EXPECT_EQ(b->error_after, pm.vsplits[end - 1].error);
    EXPECT_EQ(b->error_model_after, pm.vsplits[end - 1].error_model);
    expected_first = end;
  }
  EXPECT_EQ(batches, 4);
  EXPECT_EQ(expected_first, kTestVsplits);
}

// --- Truncation and streaming --------------------------------------------------------------

TEST(PmFileTest, EveryPrefixIsRejectedExceptBatchBoundaries) {
  const ProgressiveMesh pm = test::format_valid_pm(kTestVsplits);
  const std::vector<uint8_t> bytes = encode_pm(pm, kTestChecksum, kTestOptions);
  // Valid partial streams end right after BASE or after a VSPL: n -> vsplits in the PM.
  std::map<size_t, size_t> boundaries;
  size_t vsplits = 0;
  for (const RawChunk& c : walk_chunks(bytes)) {
    if (c.type == kChunkBase) boundaries[c.end()] = 0;
    if (c.type == kChunkVspl) {
      vsplits += (c.length - kVsplPrefixSize) / kRawVsplitSize;
      boundaries[c.end()] = vsplits;
    }
  }
  ASSERT_EQ(boundaries.size(), 5u);
  for (size_t n = 0; n < bytes.size(); ++n) {
    // Own buffer, so ASan sees any overread.
    const std::vector<uint8_t> prefix(bytes.begin(), bytes.begin() + std::ptrdiff_t(n));
    DecodeInfo info;
    auto r = decode(prefix, &info);
    auto it = boundaries.find(n);
    if (it == boundaries.end()) {
      ASSERT_FALSE(r.is_ok()) << "prefix " << n;
      EXPECT_EQ(r.status().code(), StatusCode::kTruncated) << r.status().message();
      EXPECT_NE(r.status().message().find("truncated"), std::string::npos);
    } else {
      ASSERT_TRUE(r.is_ok()) << "prefix " << n << ": " << r.status().message();
      EXPECT_FALSE(info.complete);
      EXPECT_EQ(info.vsplits_received, it->second);
      expect_same_pm(pm, *r, it->second);
    }
  }
  DecodeInfo info;
  auto full = decode(bytes, &info);
  ASSERT_TRUE(full.is_ok());
  EXPECT_TRUE(info.complete);
}

TEST(PmFileTest, TruncationMessageSaysWhere) {
  std::vector<uint8_t> bytes = test_stream();
  bytes.resize(kFirstVsplAt + 30);
  expect_error(bytes, StatusCode::kTruncated,
               "truncated chunk at byte 220: the stream ends after 30 of its " +
                   std::to_string(kChunkOverhead + kVsplPrefixSize + 4 * kRawVsplitSize) +
                   " bytes (VSPL)");
  bytes.resize(kFirstVsplAt + 3);
  expect_error(bytes, StatusCode::kTruncated, "truncated chunk at byte 220");
  bytes.resize(kBaseAt);
  expect_error(bytes, StatusCode::kTruncated, "before the BASE chunk");
  expect_error({}, StatusCode::kTruncated, "empty stream");
}

TEST(PmFileTest, OneByteAtATimeMatchesOneShot) {
  const ProgressiveMesh pm = test::format_valid_pm(kTestVsplits);
  const std::vector<uint8_t> bytes = encode_pm(pm, kTestChecksum, kTestOptions);
  DecodeInfo info;
  auto one_shot = decode(bytes, &info);
  ASSERT_TRUE(one_shot.is_ok());

  PmStreamDecoder d;
  Collected c;
  for (uint8_t b : bytes) {
    ASSERT_TRUE(d.feed(&b, 1).is_ok());
    drain(d, c);  // events come out while bytes still arrive
  }
  ASSERT_TRUE(d.finish().is_ok());
  EXPECT_TRUE(d.complete());
  EXPECT_EQ(c.headers, 1);
  EXPECT_EQ(c.bases, 1);
  EXPECT_EQ(c.batches, 4);
  EXPECT_EQ(c.dones, 1);
  EXPECT_EQ(c.batch_firsts, (std::vector<uint32_t>{0, 4, 12, 28}));
  expect_same_pm(*one_shot, c.pm, kTestVsplits);
  ASSERT_EQ(d.chunks().size(), info.chunks.size());
  for (size_t i = 0; i < info.chunks.size(); ++i) {
    EXPECT_EQ(d.chunks()[i].offset, info.chunks[i].offset);
    EXPECT_EQ(d.chunks()[i].size, info.chunks[i].size);
  }
  EXPECT_EQ(d.bytes_consumed(), bytes.size());
}

TEST(PmFileTest, RandomSlicesMatchOneShot) {
  const ProgressiveMesh pm = test::format_valid_pm(kTestVsplits);
  const std::vector<uint8_t> bytes = encode_pm(pm, kTestChecksum, kTestOptions);
  std::mt19937 rng(42);
  for (int trial = 0; trial < 50; ++trial) {
    PmStreamDecoder d;
    Collected c;
    for (size_t at = 0; at < bytes.size();) {
      const size_t n = std::min<size_t>(rng() % 400, bytes.size() - at);  // 0-length too
      ASSERT_TRUE(d.feed(bytes.data() + at, n).is_ok());
      at += n;
      if (rng() % 2) drain(d, c);
    }
    ASSERT_TRUE(d.finish().is_ok());
    drain(d, c);
    expect_same_pm(pm, c.pm, kTestVsplits);
  }
}

TEST(PmFileTest, EventsArriveAsSoonAsTheirChunkIsComplete) {
  const std::vector<uint8_t> bytes = test_stream();
  const std::vector<RawChunk> chunks = walk_chunks(bytes);
  PmStreamDecoder d;
  Collected c;
  ASSERT_TRUE(d.feed(bytes.data(), chunks[0].end() - 1).is_ok());
  drain(d, c);
  EXPECT_EQ(c.headers, 0);
  ASSERT_TRUE(d.feed(bytes.data() + chunks[0].end() - 1, 1).is_ok());
  drain(d, c);
  EXPECT_EQ(c.headers, 1);
  ASSERT_TRUE(d.header().has_value());
  EXPECT_EQ(d.header()->vsplit_count, kTestVsplits);
  ASSERT_TRUE(
      d.feed(bytes.data() + chunks[0].end(), chunks[2].end() - 1 - chunks[0].end()).is_ok());
  drain(d, c);
  EXPECT_EQ(c.bases, 1);
  EXPECT_EQ(c.batches, 0);
  ASSERT_TRUE(d.feed(bytes.data() + chunks[2].end() - 1, 1).is_ok());
  drain(d, c);
  EXPECT_EQ(c.batches, 1);
  EXPECT_EQ(c.pm.vsplits.size(), 4u);
  EXPECT_FALSE(d.complete());
}

// chunk_bytes_in: slices that end exactly where the signature and each chunk end, whatever
// the slices the bytes arrive in (a caller stops between batches with it).
TEST(PmFileTest, ChunkBytesInEndsSlicesAtChunkBoundaries) {
  const std::vector<uint8_t> bytes = test_stream();
  const std::vector<RawChunk> chunks = walk_chunks(bytes);
  std::set<size_t> boundaries = {kPmSignature.size()};
  for (const RawChunk& c : chunks) boundaries.insert(c.end());
  std::mt19937 rng(7);
  for (int trial = 0; trial < 30; ++trial) {
    PmStreamDecoder d;
    Collected c;
    std::set<size_t> ends;
    for (size_t at = 0; at < bytes.size();) {
      // An arrival of 1-300 bytes, fed in the slices chunk_bytes_in gives.
      size_t left = std::min<size_t>(1 + rng() % 300, bytes.size() - at);
      while (left > 0) {
        const int before = c.headers + c.bases + c.batches + c.dones;
        const size_t piece = d.chunk_bytes_in(bytes.data() + at, left);
        ASSERT_GE(piece, 1u);
        ASSERT_LE(piece, left);
        ASSERT_TRUE(d.feed(bytes.data() + at, piece).is_ok());
        at += piece;
        left -= piece;
        drain(d, c);
        const int events = c.headers + c.bases + c.batches + c.dones - before;
        EXPECT_LE(events, 1) << "at byte " << at;
        if (events == 1) {
          EXPECT_TRUE(boundaries.count(at)) << "a chunk completed at byte " << at << ", not at its end";
          ends.insert(at);
        }
        // A slice never runs past the next boundary.
        EXPECT_LE(at, *boundaries.lower_bound(at));
      }
    }
    boundaries.erase(kPmSignature.size());  // no event of its own
    EXPECT_EQ(ends, boundaries);
    expect_same_pm(test::format_valid_pm(kTestVsplits), c.pm, kTestVsplits);
  }
}

TEST(PmFileTest, ErrorsAreStickyAndFeedAfterFinishIsRefused) {
  std::vector<uint8_t> bytes = test_stream();
  bytes[kFirstVsplAt + 20] ^= 1;
  PmStreamDecoder d;
  const Status s = d.feed(bytes.data(), bytes.size());
  ASSERT_FALSE(s.is_ok());
  // Chunks before the damage were delivered and stay valid.
  Collected c;
  drain(d, c);
  EXPECT_EQ(c.bases, 1);
  EXPECT_EQ(d.feed(bytes.data(), 1).message(), s.message());
  EXPECT_EQ(d.finish().message(), s.message());

  PmStreamDecoder e;
  const std::vector<uint8_t> good = test_stream();
  ASSERT_TRUE(e.feed(good.data(), good.size()).is_ok());
  ASSERT_TRUE(e.finish().is_ok());
  EXPECT_EQ(e.feed(good.data(), 1).code(), StatusCode::kInvalidArgument);
}

// --- Damage --------------------------------------------------------------------------------

TEST(PmFileTest, RandomBitFlipsAreAlwaysDetected) {
  const std::vector<uint8_t> bytes = test_stream();
  std::mt19937 rng(2024);
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<uint8_t> damaged = bytes;
    const size_t at = rng() % damaged.size();
    const int bit = int(rng() % 8);
    damaged[at] ^= uint8_t(1u << bit);
    auto r = decode(damaged);
    ASSERT_FALSE(r.is_ok()) << "flip of bit " << bit << " of byte " << at << " not detected";
    ASSERT_FALSE(r.status().message().empty());
    // Streaming sees the same damage.
    if (trial % 20 == 0) {
      PmStreamDecoder d;
      Status s = Status::ok();
      for (size_t i = 0; i < damaged.size() && s.is_ok(); i += 7) {
        s = d.feed(damaged.data() + i, std::min<size_t>(7, damaged.size() - i));
      }
      if (s.is_ok()) s = d.finish();
      EXPECT_FALSE(s.is_ok());
    }
  }
}

TEST(PmFileTest, CrcMismatchNamesTheChunk) {
  std::vector<uint8_t> bytes = test_stream();
  bytes[kBaseAt + 20] ^= 0x10;
  expect_error(bytes, StatusCode::kCorrupt, "BASE chunk at byte 100: CRC-32C mismatch");
}

TEST(PmFileTest, RejectsBadSignature) {
  std::vector<uint8_t> bytes = test_stream();
  bytes[3] = 'X';
  expect_error(bytes, StatusCode::kParseError, "not a .pm stream: signature byte 3");
  const std::string text = "ply\nformat ascii 1.0\n";
  expect_error(std::vector<uint8_t>(text.begin(), text.end()), StatusCode::kParseError,
               "not a .pm stream");
}

// --- Versions and unknown chunks -----------------------------------------------------------

TEST(PmFileTest, RefusesNewerMajorVersion) {
  std::vector<uint8_t> bytes = test_stream();
  bytes[kHeadAt + 8] = 2;      // major 2
  bytes[kHeadAt + 8 + 2] = 3;  // minor 3
  fix_crc(bytes, kHeadAt);
  const std::string ours = "(1." + std::to_string(kPmVersionMinor) + ")";
  expect_error(bytes, StatusCode::kUnsupported,
               "HEAD chunk at byte 8: format version 2.3 is newer than this decoder " + ours);

  // A 2.x HEAD may have another layout; the version is still read and reported.
  std::vector<uint8_t> v2(kPmSignature.begin(), kPmSignature.end());
  const std::vector<uint8_t> head = test::make_chunk(kChunkHead, {2, 0, 0, 0, 0xAA});
  v2.insert(v2.end(), head.begin(), head.end());
  expect_error(v2, StatusCode::kUnsupported, "format version 2.0 is newer than this decoder " + ours);

  bytes = test_stream();
  bytes[kHeadAt + 8] = 0;
  bytes[kHeadAt + 8 + 2] = 0;
  fix_crc(bytes, kHeadAt);
  expect_error(bytes, StatusCode::kUnsupported, "format version 0.0 is older");
}

TEST(PmFileTest, AcceptsNewerMinorVersionWithAppendedHeadFields) {
  const ProgressiveMesh pm = test::format_valid_pm(kTestVsplits);
  const std::vector<uint8_t> bytes = encode_pm(pm, kTestChecksum, kTestOptions);
  std::vector<uint8_t> payload(bytes.begin() + kHeadAt + 8, bytes.begin() + kHeadAt + 8 + 80);
  payload[2] = 7;  // minor 7
  payload.insert(payload.end(), {1, 2, 3, 4, 5, 6});
  std::vector<uint8_t> newer(bytes.begin(), bytes.begin() + kHeadAt);
  test::insert_at(newer, newer.size(), test::make_chunk(kChunkHead, payload));
  newer.insert(newer.end(), bytes.begin() + kBaseAt, bytes.end());
  DecodeInfo info;
  auto r = decode(newer, &info);
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(info.header.version_minor, 7);
  expect_same_pm(pm, *r, kTestVsplits);

  // The current minor must have exactly the documented length.
  payload[2] = uint8_t(kPmVersionMinor);
  std::vector<uint8_t> same(bytes.begin(), bytes.begin() + kHeadAt);
  test::insert_at(same, same.size(), test::make_chunk(kChunkHead, payload));
  same.insert(same.end(), bytes.begin() + kBaseAt, bytes.end());
  expect_error(same, StatusCode::kParseError, "payload is 86 bytes");
}

TEST(PmFileTest, RefusesUnknownCriticalFlags) {
  std::vector<uint8_t> bytes = test_stream();
  bytes[kHeadAt + 8 + 4] = 0x01;
  fix_crc(bytes, kHeadAt);
  expect_error(bytes, StatusCode::kUnsupported, "unknown critical flags 0x00000001");
  // Informational flags (bits 16-31) are ignored.
  bytes = test_stream();
  bytes[kHeadAt + 8 + 6] = 0x01;
  fix_crc(bytes, kHeadAt);
  EXPECT_TRUE(decode(bytes).is_ok());
}

TEST(PmFileTest, SkipsUnknownOptionalChunks) {
  const ProgressiveMesh pm = test::format_valid_pm(kTestVsplits);
  std::vector<uint8_t> bytes = encode_pm(pm, kTestChecksum, kTestOptions);
  const std::vector<RawChunk> chunks = walk_chunks(bytes);
  const auto meta = test::make_chunk(fourcc('m', 'e', 't', 'a'), {'{', '}', 0, 1, 2});
  const auto empty = test::make_chunk(fourcc('x', 'T', 'R', 'A'), {});
  // Insert from the back so earlier offsets stay valid: before DONE, between batches, after
  // HEAD.
  test::insert_at(bytes, chunks[6].offset, empty);
  test::insert_at(bytes, chunks[3].offset, meta);
  test::insert_at(bytes, chunks[1].offset, meta);
  DecodeInfo info;
  auto r = decode(bytes, &info);
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(info.skipped_chunks, 3u);
  EXPECT_TRUE(info.complete);
  expect_same_pm(pm, *r, kTestVsplits);
}

TEST(PmFileTest, RefusesUnknownCriticalChunk) {
  std::vector<uint8_t> bytes = test_stream();
  test::insert_at(bytes, kFirstVsplAt, test::make_chunk(fourcc('M', 'E', 'S', 'H'), {1, 2, 3}));
  expect_error(bytes, StatusCode::kUnsupported,
               "MESH chunk at byte 220: unknown critical chunk type");
}

TEST(PmFileTest, RefusesChunkTypesThatAreNotLetters) {
  std::vector<uint8_t> bytes = test_stream();
  test::insert_at(bytes, kFirstVsplAt, test::make_chunk(fourcc('m', 'e', '1', 'a'), {}));
  expect_error(bytes, StatusCode::kParseError, "chunk at byte 220 has an invalid type 'me\\x31a'");
}

// --- Order ---------------------------------------------------------------------------------

TEST(PmFileTest, EnforcesChunkOrder) {
  const std::vector<uint8_t> bytes = test_stream();
  const std::vector<RawChunk> c = walk_chunks(bytes);
  const auto slice = [&](size_t from, size_t to) {
    return std::vector<uint8_t>(bytes.begin() + std::ptrdiff_t(from),
                                bytes.begin() + std::ptrdiff_t(to));
  };
  std::vector<uint8_t> v;

  // An optional chunk before HEAD.
  v = bytes;
  test::insert_at(v, kHeadAt, test::make_chunk(fourcc('m', 'e', 't', 'a'), {}));
  expect_error(v, StatusCode::kParseError, "meta chunk at byte 8: the first chunk must be HEAD");

  // No BASE.
  v = slice(0, c[1].offset);
  test::insert_at(v, v.size(), slice(c[2].offset, bytes.size()));
  expect_error(v, StatusCode::kParseError,
               "VSPL chunk at byte 100: unexpected chunk, expected BASE");

  // HEAD twice.
  v = bytes;
  test::insert_at(v, c[1].offset, slice(c[0].offset, c[0].end()));
  expect_error(v, StatusCode::kParseError, "HEAD chunk at byte 100: unexpected chunk");

  // A batch repeated.
  v = bytes;
  test::insert_at(v, c[3].offset, slice(c[2].offset, c[2].end()));
  expect_error(v, StatusCode::kCorrupt, "batch starts at vsplit 0, expected 4");

  // A batch missing.
  v = slice(0, c[3].offset);
  test::insert_at(v, v.size(), slice(c[4].offset, bytes.size()));
  expect_error(v, StatusCode::kCorrupt, "batch starts at vsplit 12, expected 4");

  // DONE before the last batch.
  v = slice(0, c[5].offset);
  test::insert_at(v, v.size(), slice(c[6].offset, c[6].end()));
  expect_error(v, StatusCode::kCorrupt, "stream ends after 28 of 37 vsplits (3 of 4 batches)");

  // Anything after DONE.
  v = bytes;
  v.push_back(0);
  expect_error(v, StatusCode::kParseError,
               "unexpected data at byte " + std::to_string(bytes.size()) + " after the DONE chunk");
  v = bytes;
  test::insert_at(v, v.size(), test::make_chunk(fourcc('m', 'e', 't', 'a'), {}));
  expect_error(v, StatusCode::kParseError, "after the DONE chunk");
}

// --- Hostile counts and indices ------------------------------------------------------------

// Patches a u32 at `at` in the chunk starting at `chunk`, fixes its CRC, and expects the error.
void expect_patched_error(size_t chunk, std::vector<std::pair<size_t, uint32_t>> patches,
                          StatusCode code, const std::string& text) {
  std::vector<uint8_t> bytes = test_stream();
  for (auto [at, value] : patches) put_u32(bytes, at, value);
  fix_crc(bytes, chunk);
  SCOPED_TRACE(text);
  expect_error(bytes, code, text);
}
void expect_patched_error(size_t chunk, size_t at, uint32_t value, StatusCode code,
                          const std::string& text) {
  expect_patched_error(chunk, {{at, value}}, code, text);
}

TEST(PmFileTest, RejectsVsplitIndicesOutOfRange) {
  // Record 2 of the first batch is vsplit 2: 6 vertices exist before it.
  const size_t rec = kFirstVsplAt + kChunkPrefixSize + kVsplPrefixSize + 2 * kRawVsplitSize;
  const size_t c = kFirstVsplAt;
  const StatusCode kC = StatusCode::kCorrupt;
  expect_patched_error(c, rec + 0, 9999, kC,
                       "VSPL chunk at byte 220: vsplit 2 has vs 9999 >= vertex count 6");
  expect_patched_error(c, rec + 0, 6, kC, "vsplit 2 has vs 6 >= vertex count 6");
  expect_patched_error(c, rec + 4, 6, kC, "vsplit 2 has vl 6 >= vertex count 6");
  expect_patched_error(c, rec + 8, 0xFFFFFFFE, kC, "vsplit 2 has vr 4294967294 >= vertex count 6");
  expect_patched_error(c, rec + 12, 1024, kC, "vsplit 2 vs position coordinate 0 is 1024");
  expect_patched_error(c, rec + 28, uint32_t(-1), kC, "vsplit 2 vt position coordinate 1 is -1");
  expect_patched_error(c, rec + 36, 0x7FC00000u, kC, "vsplit 2 has a non-finite error");  // NaN
  expect_patched_error(c, rec + 40, 0x7F800000u, kC, "vsplit 2 has a non-finite error");  // inf

  // Repeated or missing wings need two fields changed.
  std::vector<uint8_t> bytes = test_stream();
  put_u32(bytes, rec + 4, kInvalidIndex);
  put_u32(bytes, rec + 8, kInvalidIndex);
  fix_crc(bytes, c);
  expect_error(bytes, kC, "vsplit 2 has neither vl nor vr");
  bytes = test_stream();
  put_u32(bytes, rec + 8, load_u32_le(&bytes[rec + 4]));
  fix_crc(bytes, c);
  expect_error(bytes, kC, "vsplit 2 repeats a vertex");
  bytes = test_stream();
  put_u32(bytes, rec + 4, load_u32_le(&bytes[rec]));
  fix_crc(bytes, c);
  expect_error(bytes, kC, "vsplit 2 repeats a vertex");
}

TEST(PmFileTest, RejectsInconsistentBatchFields) {
  const size_t c = kFirstVsplAt;
  const size_t p = kFirstVsplAt + kChunkPrefixSize;
  const StatusCode kC = StatusCode::kCorrupt;
  expect_patched_error(c, p + 0, 1, kC, "batch starts at vsplit 1, expected 0");
  expect_patched_error(c, {{p + 4, 5}, {p + 8, 9}}, kC,
                       "5 raw vsplits need 220 bytes of records, the payload has 176");
  expect_patched_error(c, p + 4, 0, kC, "batch of 0 vsplits");
  expect_patched_error(c, p + 8, 9, kC, "vertex count after the batch is 9, expected 8");
  expect_patched_error(c, p + 12, 1, kC, "face count after the batch is 1");
  expect_patched_error(c, p + 16, 0, kC, "errors after the batch differ");
  expect_patched_error(c, p + 24, 7, StatusCode::kUnsupported,
                       "vsplit encoding 7 is not supported by this decoder");
}

TEST(PmFileTest, RejectsBadBaseMesh) {
  const size_t c = kBaseAt;
  const size_t p = kBaseAt + kChunkPrefixSize;
  const size_t indices = p + kBasePrefixSize + 4 * kRawVertexSize;
  const StatusCode kC = StatusCode::kCorrupt;
  expect_patched_error(c, indices + 5 * 4, 4, kC,
                       "BASE chunk at byte 100: face 1 corner 2 has vertex 4 >= vertex count 4");
  expect_patched_error(c, indices, 0xFFFFFFFF, kC, "face 0 corner 0 has vertex 4294967295");
  expect_patched_error(c, p + kBasePrefixSize + 4, 1u << 10, kC,
                       "vertex 0 coordinate 1 is 1024, outside [0, 1023]");
  expect_patched_error(c, p + 4, 5, kC, "base mesh has 5 vertices and 4 faces, HEAD says 4 and 4");
  expect_patched_error(c, p + 0, 2, StatusCode::kUnsupported,
                       "base mesh encoding 2 is not supported by this decoder");
  // Encoding 1 (Draco) over raw arrays: refused before Draco sees them.
  expect_patched_error(c, p + 0, 1, kC, "not a Draco bitstream");
}

TEST(PmFileTest, RejectsInconsistentHeader) {
  const size_t c = kHeadAt;
  const size_t p = kHeadAt + kChunkPrefixSize;
  const StatusCode kC = StatusCode::kCorrupt;
  expect_patched_error(c, p + 8, 30, kC, "quantization bits 30 outside [8, 24]");
  expect_patched_error(c, p + 56, 40, kC, "full vertex count 40 != base vertices 4 + vsplits 37");
  expect_patched_error(c, p + 60, 3, kC, "full face count 3 outside");
  expect_patched_error(c, p + 64, 0, kC, "batch count 0 impossible for 37 vsplits");
  expect_patched_error(c, p + 64, 3, kC, "more batches than the 3 HEAD announces");
  expect_patched_error(c, p + 64, 5, kC, "HEAD announces 5 batches");
  expect_patched_error(c, p + 44, 0, kC, "base mesh has no vertices");
  // The grid step (f64 at 36): zero, then NaN in its high word.
  expect_patched_error(c, {{p + 36, 0}, {p + 40, 0}}, kC, "grid step 0");
  expect_patched_error(c, p + 40, 0x7FF80000u, kC, "grid step");
  expect_patched_error(c, p + 16, 0x7FF00000u, kC, "origin is not finite");
}

// A HEAD and a BASE whose counts agree with each other but not with the bytes that follow.
std::vector<uint8_t> hostile_base_stream(uint32_t vertices, uint32_t faces) {
  std::vector<uint8_t> good = encode_pm(test::format_valid_pm(0), 0, kTestOptions);
  std::vector<uint8_t> head(good.begin() + kHeadAt + 8, good.begin() + kHeadAt + 8 + 80);
  put_u32(head, 44, vertices);  // base vertices
  put_u32(head, 48, faces);     // base faces
  put_u32(head, 56, vertices);  // full vertices (no vsplits)
  put_u32(head, 60, faces);     // full faces
  std::vector<uint8_t> base(12 + 48, 0);
  put_u32(base, 4, vertices);
  put_u32(base, 8, faces);
  std::vector<uint8_t> out(kPmSignature.begin(), kPmSignature.end());
  test::insert_at(out, out.size(), test::make_chunk(kChunkHead, head));
  test::insert_at(out, out.size(), test::make_chunk(kChunkBase, base));
  return out;
}

TEST(PmFileTest, RefusesHugeBaseCountsWithoutAllocating) {
  for (auto [v, f] : {std::pair<uint32_t, uint32_t>{0x20000000u, 0},
                      {4, 0xFFFFFFFFu},
                      {0xFFFFFFFFu, 0xFFFFFFFFu}}) {
    const std::vector<uint8_t> bytes = hostile_base_stream(v, f);
    test::reset_largest_allocation();
    auto r = decode(bytes);
    const size_t largest = test::largest_allocation();
    ASSERT_FALSE(r.is_ok());
    EXPECT_EQ(r.status().code(), StatusCode::kCorrupt) << r.status().message();
    EXPECT_NE(r.status().message().find("bytes of arrays, the payload has 48"), std::string::npos)
        << r.status().message();
    EXPECT_LT(largest, 64u << 10) << r.status().message();
  }
}

TEST(PmFileTest, RefusesHugeVsplitCountWithoutAllocating) {
  // A HEAD that announces 2^31 vsplits (consistent counts) and a batch claiming all of them.
  std::vector<uint8_t> bytes = test_stream();
  const size_t h = kHeadAt + kChunkPrefixSize;
  const uint32_t n = 0x80000000u;
  put_u32(bytes, h + 52, n);
  put_u32(bytes, h + 56, 4 + n);
  put_u32(bytes, h + 60, 4 + n);
  fix_crc(bytes, kHeadAt);
  const size_t p = kFirstVsplAt + kChunkPrefixSize;
  put_u32(bytes, p + 4, n);
  put_u32(bytes, p + 8, 4 + n);
  fix_crc(bytes, kFirstVsplAt);
  test::reset_largest_allocation();
  auto r = decode(bytes);
  const size_t largest = test::largest_allocation();
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("2147483648 raw vsplits need"), std::string::npos)
      << r.status().message();
  EXPECT_LT(largest, 64u << 10);
}

TEST(PmFileTest, RefusesHugeChunkLengthBeforeBuffering) {
  const std::vector<uint8_t> good = test_stream();
  std::vector<uint8_t> bytes(good.begin(), good.begin() + kBaseAt + 8);
  put_u32(bytes, kBaseAt + 4, 0xFFFFFFF0u);
  test::reset_largest_allocation();
  PmStreamDecoder d;
  Status s = Status::ok();
  for (size_t i = 0; i < bytes.size() && s.is_ok(); ++i) s = d.feed(&bytes[i], 1);
  const size_t largest = test::largest_allocation();
  ASSERT_FALSE(s.is_ok());
  EXPECT_NE(s.message().find("BASE chunk at byte 100: payload length 4294967280 exceeds the "
                             "limit of 67108864 bytes"),
            std::string::npos)
      << s.message();
  EXPECT_EQ(d.bytes_consumed(), bytes.size());  // refused on the last byte of the prefix
  EXPECT_LT(largest, 64u << 10);

  // The limit is an option: a 108-byte BASE is too big under a limit of 100.
  DecodeOptions small;
  small.max_chunk_payload = 100;
  auto r = decode(good, nullptr, small);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("payload length 108 exceeds the limit of 100"),
            std::string::npos);
}

// --- Validation, files, and applying the splits ---------------------------------------------

TEST(PmFileTest, ValidatePmMatchesTheDecoderChecks) {
  ProgressiveMesh pm = test::format_valid_pm(10);
  EXPECT_TRUE(validate_pm(pm).is_ok());
  pm.vsplits[3].vs = 7;  // 7 vertices exist before vsplit 3
  const Status s = validate_pm(pm);
  ASSERT_FALSE(s.is_ok());
  EXPECT_EQ(s.message(), "vsplit 3 has vs 7 >= vertex count 7");
  pm = test::format_valid_pm(0);
  pm.base.indices[0] = 4;
  EXPECT_FALSE(validate_pm(pm).is_ok());
  pm = test::format_valid_pm(0);
  pm.quantizer.bits = 4;
  EXPECT_FALSE(validate_pm(pm).is_ok());
}

TEST(PmFileTest, FileHelpersRoundTrip) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("pm_file_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "tetra.pm").string();
  const std::vector<uint8_t> bytes = test_stream();
  ASSERT_TRUE(write_pm_file(path, bytes).is_ok());
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  auto read = read_file(path);
  ASSERT_TRUE(read.is_ok()) << read.status().message();
  EXPECT_EQ(*read, bytes);
  auto too_big = read_file(path, bytes.size() - 1);
  ASSERT_FALSE(too_big.is_ok());
  EXPECT_NE(too_big.status().message().find("more than the limit"), std::string::npos);
  auto missing = read_file((dir / "missing.pm").string());
  ASSERT_FALSE(missing.is_ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kIoError);
  EXPECT_NE(missing.status().message().find("missing.pm"), std::string::npos);
  EXPECT_FALSE(write_pm_file((dir / "no" / "such" / "dir.pm").string(), bytes).is_ok());
  std::filesystem::remove_all(dir);
}

// Needs LodMesh (being written); skipped while it is a placeholder.
TEST(PmFileTest, DecodedSplitsRebuildTheFinestLodChecksum) {
  const ProgressiveMesh pm = test::tetrahedron_pm();
  auto checksum = finest_lod_checksum(pm);
  if (!checksum.is_ok() && checksum.status().code() == StatusCode::kInternal) {
    GTEST_SKIP() << "LodMesh not implemented yet: " << checksum.status().message();
  }
  ASSERT_TRUE(checksum.is_ok()) << checksum.status().message();
  const std::vector<uint8_t> bytes = encode_pm(pm, *checksum);
  DecodeInfo info;
  auto decoded = decode(bytes, &info);
  ASSERT_TRUE(decoded.is_ok()) << decoded.status().message();
  LodMesh lod;
  ASSERT_TRUE(lod.reset(decoded->base).is_ok());
  for (const VertexSplit& s : decoded->vsplits) ASSERT_TRUE(lod.refine(s).is_ok());
  EXPECT_EQ(lod.vertex_count(), 5u);
  EXPECT_EQ(lod.face_count(), 6u);
  EXPECT_EQ(mesh_checksum(lod.to_mesh()), info.header.finest_checksum);
}

}  // namespace
}  // namespace pm
