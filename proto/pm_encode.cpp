// The .pm encoder (proto/PROTOCOL.md). Kept apart from the decoders so clients do not link it.
#include <algorithm>
#include <cassert>

#include "proto/byte_writer.h"
#include "proto/pm_file.h"
#include "proto/pm_format.h"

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

// Writes vsplits [first, first + count) as one VSPL chunk with raw records.
void write_batch_raw(ByteWriter& w, const ProgressiveMesh& pm, uint32_t first, uint32_t count,
                     uint32_t faces_after) {
  assert(count > 0);
  const VertexSplit& last = pm.vsplits[first + count - 1];
  const size_t start = begin_chunk(w, kChunkVspl);
  w.reserve_more(kVsplPrefixSize + size_t(count) * kRawVsplitSize + kChunkCrcSize);
  w.write_u32(first);
  w.write_u32(count);
  w.write_u32(pm.base_vertices() + first + count);
  w.write_u32(faces_after);
  w.write_f32(last.error);
  w.write_f32(last.error_model);
  w.write_u8(kVsplitEncodingRaw);
  w.write_zeros(3);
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

}  // namespace

std::vector<uint32_t> plan_batches(uint32_t vsplit_count, const EncodeOptions& options) {
  assert(options.first_batch >= 1 && options.growth >= 1 && options.max_batch >= 1);
  std::vector<uint32_t> sizes;
  uint64_t next = std::min(options.first_batch, options.max_batch);
  for (uint32_t done = 0; done < vsplit_count;) {
    const uint32_t n = uint32_t(std::min<uint64_t>(next, vsplit_count - done));
    sizes.push_back(n);
    done += n;
    next = std::min<uint64_t>(next * options.growth, options.max_batch);
  }
  return sizes;
}

std::vector<uint8_t> encode_pm(const ProgressiveMesh& pm, uint32_t finest_checksum,
                               const EncodeOptions& options) {
  assert(validate_pm(pm).is_ok());
  const std::vector<uint32_t> batches = plan_batches(uint32_t(pm.vsplits.size()), options);
  const PmHeader header = make_header(pm, finest_checksum, uint32_t(batches.size()));

  std::vector<uint8_t> out;
  out.reserve(kPmSignature.size() + 4 * kChunkOverhead + kHeadPayloadSize + kBasePrefixSize +
              pm.base.positions.size() * 4 + pm.base.indices.size() * 4 +
              batches.size() * (kChunkOverhead + kVsplPrefixSize) +
              pm.vsplits.size() * kRawVsplitSize);
  out.assign(kPmSignature.begin(), kPmSignature.end());
  ByteWriter w(&out);
  write_head(w, header);
  write_base_raw(w, pm.base);

  uint32_t first = 0;
  uint32_t faces = pm.base_faces();
  for (uint32_t count : batches) {
    for (uint32_t i = first; i < first + count; ++i) faces += pm.vsplits[i].face_count();
    write_batch_raw(w, pm, first, count, faces);
    first += count;
  }

  // DONE has an empty payload in 1.0.
  end_chunk(w, begin_chunk(w, kChunkDone));
  return out;
}

}  // namespace pm
