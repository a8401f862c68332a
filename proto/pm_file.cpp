// The .pm decoders (PmStreamDecoder, decode_pm) and file helpers. Spec: proto/PROTOCOL.md.
#include "proto/pm_file.h"

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <utility>

#include "common/crc32c.h"
#include "proto/byte_reader.h"
#include "proto/draco_base.h"

namespace pm {
namespace {

// Above this, pending_ gives its memory back after a chunk (one big BASE should not pin it).
constexpr size_t kKeepPendingCapacity = size_t(1) << 20;

std::string where(uint32_t type, uint64_t offset) {
  return chunk_type_name(type) + " chunk at byte " + std::to_string(offset);
}

}  // namespace

PmStreamDecoder::PmStreamDecoder(const DecodeOptions& options) : options_(options) {}

const char* PmStreamDecoder::expected_chunks(Stage stage) {
  switch (stage) {
    case Stage::kSignature:
      return "the signature";
    case Stage::kHead:
      return "HEAD";
    case Stage::kBase:
      return "BASE";
    case Stage::kBatches:
      return "VSPL or DONE";
    case Stage::kDone:
      break;
  }
  return "nothing (the stream is complete)";
}

Status PmStreamDecoder::feed(const uint8_t* data, size_t size) {
  if (!error_.is_ok()) return error_;
  if (finished_) return Status::invalid_argument("PmStreamDecoder::feed after finish");
  error_ = feed_impl(data, size);
  return error_;
}

Status PmStreamDecoder::check_prefix(const uint8_t* prefix) const {
  const uint32_t type = load_u32_le(prefix);
  const uint32_t length = load_u32_le(prefix + 4);
  if (!is_valid_chunk_type(type)) {
    return Status::parse_error("chunk at byte " + std::to_string(offset_) +
                               " has an invalid type '" + chunk_type_name(type) +
                               "' (type bytes must be ASCII letters)");
  }
  if (length > options_.max_chunk_payload) {
    return Status::parse_error(where(type, offset_) + ": payload length " + std::to_string(length) +
                               " exceeds the limit of " +
                               std::to_string(options_.max_chunk_payload) + " bytes");
  }
  return Status::ok();
}

size_t PmStreamDecoder::chunk_bytes_in(const uint8_t* data, size_t size) const {
  size_t want = size;
  if (stage_ == Stage::kSignature) {
    want = kPmSignature.size() - pending_.size();
  } else if (stage_ == Stage::kDone) {
    want = size;  // (an error)
  } else if (pending_need_ > 0) {
    want = pending_need_ - pending_.size();
  } else if (pending_.empty() && size >= kChunkPrefixSize) {
    want = kChunkOverhead + size_t(load_u32_le(data + 4));  // the length is checked by feed()
  } else {
    want = kChunkPrefixSize - pending_.size();
  }
  return std::max<size_t>(1, std::min(want, size));
}

Status PmStreamDecoder::feed_impl(const uint8_t* data, size_t size) {
  while (size > 0) {
    if (stage_ == Stage::kSignature) {
      // Compare as bytes arrive, so a wrong stream fails on its first wrong byte.
      const size_t have = pending_.size();
      const size_t take = std::min(kPmSignature.size() - have, size);
      for (size_t i = 0; i < take; ++i) {
        if (data[i] != kPmSignature[have + i]) {
          return Status::parse_error("not a .pm stream: signature byte " +
                                     std::to_string(have + i) + " is " + std::to_string(data[i]) +
                                     ", expected " + std::to_string(kPmSignature[have + i]));
        }
      }
      pending_.insert(pending_.end(), data, data + take);
      data += take;
      size -= take;
      if (pending_.size() == kPmSignature.size()) {
        offset_ = kPmSignature.size();
        pending_.clear();
        stage_ = Stage::kHead;
      }
      continue;
    }
    if (stage_ == Stage::kDone) {
      return Status::parse_error("unexpected data at byte " + std::to_string(offset_) +
                                 " after the DONE chunk");
    }

    // Fast path: nothing buffered and a whole chunk in the input, so parse it in place.
    if (pending_.empty() && size >= kChunkPrefixSize) {
      PM_RETURN_IF_ERROR(check_prefix(data));
      const size_t total = kChunkOverhead + load_u32_le(data + 4);
      if (size >= total) {
        PM_RETURN_IF_ERROR(process_chunk(data, total));
        offset_ += total;
        data += total;
        size -= total;
        continue;
      }
    }

    // Slow path: buffer the chunk prefix, then (once its length is checked) the rest.
    if (pending_need_ == 0) {
      const size_t take = std::min(kChunkPrefixSize - pending_.size(), size);
      pending_.insert(pending_.end(), data, data + take);
      data += take;
      size -= take;
      if (pending_.size() < kChunkPrefixSize) continue;
      PM_RETURN_IF_ERROR(check_prefix(pending_.data()));
      // No reserve(pending_need_): memory grows with the bytes that really arrive, so a
      // peer cannot make the decoder allocate the declared length with 8 bytes.
      pending_need_ = kChunkOverhead + load_u32_le(pending_.data() + 4);
    }
    const size_t take = std::min(pending_need_ - pending_.size(), size);
    pending_.insert(pending_.end(), data, data + take);
    data += take;
    size -= take;
    if (pending_.size() == pending_need_) {
      PM_RETURN_IF_ERROR(process_chunk(pending_.data(), pending_.size()));
      offset_ += pending_.size();
      pending_.clear();
      pending_need_ = 0;
      if (pending_.capacity() > kKeepPendingCapacity) pending_.shrink_to_fit();
    }
  }
  return Status::ok();
}

Status PmStreamDecoder::process_chunk(const uint8_t* chunk, size_t size) {
  const uint32_t type = load_u32_le(chunk);
  const size_t length = size - kChunkOverhead;
  const uint32_t stored = load_u32_le(chunk + kChunkPrefixSize + length);
  const uint32_t computed = crc32c(chunk, kChunkPrefixSize + length);
  if (stored != computed) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), " (stored 0x%08X, computed 0x%08X)", unsigned(stored),
                  unsigned(computed));
    return Status::corrupt(where(type, offset_) + ": CRC-32C mismatch" + buf);
  }
  chunks_.push_back({type, offset_, size});
  const uint8_t* payload = chunk + kChunkPrefixSize;
  const uint64_t payload_offset = offset_ + kChunkPrefixSize;

  // HEAD must come first: nothing else can be understood without its version.
  if (stage_ == Stage::kHead && type != kChunkHead) {
    return Status::parse_error(where(type, offset_) + ": the first chunk must be HEAD");
  }
  const auto expect = [&](Stage stage) -> Status {
    if (stage_ == stage) return Status::ok();
    return Status::parse_error(where(type, offset_) + ": unexpected chunk, expected " +
                               expected_chunks(stage_));
  };
  Status status;
  switch (type) {
    case kChunkHead:
      PM_RETURN_IF_ERROR(expect(Stage::kHead));
      status = on_head(payload, length, payload_offset);
      break;
    case kChunkBase:
      PM_RETURN_IF_ERROR(expect(Stage::kBase));
      status = on_base(payload, length, payload_offset);
      break;
    case kChunkVspl:
      PM_RETURN_IF_ERROR(expect(Stage::kBatches));
      status = on_vspl(payload, length, payload_offset);
      break;
    case kChunkDone:
      PM_RETURN_IF_ERROR(expect(Stage::kBatches));
      status = on_done(payload, length, payload_offset);
      break;
    default:
      if (is_critical_chunk(type)) {
        return Status::unsupported(where(type, offset_) +
                                   ": unknown critical chunk type, cannot decode this stream");
      }
      ++skipped_;
      return Status::ok();
  }
  return status.with_context(where(type, offset_));
}

Status PmStreamDecoder::on_head(const uint8_t* payload, size_t size, uint64_t offset) {
  ByteReader r(payload, size, offset);
  PmHeader h;
  PM_RETURN_IF_ERROR(r.read_u16(&h.version_major, "major version"));
  PM_RETURN_IF_ERROR(r.read_u16(&h.version_minor, "minor version"));
  // The version decides the layout, so check it before the length.
  if (h.version_major != kPmVersionMajor) return check_header(h);
  if (size < kHeadPayloadSize || (h.version_minor <= kPmVersionMinor && size != kHeadPayloadSize)) {
    return Status::parse_error("payload is " + std::to_string(size) + " bytes, version " +
                               std::to_string(h.version_major) + "." +
                               std::to_string(h.version_minor) + " needs " +
                               std::to_string(kHeadPayloadSize));
  }
  uint8_t bits;
  PM_RETURN_IF_ERROR(r.read_u32(&h.flags, "flags"));
  PM_RETURN_IF_ERROR(r.read_u8(&bits, "quantization bits"));
  PM_RETURN_IF_ERROR(r.skip(3, "reserved bytes"));
  h.quantizer.bits = bits;
  for (int a = 0; a < 3; ++a) PM_RETURN_IF_ERROR(r.read_f64(&h.quantizer.origin[a], "origin"));
  PM_RETURN_IF_ERROR(r.read_f64(&h.quantizer.step, "grid step"));
  PM_RETURN_IF_ERROR(r.read_u32(&h.base_vertices, "base vertex count"));
  PM_RETURN_IF_ERROR(r.read_u32(&h.base_faces, "base face count"));
  PM_RETURN_IF_ERROR(r.read_u32(&h.vsplit_count, "vsplit count"));
  PM_RETURN_IF_ERROR(r.read_u32(&h.full_vertices, "full vertex count"));
  PM_RETURN_IF_ERROR(r.read_u32(&h.full_faces, "full face count"));
  PM_RETURN_IF_ERROR(r.read_u32(&h.batch_count, "batch count"));
  PM_RETURN_IF_ERROR(r.read_u32(&h.finest_checksum, "finest-LOD checksum"));
  PM_RETURN_IF_ERROR(r.read_f32(&h.base_error, "base error"));
  PM_RETURN_IF_ERROR(r.read_f32(&h.base_error_model, "base model error"));
  // Fields a newer minor version appended are skipped.
  PM_RETURN_IF_ERROR(check_header(h));
  header_ = h;
  events_.emplace_back(h);
  stage_ = Stage::kBase;
  return Status::ok();
}

Status PmStreamDecoder::on_base(const uint8_t* payload, size_t size, uint64_t offset) {
  const PmHeader& h = *header_;
  ByteReader r(payload, size, offset);
  uint8_t encoding;
  uint32_t vertices, faces;
  PM_RETURN_IF_ERROR(r.read_u8(&encoding, "base mesh encoding"));
  PM_RETURN_IF_ERROR(r.skip(3, "reserved bytes"));
  PM_RETURN_IF_ERROR(r.read_u32(&vertices, "base vertex count"));
  PM_RETURN_IF_ERROR(r.read_u32(&faces, "base face count"));
  if (vertices != h.base_vertices || faces != h.base_faces) {
    return Status::corrupt("base mesh has " + std::to_string(vertices) + " vertices and " +
                           std::to_string(faces) + " faces, HEAD says " +
                           std::to_string(h.base_vertices) + " and " +
                           std::to_string(h.base_faces));
  }
  const uint64_t raw_size = uint64_t(vertices) * kRawVertexSize + uint64_t(faces) * kRawFaceSize;
  QuantizedMesh base;
  if (encoding == kBaseEncodingRaw) {
    // Both arrays must fill the payload exactly; checked before allocating either.
    if (raw_size != r.remaining()) {
      return Status::corrupt("base mesh of " + std::to_string(vertices) + " vertices and " +
                             std::to_string(faces) + " faces needs " + std::to_string(raw_size) +
                             " bytes of arrays, the payload has " + std::to_string(r.remaining()));
    }
    base.positions.resize(size_t(vertices) * 3);
    base.indices.resize(size_t(faces) * 3);
    for (int32_t& p : base.positions) PM_RETURN_IF_ERROR(r.read_i32(&p, "position"));
    for (uint32_t& i : base.indices) PM_RETURN_IF_ERROR(r.read_u32(&i, "index"));
  } else if (encoding == kBaseEncodingDraco) {
    // A few Draco bytes can stand for a huge mesh, so the counts are capped by what a raw BASE
    // under the same payload limit could hold: the memory Draco needs stays proportional.
    if (raw_size > options_.max_chunk_payload) {
      return Status::corrupt("Draco base mesh of " + std::to_string(vertices) + " vertices and " +
                             std::to_string(faces) + " faces is larger than a " +
                             std::to_string(options_.max_chunk_payload) +
                             "-byte raw base could hold");
    }
    // The chunk CRC was checked before this point, so damaged bytes never reach Draco; only a
    // peer that writes a valid CRC over crafted bytes can, and decode_base_draco checks Draco's
    // counts before and after (see proto/draco_base.h for what that does not cover).
    PM_ASSIGN_OR_RETURN(
        base, decode_base_draco(r.current(), r.remaining(), h.quantizer.bits, vertices, faces));
  } else {
    return Status::unsupported("base mesh encoding " + std::to_string(encoding) +
                               " is not supported by this decoder (it supports 0 = raw, "
                               "1 = Draco)");
  }
  PM_RETURN_IF_ERROR(check_base_mesh(base, h));
  faces_ = faces;
  last_error_ = h.base_error;
  last_error_model_ = h.base_error_model;
  // A base that is not a manifold is the client's error to report (LodMesh::reset); here it
  // only makes later coded batches undecodable.
  if (vsplit_decoder_.reset(base).is_ok() && options_.stream_bytes > 0) {
    const uint64_t splits = std::min<uint64_t>(header_->vsplit_count, options_.stream_bytes);
    vsplit_decoder_.reserve(uint32_t(std::min<uint64_t>(header_->full_vertices, vertices + splits)),
                            uint32_t(std::min<uint64_t>(header_->full_faces, faces + 2 * splits)));
  }
  events_.emplace_back(std::move(base));
  stage_ = Stage::kBatches;
  return Status::ok();
}

Status PmStreamDecoder::on_vspl(const uint8_t* payload, size_t size, uint64_t offset) {
  const PmHeader& h = *header_;
  if (batches_ >= h.batch_count) {
    return Status::corrupt("more batches than the " + std::to_string(h.batch_count) +
                           " HEAD announces");
  }
  ByteReader r(payload, size, offset);
  VsplitBatch b;
  uint32_t count;
  uint8_t encoding;
  PM_RETURN_IF_ERROR(r.read_u32(&b.first_index, "first vsplit index"));
  PM_RETURN_IF_ERROR(r.read_u32(&count, "vsplit count"));
  PM_RETURN_IF_ERROR(r.read_u32(&b.vertices_after, "vertex count after the batch"));
  PM_RETURN_IF_ERROR(r.read_u32(&b.faces_after, "face count after the batch"));
  PM_RETURN_IF_ERROR(r.read_f32(&b.error_after, "error after the batch"));
  PM_RETURN_IF_ERROR(r.read_f32(&b.error_model_after, "model error after the batch"));
  PM_RETURN_IF_ERROR(r.read_u8(&encoding, "vsplit encoding"));
  PM_RETURN_IF_ERROR(r.skip(3, "reserved bytes"));
  if (b.first_index != vsplits_) {
    return Status::corrupt("batch starts at vsplit " + std::to_string(b.first_index) +
                           ", expected " + std::to_string(vsplits_));
  }
  if (count == 0 || count > h.vsplit_count - vsplits_) {
    return Status::corrupt("batch of " + std::to_string(count) + " vsplits, " +
                           std::to_string(h.vsplit_count - vsplits_) + " remain of the " +
                           std::to_string(h.vsplit_count) + " HEAD announces");
  }
  if (uint64_t(b.vertices_after) != uint64_t(h.base_vertices) + vsplits_ + count) {
    return Status::corrupt("vertex count after the batch is " + std::to_string(b.vertices_after) +
                           ", expected " +
                           std::to_string(uint64_t(h.base_vertices) + vsplits_ + count));
  }
  uint64_t faces = faces_;
  if (encoding == kVsplitEncodingRaw) {
    if (uint64_t(count) * kRawVsplitSize != r.remaining()) {
      return Status::corrupt(std::to_string(count) + " raw vsplits need " +
                             std::to_string(uint64_t(count) * kRawVsplitSize) +
                             " bytes of records, the payload has " + std::to_string(r.remaining()));
    }
    b.vsplits.resize(count);
    for (uint32_t k = 0; k < count; ++k) {
      VertexSplit& s = b.vsplits[k];
      PM_RETURN_IF_ERROR(r.read_u32(&s.vs, "vs"));
      PM_RETURN_IF_ERROR(r.read_u32(&s.vl, "vl"));
      PM_RETURN_IF_ERROR(r.read_u32(&s.vr, "vr"));
      for (int32_t& p : s.vs_position) PM_RETURN_IF_ERROR(r.read_i32(&p, "vs position"));
      for (int32_t& p : s.vt_position) PM_RETURN_IF_ERROR(r.read_i32(&p, "vt position"));
      PM_RETURN_IF_ERROR(r.read_f32(&s.error, "error"));
      PM_RETURN_IF_ERROR(r.read_f32(&s.error_model, "model error"));
      PM_RETURN_IF_ERROR(check_vsplit(s, vsplits_ + k, h));
      faces += s.face_count();
    }
    // Kept in step for later coded batches; a failure only matters if one comes.
    if (vsplit_decoder_.usable()) (void)vsplit_decoder_.apply_raw(b.vsplits, vsplits_);
  } else if (encoding == kVsplitEncodingCoded || encoding == kVsplitEncodingFrame ||
             encoding == kVsplitEncodingPredicted || encoding == kVsplitEncodingWings ||
             encoding == kVsplitEncodingFrameWings || encoding == kVsplitEncodingGrouped) {
    PM_RETURN_IF_ERROR(vsplit_decoder_.decode_batch(encoding, r.current(), r.remaining(), r.offset(),
                                                    vsplits_, count, h, last_error_,
                                                    last_error_model_, &b.vsplits));
    for (const VertexSplit& s : b.vsplits) faces += s.face_count();
  } else {
    return Status::unsupported("vsplit encoding " + std::to_string(encoding) +
                               " is not supported by this decoder (it supports 0 = raw, "
                               "1, 2 and 3 = coded)");
  }
  if (faces != b.faces_after || faces > h.full_faces) {
    return Status::corrupt("face count after the batch is " + std::to_string(b.faces_after) +
                           ", the records give " + std::to_string(faces) + " (full mesh " +
                           std::to_string(h.full_faces) + ")");
  }
  // Compare bits: the encoder copies the last record's values.
  const VertexSplit& last = b.vsplits.back();
  if (std::bit_cast<uint32_t>(b.error_after) != std::bit_cast<uint32_t>(last.error) ||
      std::bit_cast<uint32_t>(b.error_model_after) != std::bit_cast<uint32_t>(last.error_model)) {
    return Status::corrupt("errors after the batch differ from the last vsplit's");
  }
  const bool last_batch = vsplits_ + count == h.vsplit_count;
  if (last_batch && (faces != h.full_faces || batches_ + 1 != h.batch_count)) {
    return Status::corrupt("the last vsplit arrives in batch " + std::to_string(batches_ + 1) +
                           " with " + std::to_string(faces) + " faces, HEAD announces " +
                           std::to_string(h.batch_count) + " batches and " +
                           std::to_string(h.full_faces) + " faces");
  }
  vsplits_ += count;
  ++batches_;
  faces_ = faces;
  last_error_ = b.error_after;
  last_error_model_ = b.error_model_after;
  events_.emplace_back(std::move(b));
  return Status::ok();
}

Status PmStreamDecoder::on_done(const uint8_t*, size_t, uint64_t) {
  // The payload is empty in 1.0; a newer minor version may put fields there, ignored here.
  const PmHeader& h = *header_;
  if (vsplits_ != h.vsplit_count || batches_ != h.batch_count) {
    return Status::corrupt("stream ends after " + std::to_string(vsplits_) + " of " +
                           std::to_string(h.vsplit_count) + " vsplits (" +
                           std::to_string(batches_) + " of " + std::to_string(h.batch_count) +
                           " batches)");
  }
  done_ = true;
  stage_ = Stage::kDone;
  events_.emplace_back(PmDone{});
  return Status::ok();
}

Status PmStreamDecoder::finish() {
  if (!error_.is_ok()) return error_;
  finished_ = true;
  if (stage_ == Stage::kSignature) {
    error_ =
        Status::truncated(pending_.empty() ? std::string("truncated: empty stream")
                                           : "truncated: stream ends inside the signature, after " +
                                                 std::to_string(pending_.size()) + " of " +
                                                 std::to_string(kPmSignature.size()) + " bytes");
  } else if (!pending_.empty()) {
    const std::string what =
        pending_need_ == 0 ? "after " + std::to_string(pending_.size()) + " of the " +
                                 std::to_string(kChunkPrefixSize) + " bytes of its type and length"
                           : "after " + std::to_string(pending_.size()) + " of its " +
                                 std::to_string(pending_need_) + " bytes (" +
                                 chunk_type_name(load_u32_le(pending_.data())) + ")";
    error_ = Status::truncated("truncated chunk at byte " + std::to_string(offset_) +
                               ": the stream ends " + what);
  } else if (stage_ == Stage::kHead || stage_ == Stage::kBase) {
    error_ =
        Status::truncated("truncated: the stream ends at byte " + std::to_string(offset_) +
                          " before the " + (stage_ == Stage::kHead ? "HEAD" : "BASE") + " chunk");
  }
  return error_;
}

std::optional<PmEvent> PmStreamDecoder::next_event() {
  if (events_.empty()) return std::nullopt;
  PmEvent e = std::move(events_.front());
  events_.pop_front();
  return e;
}

Result<ProgressiveMesh> decode_pm(const uint8_t* data, size_t size, DecodeInfo* info,
                                  const DecodeOptions& options) {
  PmStreamDecoder decoder(options);
  Status status = decoder.feed(data, size);
  if (status.is_ok()) status = decoder.finish();
  if (info != nullptr) {
    *info = DecodeInfo{};
    if (decoder.header()) info->header = *decoder.header();
    info->complete = decoder.complete();
    info->batches_received = decoder.batches_received();
    info->vsplits_received = decoder.vsplits_received();
    info->skipped_chunks = decoder.skipped_chunks();
    info->chunks = decoder.chunks();
  }
  if (!status.is_ok()) return status;

  ProgressiveMesh pm;
  while (std::optional<PmEvent> event = decoder.next_event()) {
    if (const PmHeader* h = std::get_if<PmHeader>(&*event)) {
      pm.quantizer = h->quantizer;
      pm.base_error = h->base_error;
      pm.base_error_model = h->base_error_model;
    } else if (QuantizedMesh* base = std::get_if<QuantizedMesh>(&*event)) {
      pm.base = std::move(*base);
    } else if (VsplitBatch* batch = std::get_if<VsplitBatch>(&*event)) {
      pm.vsplits.insert(pm.vsplits.end(), batch->vsplits.begin(), batch->vsplits.end());
    }
  }
  return pm;
}

Status write_pm_file(const std::string& path, const std::vector<uint8_t>& bytes) {
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) return Status::io_error(tmp + ": cannot create: " + std::strerror(errno));
  const size_t written = bytes.empty() ? 0 : std::fwrite(bytes.data(), 1, bytes.size(), f);
  const int saved_errno = errno;
  const bool closed = std::fclose(f) == 0;
  if (written != bytes.size() || !closed) {
    std::remove(tmp.c_str());
    return Status::io_error(
        tmp + ": write failed: " + std::strerror(written != bytes.size() ? saved_errno : errno));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    std::remove(tmp.c_str());
    return Status::io_error(path + ": cannot rename from " + tmp + ": " + std::strerror(e));
  }
  return Status::ok();
}

Result<std::vector<uint8_t>> read_file(const std::string& path, uint64_t max_size) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return Status::io_error(path + ": cannot open: " + std::strerror(errno));
  // Size first, so a huge file is refused before anything is allocated.
  Status status;
  std::vector<uint8_t> bytes;
  if (fseeko(f, 0, SEEK_END) != 0) {
    status = Status::io_error(path + ": cannot seek: " + std::strerror(errno));
  } else {
    const off_t size = ftello(f);
    if (size < 0) {
      status = Status::io_error(path + ": cannot get its size: " + std::strerror(errno));
    } else if (uint64_t(size) > max_size) {
      status =
          Status::invalid_argument(path + ": " + std::to_string(size) +
                                   " bytes, more than the limit of " + std::to_string(max_size));
    } else if (fseeko(f, 0, SEEK_SET) != 0) {
      status = Status::io_error(path + ": cannot seek: " + std::strerror(errno));
    } else {
      bytes.resize(size_t(size));
      const size_t got = bytes.empty() ? 0 : std::fread(bytes.data(), 1, bytes.size(), f);
      // A file that shrank or grew while being read is an error, not silently cut.
      if (got != bytes.size() || std::fgetc(f) != EOF) {
        status = Status::io_error(path + ": short read or size changed while reading");
      }
    }
  }
  std::fclose(f);
  if (!status.is_ok()) return status;
  return bytes;
}

}  // namespace pm
