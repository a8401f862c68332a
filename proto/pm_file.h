// Encoding and decoding .pm streams (files and wire chunks are the same bytes; see
// proto/PROTOCOL.md). The encoder lives in pm_encode.cpp and the decoders in pm_file.cpp, so a
// client that only decodes links no encoder code.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "common/mesh.h"
#include "common/pm.h"
#include "common/status.h"
#include "proto/draco_base.h"
#include "proto/pm_format.h"
#include "proto/vsplit_decoder.h"

namespace pm {

// --- Encoding --------------------------------------------------------------------------------

enum class BaseEncoding : uint8_t {
  kRaw = kBaseEncodingRaw,
  kDraco = kBaseEncodingDraco,  // about 1/12 of raw at compression level 7 (proto/draco_base.h)
};

enum class VsplitEncoding : uint8_t {
  kRaw = kVsplitEncodingRaw,      // 44 bytes a record
  kCoded = kVsplitEncodingCoded,  // range-coded against the current mesh (PROTOCOL.md 3.6)
};

struct EncodeOptions {
  // Batch sizes (vsplit records per VSPL chunk). Each batch may raise the vertex count by
  // `growth` times (a batch adds up to (growth - 1) times the vertices before it), with at
  // least first_batch and at most max_batch records. Growing with the mesh rather than with
  // the previous batch keeps the steps of the rate-distortion curve the same relative size
  // at every level, whatever the base's size: at any byte budget a client has a LOD within
  // one step of what the bytes could buy (bench/RESULTS.md). first_batch and max_batch must
  // be >= 1, growth >= 1 (1: every batch first_batch records).
  uint32_t first_batch = 16;
  double growth = 1.5;
  uint32_t max_batch = 1024;  // coded: about 7 KB a batch (full collapses, 14 bits)
  // How the BASE chunk is encoded, applied by prepare_for_encoding and encode_pm_file (Draco
  // renumbers the base, so the PM must be renumbered to follow it before the checksum).
  BaseEncoding base_encoding = BaseEncoding::kDraco;
  int draco_compression_level = kDefaultDracoCompressionLevel;  // 0-10, as draco_encoder -cl
  // How VSPL records are encoded. Coded batches need a PM whose splits apply to its base
  // (LodMesh::refine); from the first split that does not, and for any batch that would come
  // out larger coded than raw, encode_pm writes raw. For coded, prepare_for_encoding also
  // rounds the errors to 8 significant bits and orders each round of independent splits by vs
  // (both before the checksum), which is what makes the coding compact.
  VsplitEncoding vsplit_encoding = VsplitEncoding::kCoded;
  // Coded: prepare_for_encoding first moves each coarse vertex onto the placement lattice of
  // VSPL encoding 2 (proto/placement_snap.h), which makes the placement offsets cheap to code
  // (bunny: 21 % smaller). Only coarser LODs change (by up to about 1/20 of an edge) and the
  // finest mesh stays exact, but flat CAD models lose accuracy at mid LODs (fandisk: up to 8x
  // the RMS at 1000 vertices; bench/RESULTS.md), so it is off by default.
  bool snap_placements = false;
  // The format version written, 1.format_minor: HEAD says so, and the VSPL batches use only
  // the encodings that version has (vsplit_encoding_for_minor and its fallbacks; 0: raw
  // only), so that every decoder of 1.format_minor or later reads the stream (PROTOCOL.md
  // section 4). At most kPmVersionMinor.
  uint16_t format_minor = kPmVersionMinor;
  // When not empty, the batch plan itself: the record counts of the VSPL chunks in order, each
  // >= 1, summing to the split count (transcode_pm keeps a stream's batches). Empty: the plan
  // of first_batch, growth and max_batch (plan_batches).
  std::vector<uint32_t> batch_sizes = {};
};

// Ok if format_minor is one this encoder writes and batch_sizes (if any) is a plan for
// vsplit_count splits; else kInvalidArgument saying which.
Status check_encode_options(const EncodeOptions& options, uint32_t vsplit_count);

// The batch sizes encode_pm uses for vsplit_count records after a base of base_vertices
// (empty when vsplit_count is 0).
std::vector<uint32_t> plan_batches(uint32_t base_vertices, uint32_t vsplit_count,
                                   const EncodeOptions& options);

// Errors kept to 8 significant bits (sign, exponent and 7 mantissa bits of the float: 0.8 %
// relative precision), which the coded encoding stores in about a bit a record.
inline constexpr uint32_t kCodedErrorMask = 0xFFFF0000u;
// Rounds every split's error and error_model that way (prepare_for_encoding does it for coded).
void round_errors_for_coding(ProgressiveMesh& pm);

// The encoded mesh of a BASE chunk, as prepare_for_encoding made it for a PM's base.
struct EncodedBase {
  BaseEncoding encoding = BaseEncoding::kRaw;
  std::vector<uint8_t> bytes;  // the Draco bitstream; empty for raw (written from pm.base)
};

// What encode_pm wrote.
struct EncodeReport {
  BaseEncoding base_encoding = BaseEncoding::kRaw;
  uint64_t base_chunk_bytes = 0;  // whole BASE chunk, framing included
  uint64_t vsplit_chunk_bytes = 0;  // all VSPL chunks, framing included
  uint32_t coded_batches = 0;       // VSPL chunks written with the coded encoding
  // Ideal size of the coded records by field, in bits (vs, wings vl/vr, positions, errors).
  double vs_bits = 0, wing_bits = 0, position_bits = 0, error_bits = 0;
  uint64_t total_bytes = 0;
};

// Server flow, step 1 (right after build_progressive_mesh, before the checksum). For Draco:
// encodes pm's base, decodes the bitstream as a client will, and renumbers pm
// (common/pm_renumber.h) so that its base is exactly the decoded one; returns the bitstream,
// which encode_pm must then write as it is (Draco's order is not stable: encoding the
// renumbered base again would renumber it again). For raw: nothing to do.
// The finest-LOD checksum depends on the numbering: compute it (finest_lod_checksum) after this.
// Fails, leaving pm unchanged, on a bad option, if Draco cannot encode the base (e.g. it has no
// face), or if the decoded base does not match pm's (kInternal: Draco dropped, merged or flipped
// something).
Result<EncodedBase> prepare_for_encoding(ProgressiveMesh& pm, const EncodeOptions& options = {});

// Encodes pm as a complete stream: signature, HEAD, BASE, VSPL batches (options.vsplit_encoding,
// falling back to raw as described there), DONE.
// `finest_checksum` goes into the header as is; it must be mesh_checksum() of the finest LOD,
// which the caller computes with finest_lod_checksum() (common/checksum.h) because that needs
// the PM to be applied, which the builder has usually done already.
// BASE is `base`, which must come from prepare_for_encoding(pm) for this very pm (a Draco
// bitstream that decodes to exactly pm.base; asserted in debug builds). Without `base`, BASE is
// raw whatever options.base_encoding says (a Draco BASE needs the renumbering first).
// `report` (may be null) says what was written.
// Precondition: validate_pm(pm) is ok (asserted in debug builds); options fields >= 1.
std::vector<uint8_t> encode_pm(const ProgressiveMesh& pm, uint32_t finest_checksum,
                               const EncodeOptions& options = {}, EncodeReport* report = nullptr);
std::vector<uint8_t> encode_pm(const ProgressiveMesh& pm, uint32_t finest_checksum,
                               const EncodeOptions& options, const EncodedBase& base,
                               EncodeReport* report = nullptr);
// The same bytes as encode_pm(pm, *finest_lod_checksum(pm), options, base, report), without
// a rebuild of its own when the splits are coded: the coded encoder applies every split to the
// base anyway, so the checksum is taken from its mesh and HEAD is written again with it (raw
// splits: finest_lod_checksum). *finest_checksum (may be null) receives it. Fails as
// finest_lod_checksum does if the PM does not reconstruct. The report's ideal field sizes
// (vs_bits ...) are not measured (0). Preconditions as encode_pm's.
Result<std::vector<uint8_t>> encode_pm_with_checksum(const ProgressiveMesh& pm,
                                                     const EncodeOptions& options,
                                                     const EncodedBase& base,
                                                     uint32_t* finest_checksum,
                                                     EncodeReport* report = nullptr);

// The whole server flow in one call: prepare_for_encoding, finest_lod_checksum (after the
// renumbering), validate_pm, encode_pm. `pm` is taken by value because it is renumbered;
// `prepared` (may be null) receives the renumbered PM, which is what a client decodes, and
// `finest_checksum` and `report` (may be null) what went into the stream. Fails as
// prepare_for_encoding does, or with kInvalidArgument if the PM does not reconstruct or is not
// valid for the format.
Result<std::vector<uint8_t>> encode_pm_file(ProgressiveMesh pm, const EncodeOptions& options = {},
                                            ProgressiveMesh* prepared = nullptr,
                                            uint32_t* finest_checksum = nullptr,
                                            EncodeReport* report = nullptr);

// --- Decoding --------------------------------------------------------------------------------

struct DecodeOptions {
  // A chunk declaring a longer payload is refused as soon as its 8-byte prefix arrives, before
  // anything is buffered. Also bounds what one chunk can make the decoder allocate.
  uint32_t max_chunk_payload = kDefaultMaxChunkPayload;
  // The whole stream's size when the caller knows it (a file), else 0. The decoder then sizes
  // its mesh once, after the base, for the splits HEAD announces but at most one per byte (real
  // streams take several bytes a split), instead of growing it batch by batch: no copies of the
  // arrays and half the page faults. A lying HEAD cannot make it reserve more than that.
  uint64_t stream_bytes = 0;
};

// Where a chunk lies in the stream (a server can send file slices as they are).
struct ChunkSpan {
  uint32_t type = 0;
  uint64_t offset = 0;  // of its first byte (the type)
  uint64_t size = 0;    // whole chunk: kChunkOverhead + payload length
};

struct PmDone {};  // the DONE chunk: the stream is complete

// What the decoder delivers, in stream order: one PmHeader, one QuantizedMesh (the base mesh),
// VsplitBatch-es in vsplit order, then PmDone if the stream is complete.
using PmEvent = std::variant<PmHeader, QuantizedMesh, VsplitBatch, PmDone>;

// An incremental decoder for a stream that arrives in arbitrary slices (a socket, a file read
// in blocks, or one byte at a time). It buffers only the chunk in progress and queues an event
// as soon as a chunk is complete and valid. Every check of proto/PROTOCOL.md is applied here:
// CRC, chunk order, counts against the header, indices against the vertex count at that
// point; errors say what and at which byte. The decoder tracks the current mesh (a LodMesh)
// because coded batches are relative to it: a coded split that does not apply is an error
// naming the record. For raw batches topology (vl next to vs) is left to the client's
// LodMesh::refine, as before: a raw stream that does not apply only fails at a later coded
// batch.
class PmStreamDecoder {
 public:
  explicit PmStreamDecoder(const DecodeOptions& options = {});

  // Consumes `size` bytes. Returns the first error found; once an error has been returned, the
  // decoder is dead and every later call returns the same error. Events of chunks completed
  // before the error stay queued and are valid.
  Status feed(const uint8_t* data, size_t size);

  // Declares the end of the input. Ok if the stream ended on a chunk boundary after the base
  // mesh (complete() then says whether DONE was seen; if not, the events so far form a valid
  // partial PM). kTruncated if it ended inside a chunk ("truncated chunk at byte N ...") or
  // before the base mesh. A previous error is returned again. No feed() after finish().
  Status finish();

  // How many of the `size` bytes at `data` (the next input) complete at most one chunk (or
  // the signature): feeding slices of this size lets a caller act between chunks. At least 1
  // for size > 0.
  size_t chunk_bytes_in(const uint8_t* data, size_t size) const;

  // Removes and returns the oldest undelivered event, or nullopt if there is none.
  std::optional<PmEvent> next_event();

  bool complete() const { return done_; }  // DONE received
  const std::optional<PmHeader>& header() const { return header_; }
  uint32_t batches_received() const { return batches_; }
  uint32_t vsplits_received() const { return vsplits_; }
  uint32_t skipped_chunks() const { return skipped_; }  // unknown optional chunks
  uint64_t bytes_consumed() const { return offset_ + pending_.size(); }
  const std::vector<ChunkSpan>& chunks() const { return chunks_; }  // complete chunks so far
  // The mesh after every split received so far, or null if it could not be tracked (a base
  // that is not an oriented manifold, or a raw split that does not apply). A client may use it
  // instead of applying the splits again.
  const LodMesh* current_mesh() const { return vsplit_decoder_.usable() ? &vsplit_decoder_.mesh() : nullptr; }
  // Why current_mesh() is null: the base's or the split's error ("base mesh: ...", "vertex
  // split N: ..."); ok while there is a current mesh.
  const Status& mesh_status() const { return vsplit_decoder_.status(); }
  // current_mesh() handed over without a copy, for a caller done with the stream: later
  // batches can then no longer be decoded. Empty if there is no current mesh.
  std::optional<QuantizedMesh> take_mesh() {
    if (!vsplit_decoder_.usable()) return std::nullopt;
    return vsplit_decoder_.take_mesh();
  }

 private:
  enum class Stage { kSignature, kHead, kBase, kBatches, kDone };

  static const char* expected_chunks(Stage stage);  // for messages
  Status feed_impl(const uint8_t* data, size_t size);
  Status check_prefix(const uint8_t* prefix) const;
  Status process_chunk(const uint8_t* chunk, size_t size);
  Status on_head(const uint8_t* payload, size_t size, uint64_t offset);
  Status on_base(const uint8_t* payload, size_t size, uint64_t offset);
  Status on_vspl(const uint8_t* payload, size_t size, uint64_t offset);
  Status on_done(const uint8_t* payload, size_t size, uint64_t offset);

  DecodeOptions options_;
  Stage stage_ = Stage::kSignature;
  Status error_;
  bool finished_ = false;
  bool done_ = false;
  uint64_t offset_ = 0;           // stream offset of pending_[0] (start of the chunk in progress)
  std::vector<uint8_t> pending_;  // the incomplete signature or chunk
  size_t pending_need_ = 0;       // its full size once its prefix is known, else 0
  std::optional<PmHeader> header_;
  uint32_t batches_ = 0;
  uint32_t vsplits_ = 0;
  uint64_t faces_ = 0;  // face count after the splits received
  uint32_t skipped_ = 0;
  float last_error_ = 0, last_error_model_ = 0;  // after the splits received
  VsplitDecoder vsplit_decoder_;
  std::vector<ChunkSpan> chunks_;
  std::deque<PmEvent> events_;
};

struct DecodeInfo {
  PmHeader header;
  bool complete = false;  // DONE received: every vsplit is in the PM
  uint32_t batches_received = 0;
  uint32_t vsplits_received = 0;
  uint32_t skipped_chunks = 0;
  std::vector<ChunkSpan> chunks;
};

// Decodes a whole buffer with PmStreamDecoder. A complete stream, or a prefix of one that ends
// on a chunk boundary after BASE (a partial stream: the base mesh plus the first batches;
// info->complete is false), gives a ProgressiveMesh; anything else is an error. `info` may be
// null. Does not check the finest-LOD checksum (that needs every split applied; compare
// finest_lod_checksum() with info->header.finest_checksum if wanted).
Result<ProgressiveMesh> decode_pm(const uint8_t* data, size_t size, DecodeInfo* info = nullptr,
                                  const DecodeOptions& options = {});

// --- Files -----------------------------------------------------------------------------------

inline constexpr uint64_t kDefaultMaxFileSize = uint64_t(4) << 30;

// Writes bytes to path + ".tmp", then renames it to path, so a reader never sees half a file.
Status write_pm_file(const std::string& path, const std::vector<uint8_t>& bytes);

// Reads a whole file. Fails (naming the path) if it cannot be opened or read, or is larger
// than max_size bytes (checked before allocating).
Result<std::vector<uint8_t>> read_file(const std::string& path,
                                       uint64_t max_size = kDefaultMaxFileSize);

}  // namespace pm
