// The .pm encoder (proto/PROTOCOL.md). Kept apart from the decoders so clients do not link it.
#include <algorithm>
#include <bit>
#include <cassert>
#include <cmath>
#include <string>
#include <utility>

#include "common/checksum.h"
#include "common/pm_renumber.h"
#include "proto/byte_writer.h"
#include "proto/draco_base.h"
#include "proto/pm_file.h"
#include "proto/pm_format.h"
#include "proto/placement_snap.h"
#include "proto/split_rounds.h"
#include "proto/vsplit_encoder.h"

namespace pm {
namespace {

void write_head(ByteWriter& w, const PmHeader& h) {
  const size_t start = begin_chunk(w, kChunkHead);
  w.write_u16(h.version_major);
  w.write_u16(h.version_minor);
  w.write_u32(h.flags);
  w.write_u8(uint8_t(h.quantizer.bits));
  w.write_zeros(3);
  for (int a = 0; a < 3; ++a) w.write_f64(h.quantizer.origin[a]);
  w.write_f64(h.quantizer.step);
  w.write_u32(h.base_vertices);
  w.write_u32(h.base_faces);
  w.write_u32(h.vsplit_count);
  w.write_u32(h.full_vertices);
  w.write_u32(h.full_faces);
  w.write_u32(h.batch_count);
  w.write_u32(h.finest_checksum);
  w.write_f32(h.base_error);
  w.write_f32(h.base_error_model);
  assert(w.size() - start == kChunkPrefixSize + kHeadPayloadSize);
  end_chunk(w, start);
}

void write_base_raw(ByteWriter& w, const QuantizedMesh& base) {
  const size_t start = begin_chunk(w, kChunkBase);
  w.reserve_more(kBasePrefixSize + base.positions.size() * 4 + base.indices.size() * 4 +
                 kChunkCrcSize);
  w.write_u8(kBaseEncodingRaw);
  w.write_zeros(3);
  w.write_u32(base.vertex_count());
  w.write_u32(base.face_count());
  for (int32_t p : base.positions) w.write_i32(p);
  for (uint32_t i : base.indices) w.write_u32(i);
  end_chunk(w, start);
}

// `draco` is a bitstream that decodes to exactly `base` (the caller checked).
void write_base_draco(ByteWriter& w, const QuantizedMesh& base, const std::vector<uint8_t>& draco) {
  const size_t start = begin_chunk(w, kChunkBase);
  w.reserve_more(kBasePrefixSize + draco.size() + kChunkCrcSize);
  w.write_u8(kBaseEncodingDraco);
  w.write_zeros(3);
  w.write_u32(base.vertex_count());
  w.write_u32(base.face_count());
  w.write_bytes(draco.data(), draco.size());
  end_chunk(w, start);
}

// Writes vsplits [first, first + count) as one VSPL chunk: with `coded` records if not null
// (the coded payload after the prefix), else raw.
void write_batch(ByteWriter& w, const ProgressiveMesh& pm, uint32_t first, uint32_t count,
                 uint32_t faces_after, const std::vector<uint8_t>* coded,
                 uint8_t coded_encoding) {
  assert(count > 0);
  const VertexSplit& last = pm.vsplits[first + count - 1];
  const size_t start = begin_chunk(w, kChunkVspl);
  w.reserve_more(kVsplPrefixSize + (coded ? coded->size() : size_t(count) * kRawVsplitSize) +
                 kChunkCrcSize);
  w.write_u32(first);
  w.write_u32(count);
  w.write_u32(pm.base_vertices() + first + count);
  w.write_u32(faces_after);
  w.write_f32(last.error);
  w.write_f32(last.error_model);
  w.write_u8(coded ? coded_encoding : kVsplitEncodingRaw);
  w.write_zeros(3);
  if (coded != nullptr) {
    w.write_bytes(coded->data(), coded->size());
    end_chunk(w, start);
    return;
  }
  for (uint32_t i = first; i < first + count; ++i) {
    const VertexSplit& s = pm.vsplits[i];
    w.write_u32(s.vs);
    w.write_u32(s.vl);
    w.write_u32(s.vr);
    for (int32_t p : s.vs_position) w.write_i32(p);
    for (int32_t p : s.vt_position) w.write_i32(p);
    w.write_f32(s.error);
    w.write_f32(s.error_model);
  }
  end_chunk(w, start);
}

// Draco-encodes base and decodes the result, as a client will.
Status draco_round_trip(const ProgressiveMesh& pm, const EncodeOptions& options,
                        std::vector<uint8_t>* bytes, QuantizedMesh* decoded) {
  const int bits = pm.quantizer.bits;
  PM_ASSIGN_OR_RETURN(*bytes, encode_base_draco(pm.base, bits, options.draco_compression_level));
  PM_ASSIGN_OR_RETURN(*decoded, decode_base_draco(bytes->data(), bytes->size(), bits,
                                                  pm.base_vertices(), pm.base_faces()));
  return Status::ok();
}

// encode_pm with the BASE chunk given: Draco bytes that decode to pm.base, or empty for raw.
// With `own_checksum`, finest_checksum is ignored: the header gets the finest LOD's checksum
// taken from the coded encoder's mesh once every split went through it (the same LodMesh
// refinements from the same base as finest_lod_checksum's, so the same mesh), or else from
// finest_lod_checksum; *own_checksum is that result (the bytes are only valid if it is ok).
// `measure`: the report's ideal field sizes (a log2 per coded symbol).
std::vector<uint8_t> write_stream(const ProgressiveMesh& pm, uint32_t finest_checksum,
                                  const EncodeOptions& options, const std::vector<uint8_t>& draco,
                                  EncodeReport* report, bool measure,
                                  Result<uint32_t>* own_checksum = nullptr) {
  assert(validate_pm(pm).is_ok());
#ifndef NDEBUG
  if (!draco.empty()) {
    auto decoded = decode_base_draco(draco.data(), draco.size(), pm.quantizer.bits,
                                     pm.base_vertices(), pm.base_faces());
    assert(decoded.is_ok() && decoded->positions == pm.base.positions &&
           decoded->indices == pm.base.indices);
  }
#endif
  assert(options.format_minor <= kPmVersionMinor);
  const std::vector<uint32_t> batches =
      options.batch_sizes.empty()
          ? plan_batches(pm.base_vertices(), uint32_t(pm.vsplits.size()), options)
          : options.batch_sizes;
  PmHeader header = make_header(pm, finest_checksum, uint32_t(batches.size()));
  header.version_minor = options.format_minor;

  const size_t base_bytes =
      draco.empty() ? pm.base.positions.size() * 4 + pm.base.indices.size() * 4 : draco.size();
  std::vector<uint8_t> out;
  out.reserve(kPmSignature.size() + 4 * kChunkOverhead + kHeadPayloadSize + kBasePrefixSize +
              base_bytes + batches.size() * (kChunkOverhead + kVsplPrefixSize) +
              pm.vsplits.size() * kRawVsplitSize);
  out.assign(kPmSignature.begin(), kPmSignature.end());
  ByteWriter w(&out);
  write_head(w, header);
  const size_t base_start = w.size();
  if (draco.empty()) {
    write_base_raw(w, pm.base);
  } else {
    write_base_draco(w, pm.base, draco);
  }
  if (report != nullptr) {
    report->base_encoding = draco.empty() ? BaseEncoding::kRaw : BaseEncoding::kDraco;
    report->coded_batches = 0;
    report->base_chunk_bytes = w.size() - base_start;
  }

  // Coded batches track the mesh; a PM whose splits do not apply is written raw from there on.
  VsplitEncoder coder;
  const uint8_t coded_encoding = vsplit_encoding_for_minor(options.format_minor);
  bool coding = options.vsplit_encoding == VsplitEncoding::kCoded &&
                coded_encoding != kVsplitEncodingRaw &&
                coder.reset(pm.base, pm.quantizer.bits).is_ok();
  coder.set_encoding(coded_encoding);
  if (coding) {
    uint64_t full_faces = pm.base_faces();
    for (const VertexSplit& s : pm.vsplits) full_faces += s.face_count();
    if (full_faces <= UINT32_MAX) coder.reserve(pm.full_vertices(), uint32_t(full_faces));
  }
  coder.measure_field_bits(report != nullptr && measure);
  std::vector<uint8_t> coded;
  uint32_t first = 0;
  uint32_t faces = pm.base_faces();
  float error = pm.base_error, error_model = pm.base_error_model;
  const size_t vsplit_start = w.size();
  for (uint32_t count : batches) {
    for (uint32_t i = first; i < first + count; ++i) faces += pm.vsplits[i].face_count();
    coded.clear();
    if (coding) coding = coder.encode_batch(pm.vsplits, first, count, error, error_model, &coded).is_ok();
    // Raw when coding is off or failed, or when it would not be smaller.
    const bool use_coded = coding && !coded.empty();
    write_batch(w, pm, first, count, faces, use_coded ? &coded : nullptr, coder.batch_encoding());
    if (report != nullptr) report->coded_batches += use_coded;
    error = pm.vsplits[first + count - 1].error;
    error_model = pm.vsplits[first + count - 1].error_model;
    first += count;
  }
  if (report != nullptr) {
    report->vsplit_chunk_bytes = w.size() - vsplit_start;
    report->vs_bits = coder.field_bits().vs;
    report->wing_bits = coder.field_bits().wings;
    report->position_bits = coder.field_bits().positions;
    report->error_bits = coder.field_bits().errors;
  }

  // DONE has an empty payload in 1.0.
  end_chunk(w, begin_chunk(w, kChunkDone));
  if (report != nullptr) report->total_bytes = out.size();
  if (own_checksum != nullptr) {
    *own_checksum = coding ? Result<uint32_t>(mesh_checksum(coder.mesh().to_mesh()))
                           : finest_lod_checksum(pm);
    if (own_checksum->is_ok()) {
      // HEAD has a fixed size: write it again with the checksum, over the first one.
      header.finest_checksum = **own_checksum;
      std::vector<uint8_t> head;
      ByteWriter hw(&head);
      write_head(hw, header);
      std::copy(head.begin(), head.end(), out.begin() + kPmSignature.size());
    }
  }
  return out;
}

}  // namespace

Status check_encode_options(const EncodeOptions& options, uint32_t vsplit_count) {
  if (options.format_minor > kPmVersionMinor) {
    return Status::invalid_argument("format " + version_string(kPmVersionMajor, options.format_minor) +
                                    " is newer than this encoder (" +
                                    version_string(kPmVersionMajor, kPmVersionMinor) + ")");
  }
  if (options.batch_sizes.empty()) return Status::ok();
  uint64_t sum = 0;
  for (uint32_t n : options.batch_sizes) {
    if (n == 0) return Status::invalid_argument("a batch of the plan has no split");
    sum += n;
  }
  if (sum != vsplit_count) {
    return Status::invalid_argument("the batch plan has " + std::to_string(sum) + " splits, the PM " +
                                    std::to_string(vsplit_count));
  }
  return Status::ok();
}

void round_errors_for_coding(ProgressiveMesh& pm) {
  // Truncating the bit pattern keeps the order of non-negative floats, so the errors stay
  // non-increasing along the sequence.
  auto round = [](float& x) { x = std::bit_cast<float>(std::bit_cast<uint32_t>(x) & kCodedErrorMask); };
  for (VertexSplit& s : pm.vsplits) {
    round(s.error);
    round(s.error_model);
  }
}

std::vector<uint32_t> plan_batches(uint32_t base_vertices, uint32_t vsplit_count,
                                   const EncodeOptions& options) {
  assert(options.first_batch >= 1 && options.max_batch >= 1 && options.growth >= 1 &&
         std::isfinite(options.growth));
  const uint64_t smallest = std::min(options.first_batch, options.max_batch);
  std::vector<uint32_t> sizes;
  uint64_t vertices = base_vertices;
  for (uint32_t done = 0; done < vsplit_count;) {
    const double step = (options.growth - 1.0) * double(vertices);
    uint64_t n = step >= double(options.max_batch) ? options.max_batch
                                                    : std::max(smallest, uint64_t(step));
    n = std::min<uint64_t>(n, vsplit_count - done);
    sizes.push_back(uint32_t(n));
    done += uint32_t(n);
    vertices += n;
  }
  return sizes;
}

Result<EncodedBase> prepare_for_encoding(ProgressiveMesh& pm, const EncodeOptions& options) {
  EncodedBase out;
  // Before the base is encoded: snapping moves coarse positions, base ones included.
  if (options.vsplit_encoding == VsplitEncoding::kCoded && options.snap_placements) {
    snap_placements(pm);
  }
  // Coded records: errors to 8 significant bits, and each round of independent splits in vs
  // order (a PM whose splits do not apply is left in its order; it is written raw anyway).
  const auto prepare_vsplits = [&] {
    if (options.vsplit_encoding != VsplitEncoding::kCoded) return;
    round_errors_for_coding(pm);
    (void)order_rounds_by_vs(pm);
  };
  if (options.base_encoding == BaseEncoding::kRaw) {
    prepare_vsplits();
    return out;
  }
  if (options.base_encoding != BaseEncoding::kDraco) {
    return Status::invalid_argument("unknown base encoding " +
                                    std::to_string(int(options.base_encoding)));
  }
  QuantizedMesh decoded;
  PM_RETURN_IF_ERROR(draco_round_trip(pm, options, &out.bytes, &decoded)
                         .with_context("Draco base mesh round trip"));
  // Draco's decoded order becomes the PM's, so the bitstream needs no mapping table.
  const Status renumbered = renumber_base_to_match(pm, decoded);
  if (!renumbered.is_ok()) {
    return Status::internal("the Draco-decoded base does not match the PM's base: " +
                            renumbered.message());
  }
  out.encoding = BaseEncoding::kDraco;
  prepare_vsplits();
  return out;
}

std::vector<uint8_t> encode_pm(const ProgressiveMesh& pm, uint32_t finest_checksum,
                               const EncodeOptions& options, EncodeReport* report) {
  return write_stream(pm, finest_checksum, options, {}, report, true);
}

std::vector<uint8_t> encode_pm(const ProgressiveMesh& pm, uint32_t finest_checksum,
                               const EncodeOptions& options, const EncodedBase& base,
                               EncodeReport* report) {
  assert(base.encoding == BaseEncoding::kRaw || !base.bytes.empty());
  return write_stream(pm, finest_checksum, options,
                      base.encoding == BaseEncoding::kDraco ? base.bytes : std::vector<uint8_t>{},
                      report, true);
}

Result<std::vector<uint8_t>> encode_pm_with_checksum(const ProgressiveMesh& pm,
                                                     const EncodeOptions& options,
                                                     const EncodedBase& base,
                                                     uint32_t* finest_checksum,
                                                     EncodeReport* report) {
  assert(base.encoding == BaseEncoding::kRaw || !base.bytes.empty());
  Result<uint32_t> checksum = Status::internal("not computed");
  std::vector<uint8_t> bytes = write_stream(
      pm, 0, options,
      base.encoding == BaseEncoding::kDraco ? base.bytes : std::vector<uint8_t>{}, report,
      false, &checksum);
  if (!checksum.is_ok()) return checksum.status();
  if (finest_checksum != nullptr) *finest_checksum = *checksum;
  return bytes;
}

Result<std::vector<uint8_t>> encode_pm_file(ProgressiveMesh pm, const EncodeOptions& options,
                                            ProgressiveMesh* prepared, uint32_t* finest_checksum,
                                            EncodeReport* report) {
  if (options.first_batch < 1 || options.max_batch < 1 || !(options.growth >= 1) ||
      !std::isfinite(options.growth)) {
    return Status::invalid_argument("batch sizes must be >= 1 and batch growth finite and >= 1");
  }
  PM_RETURN_IF_ERROR(check_encode_options(options, uint32_t(pm.vsplits.size())));
  PM_RETURN_IF_ERROR(validate_pm(pm));
  PM_ASSIGN_OR_RETURN(const EncodedBase base, prepare_for_encoding(pm, options));
  // After the renumbering: the checksum covers vertex and face order.
  Result<uint32_t> checksum = finest_lod_checksum(pm);
  if (!checksum.is_ok()) {
    return Status::invalid_argument("the PM does not reconstruct: " + checksum.status().message());
  }
  std::vector<uint8_t> bytes = encode_pm(pm, *checksum, options, base, report);
  if (finest_checksum != nullptr) *finest_checksum = *checksum;
  if (prepared != nullptr) *prepared = std::move(pm);
  return bytes;
}

}  // namespace pm
