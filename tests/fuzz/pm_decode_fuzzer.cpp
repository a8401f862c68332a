// libFuzzer target for the .pm decoders (proto/pm_file.h) and for LodMesh, which validates the
// topology of the decoded splits when it applies them.
//
// Input: byte 0 is a control byte, the rest is the .pm stream.
//   bits 0-1: how the stream is fed (FeedMode); bit 2: a small chunk cap (early refusals);
//   bit 3: rewrite every chunk's CRC first, so that mutated payloads get past the CRC check and
//          reach the semantic checks (the CRC check itself is fuzzed when the bit is clear);
//   bits 4-7: the older format a complete stream is rewritten to (value % kPmVersionMinor).
// Any Status error is fine. Findings are crashes, sanitizer reports, leaks, timeouts, and
// broken cross-checks (abort with a message):
//   - feeding in slices gives the same outcome as decode_pm in one shot;
//   - LodMesh::validate() holds after every successful step (small meshes only);
//   - coarsening k splits and refining them again gives back the same mesh;
//   - a PM that decode_pm accepts passes validate_pm, and encode_pm/decode_pm round-trips it;
//   - a complete stream that decode_pm accepts can be rewritten for an older format (what the
//     server does for an older client, transcode_pm), and decodes to the same PM and header.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <variant>
#include <vector>

#include "common/checksum.h"
#include "fuzz/fuzz_slices.h"
#include "common/crc32c.h"
#include "common/lod_mesh.h"
#include "common/pm.h"
#include "proto/pm_file.h"
#include "proto/pm_format.h"
#include "proto/pm_transcode.h"

namespace pm {
namespace {

// Bounds on the work of one input, so a run stays fast and never trips -rss_limit_mb.
constexpr size_t kMaxInputSize = 1 << 20;
constexpr uint32_t kMaxChunkPayload = 4u << 20;
constexpr uint32_t kSmallChunkPayload = 256;  // exercises the early "chunk too long" refusal
constexpr uint32_t kMaxValidateFaces = 2000;  // validate() is O(mesh): only on small meshes
constexpr uint32_t kCoarsenSteps = 8;

[[noreturn]] void fail(const char* what, const Status& status = Status::ok()) {
  std::fprintf(stderr, "pm_decode_fuzzer: %s %s\n", what, status.message().c_str());
  std::abort();
}

using fuzz::FeedMode;

Status feed_all(PmStreamDecoder& decoder, const uint8_t* data, size_t size, FeedMode mode,
                uint32_t seed) {
  fuzz::XorShift rng{seed | 1};
  size_t pos = 0;
  while (pos < size) {
    const size_t n = fuzz::next_slice(mode, rng, size - pos);
    // feed() must accept an empty slice anywhere.
    if (rng.next() % 8 == 0) PM_RETURN_IF_ERROR(decoder.feed(data + pos, 0));
    PM_RETURN_IF_ERROR(decoder.feed(data + pos, n));
    pos += n;
  }
  return decoder.finish();
}

// Applies decoded events to a LodMesh, stopping at the first refused base or split (the
// stream is then corrupt, which is fine), and checks the mesh invariants along the way.
class Applier {
 public:
  void on_base(const QuantizedMesh& base) {
    ok_ = lod_.reset(base).is_ok();
    if (ok_) check_valid("validate after reset");
  }

  void on_batch(const VsplitBatch& batch) {
    if (!ok_) return;
    for (const VertexSplit& s : batch.vsplits) {
      if (!lod_.refine(s).is_ok()) {
        // A refused split must leave the mesh unchanged and valid.
        check_valid("validate after a refused refine");
        ok_ = false;
        return;
      }
      applied_.push_back(s);
    }
    check_valid("validate after a batch");
  }

  // Coarsens up to kCoarsenSteps splits and refines them again: the mesh must come back.
  void round_trip_tail() {
    if (!ok_ || applied_.empty()) return;
    const QuantizedMesh before = lod_.to_mesh();
    const size_t k = std::min<size_t>(kCoarsenSteps, applied_.size());
    for (size_t i = 0; i < k; ++i) {
      const Status s = lod_.coarsen(applied_[applied_.size() - 1 - i]);
      if (!s.is_ok()) fail("coarsen of an applied split failed:", s);
    }
    check_valid("validate after coarsen");
    for (size_t i = applied_.size() - k; i < applied_.size(); ++i) {
      const Status s = lod_.refine(applied_[i]);
      if (!s.is_ok()) fail("refine after coarsen failed:", s);
    }
    check_valid("validate after re-refine");
    if (lod_.positions() != before.positions || lod_.indices() != before.indices) {
      fail("coarsen + refine did not give back the same mesh");
    }
  }

  bool ok() const { return ok_; }
  size_t applied() const { return applied_.size(); }
  const LodMesh& lod() const { return lod_; }

 private:
  void check_valid(const char* what) const {
    if (lod_.face_count() > kMaxValidateFaces) return;
    const Status s = lod_.validate();
    if (!s.is_ok()) fail(what, s);
  }

  LodMesh lod_;
  bool ok_ = false;
  std::vector<VertexSplit> applied_;
};

bool same_split(const VertexSplit& a, const VertexSplit& b) {
  return a.vs == b.vs && a.vl == b.vl && a.vr == b.vr && a.vs_position == b.vs_position &&
         a.vt_position == b.vt_position && std::memcmp(&a.error, &b.error, 4) == 0 &&
         std::memcmp(&a.error_model, &b.error_model, 4) == 0;
}

bool same_pm(const ProgressiveMesh& a, const ProgressiveMesh& b) {
  if (a.base.positions != b.base.positions || a.base.indices != b.base.indices) return false;
  if (a.vsplits.size() != b.vsplits.size()) return false;
  for (size_t i = 0; i < a.vsplits.size(); ++i) {
    if (!same_split(a.vsplits[i], b.vsplits[i])) return false;
  }
  return a.quantizer.bits == b.quantizer.bits && a.quantizer.origin == b.quantizer.origin &&
         a.quantizer.step == b.quantizer.step;
}

// decode_pm's result must be a valid PM that encodes and decodes back to itself.
void check_round_trip(const ProgressiveMesh& pm, const DecodeOptions& options) {
  const Status valid = validate_pm(pm);
  if (!valid.is_ok()) fail("decode_pm accepted a PM that validate_pm refuses:", valid);
  // Small batches so the re-encoded stream has several VSPL chunks.
  const std::vector<uint8_t> bytes = encode_pm(pm, 0, EncodeOptions{3, 2, 50});
  DecodeOptions big = options;
  big.max_chunk_payload = kMaxChunkPayload;
  DecodeInfo info;
  Result<ProgressiveMesh> again = decode_pm(bytes.data(), bytes.size(), &info, big);
  if (!again.is_ok()) fail("re-encoded PM does not decode:", again.status());
  if (!info.complete || !same_pm(pm, *again)) fail("re-encoded PM decodes differently");
  // The default encoding codes the splits that apply to the mesh; raw records of the same PM
  // must decode to the same thing.
  EncodeOptions raw{3, 2, 50};
  raw.vsplit_encoding = VsplitEncoding::kRaw;
  const std::vector<uint8_t> raw_bytes = encode_pm(pm, 0, raw);
  Result<ProgressiveMesh> from_raw = decode_pm(raw_bytes.data(), raw_bytes.size(), nullptr, big);
  if (!from_raw.is_ok()) fail("raw re-encoded PM does not decode:", from_raw.status());
  if (!same_pm(*again, *from_raw)) fail("coded and raw encodings of one PM decode differently");
}

// A complete stream that decodes must rewrite for any older format into the same PM.
void check_transcode(const uint8_t* data, size_t size, const ProgressiveMesh& pm,
                     const DecodeInfo& info, uint16_t minor) {
  Result<std::vector<uint8_t>> older = transcode_pm(data, size, minor);
  if (!older.is_ok()) fail("a complete valid stream could not be rewritten:", older.status());
  DecodeOptions big;
  big.max_chunk_payload = kMaxChunkPayload;
  DecodeInfo again_info;
  Result<ProgressiveMesh> again = decode_pm(older->data(), older->size(), &again_info, big);
  if (!again.is_ok()) fail("a rewritten stream does not decode:", again.status());
  if (!again_info.complete || !same_pm(pm, *again) ||
      again_info.header.version_minor != minor ||
      again_info.header.finest_checksum != info.header.finest_checksum ||
      again_info.header.batch_count != info.header.batch_count) {
    fail("a rewritten stream decodes differently");
  }
}

// Walks the chunks by their length fields and stores the right CRC into each complete one.
void fix_crcs(std::vector<uint8_t>& s) {
  size_t pos = kPmSignature.size();
  while (pos + kChunkPrefixSize <= s.size()) {
    uint32_t length;
    std::memcpy(&length, &s[pos + 4], 4);  // little-endian hosts only, like the fuzzer runs
    if (length > s.size() - pos - kChunkPrefixSize ||
        s.size() - pos - kChunkPrefixSize - length < 4) {
      return;
    }
    const uint32_t crc = crc32c(&s[pos], kChunkPrefixSize + length);
    std::memcpy(&s[pos + kChunkPrefixSize + length], &crc, 4);
    pos += kChunkOverhead + length;
  }
}

void run(const uint8_t* data, size_t size, uint8_t control) {
  const FeedMode mode = FeedMode(control & 3);
  DecodeOptions options;
  options.max_chunk_payload = (control & 4) ? kSmallChunkPayload : kMaxChunkPayload;

  // (a) The incremental decoder, in the slice pattern of the control byte.
  PmStreamDecoder decoder(options);
  const Status streamed =
      feed_all(decoder, data, size, mode, uint32_t(size) * 2654435761u ^ control);
  Applier applier;
  size_t vsplits = 0;
  while (std::optional<PmEvent> event = decoder.next_event()) {
    if (const auto* base = std::get_if<QuantizedMesh>(&*event)) {
      applier.on_base(*base);
    } else if (const auto* batch = std::get_if<VsplitBatch>(&*event)) {
      vsplits += batch->vsplits.size();
      applier.on_batch(*batch);
    }
  }
  if (vsplits != decoder.vsplits_received()) fail("vsplits_received disagrees with the events");
  applier.round_trip_tail();

  // (b) decode_pm in one shot must agree with the slices.
  DecodeInfo info;
  Result<ProgressiveMesh> pm = decode_pm(data, size, &info, options);
  if (pm.is_ok() != streamed.is_ok()) {
    fail(pm.is_ok() ? "decode_pm ok but the sliced feed failed:"
                    : "sliced feed ok but decode_pm failed:",
         pm.is_ok() ? streamed : pm.status());
  }
  if (!pm.is_ok()) {
    if (pm.status().code() != streamed.code()) fail("error codes differ:", pm.status());
    return;
  }
  if (info.complete != decoder.complete() || pm->vsplits.size() != vsplits) {
    fail("decode_pm and the sliced feed decoded different streams");
  }
  check_round_trip(*pm, options);
  if (info.complete) check_transcode(data, size, *pm, info, uint16_t((control >> 4) % kPmVersionMinor));

  // Every split applied: the reconstruction checksum must agree with finest_lod_checksum.
  if (applier.ok() && applier.applied() == pm->vsplits.size()) {
    Result<uint32_t> checksum = finest_lod_checksum(*pm);
    if (!checksum.is_ok())
      fail("finest_lod_checksum failed where LodMesh succeeded:", checksum.status());
    if (*checksum != mesh_checksum(applier.lod().to_mesh())) fail("finest checksums differ");
  }
}

}  // namespace
}  // namespace pm

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // Too large inputs are rejected, so libFuzzer does not add them to the corpus.
  if (size < 1 || size > pm::kMaxInputSize) return -1;
  // Own copy of exactly the stream bytes, so ASan catches any read past the end.
  std::vector<uint8_t> stream(data + 1, data + size);
  if (data[0] & 8) pm::fix_crcs(stream);
  pm::run(stream.data(), stream.size(), data[0]);
  return 0;
}
