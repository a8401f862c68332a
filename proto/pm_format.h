// The .pm container: one byte format for files and for the wire (proto/PROTOCOL.md is the
// byte-by-byte spec; keep the two in sync). This header has the constants, the decoded header
// and batch types, chunk framing, and the format-level validity checks shared by the encoder
// and the decoders.
//
//   file   = signature (8 bytes) chunk*
//   chunk  = type (u32 fourcc) | length (u32) | payload (length bytes) | crc (u32)
//   crc    = CRC-32C over type, length and payload
//   order  = HEAD, BASE, VSPL*, DONE; optional (lowercase) chunks anywhere after HEAD
//
// Only payloads carry encodings (BASE and VSPL have an encoding id), so a codec changes what
// is inside a chunk, never the framing.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <iterator>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/mesh.h"
#include "common/pm.h"
#include "common/quantize.h"
#include "common/status.h"
#include "proto/byte_writer.h"

namespace pm {

// PNG-style: a high-bit byte catches 7-bit channels, CR LF and LF catch newline conversion,
// 0x1A stops `type` on DOS.
inline constexpr std::array<uint8_t, 8> kPmSignature = {0x89, 'P',  'M',  'S',
                                                        '\r', '\n', 0x1A, '\n'};

// A decoder reads any file with its own major version and any minor version (newer minors
// only add what older decoders can skip); it refuses another major version.
inline constexpr uint16_t kPmVersionMajor = 1;
// 1.1 added VSPL encoding 1 (coded), 1.2 encoding 2, 1.3 encoding 3, 1.4 encodings 4 and 5,
// 1.5 encoding 6
inline constexpr uint16_t kPmVersionMinor = 5;

// A fourcc as the u32 whose little-endian bytes spell it, so "HEAD" is stored as 'H' 'E' 'A' 'D'.
constexpr uint32_t fourcc(char a, char b, char c, char d) {
  return uint32_t(uint8_t(a)) | uint32_t(uint8_t(b)) << 8 | uint32_t(uint8_t(c)) << 16 |
         uint32_t(uint8_t(d)) << 24;
}

inline constexpr uint32_t kChunkHead = fourcc('H', 'E', 'A', 'D');  // header, always first
inline constexpr uint32_t kChunkBase = fourcc('B', 'A', 'S', 'E');  // base mesh (LOD 0)
inline constexpr uint32_t kChunkVspl = fourcc('V', 'S', 'P', 'L');  // a batch of vertex splits
inline constexpr uint32_t kChunkDone = fourcc('D', 'O', 'N', 'E');  // end of a complete stream

// Framing sizes (bytes).
inline constexpr size_t kChunkPrefixSize = 8;  // type + length
inline constexpr size_t kChunkCrcSize = 4;
inline constexpr size_t kChunkOverhead = kChunkPrefixSize + kChunkCrcSize;

// Fixed payload sizes of version 1.0 (bytes).
inline constexpr size_t kHeadPayloadSize = 80;
inline constexpr size_t kBasePrefixSize = 12;  // encoding, reserved, vertex and face counts
inline constexpr size_t kVsplPrefixSize = 28;  // batch fields before the records
inline constexpr size_t kRawVertexSize = 12;   // 3 x i32
inline constexpr size_t kRawFaceSize = 12;     // 3 x u32
inline constexpr size_t kRawVsplitSize = 44;   // one raw VertexSplit record

// Default cap on one chunk's payload: a decoder refuses a larger length before buffering it.
inline constexpr uint32_t kDefaultMaxChunkPayload = 64u << 20;

// Payload encodings. New ids may be added in a minor version; a decoder refuses an id it does
// not know with kUnsupported (a client asks for the formats it reads: PROTOCOL.md 6.1 `format`).
inline constexpr uint8_t kBaseEncodingRaw = 0;
inline constexpr uint8_t kBaseEncodingDraco = 1;  // Draco 2.2 bitstream, proto/draco_base.h
inline constexpr uint8_t kVsplitEncodingRaw = 0;
inline constexpr uint8_t kVsplitEncodingCoded = 1;  // range-coded, mesh-relative (1.1, section 3.6)
// 1.2: encoding 1 with vs flags in face-count contexts, the edge vector in the fan's normal
// frame and the placement offset in steps of an edge-length lattice (section 3.6)
inline constexpr uint8_t kVsplitEncodingFrame = 2;
// 1.3: encoding 2 with vs(after) predicted from the split's own faces where vs's fan is closed
// (proto/placement_predict.h) instead of a segment point and an offset
inline constexpr uint8_t kVsplitEncodingPredicted = 3;
// 1.4: encoding 3 with the wings of a closed fan in canonical order (vl before vr in vs's
// canonical fan, which the encoder's preparation guarantees by turning splits round), coded as
// their distance and then the first one's position
inline constexpr uint8_t kVsplitEncodingWings = 4;
// 1.4: encoding 2 with the wings of encoding 4 (for batches whose placements the prediction
// does not help: flat parts, segment and lattice placement)
inline constexpr uint8_t kVsplitEncodingFrameWings = 5;
// 1.5: encoding 4 with the records of a round coded in groups of up to 4: the fronts (vs,
// wings, edge vector) of the group's records, then their placements and errors, so that a
// decoder predicts the group's placements together (proto/placement_predict.h).
inline constexpr uint8_t kVsplitEncodingGrouped = 6;
// Encodings 3, 4 and 6 predict placements; encodings 4 to 6 code canonical wings; encoding 6
// groups the records.
inline bool predicts_placements(uint8_t encoding) {
  return encoding == 3 || encoding == 4 || encoding == 6;
}
inline bool codes_canonical_wings(uint8_t encoding) { return encoding >= 4 && encoding <= 6; }
inline bool groups_placements(uint8_t encoding) { return encoding == 6; }

// "1.5".
std::string version_string(uint16_t major, uint16_t minor);
// The minor of "1.M" (this major, a dot, 1 to 5 decimal digits up to 65535), else nullopt. Not
// checked against kPmVersionMinor: callers decide what a newer minor means.
std::optional<uint16_t> parse_format_version(std::string_view text);

// The minor version that introduced VSPL encoding `encoding` (0 for raw), so the oldest
// decoder of major 1 that reads it; kPmVersionMinor + 1 for an id this version does not know.
inline uint16_t minor_of_vsplit_encoding(uint8_t encoding) {
  constexpr uint16_t kIntroduced[] = {0, 1, 2, 3, 4, 4, 5};
  return encoding < std::size(kIntroduced) ? kIntroduced[encoding] : kPmVersionMinor + 1;
}
// The coded encoding an encoder writing format 1.`minor` aims for (its fallbacks are older):
// 0 (raw only) for 1.0, then 1, 2, 3, 4, and 6 from 1.5 on.
inline uint8_t vsplit_encoding_for_minor(uint16_t minor) {
  return minor >= 5 ? kVsplitEncodingGrouped : uint8_t(minor);
}

// HEAD flags. Bits 0-15 are critical (a decoder refuses a set bit it does not know), bits
// 16-31 are informational (ignored when unknown). None is defined in 1.0.
inline constexpr uint32_t kCriticalFlagsMask = 0x0000FFFFu;
inline constexpr uint32_t kKnownFlags = 0;

// A chunk type is critical when its first letter is uppercase (an unknown critical chunk is an
// error), optional when lowercase (an unknown optional chunk is skipped).
constexpr bool is_critical_chunk(uint32_t type) {
  const uint8_t first = uint8_t(type);
  return first >= 'A' && first <= 'Z';
}

// True if all four bytes are ASCII letters, the only valid chunk type bytes.
bool is_valid_chunk_type(uint32_t type);

// The type as text for messages: "HEAD", or hex escapes for bytes that are not letters.
std::string chunk_type_name(uint32_t type);

// The decoded HEAD chunk.
struct PmHeader {
  uint16_t version_major = kPmVersionMajor;
  uint16_t version_minor = kPmVersionMinor;
  uint32_t flags = 0;
  Quantizer quantizer;  // bits, bbox origin and grid step
  uint32_t base_vertices = 0;
  uint32_t base_faces = 0;
  uint32_t vsplit_count = 0;
  uint32_t full_vertices = 0;    // base_vertices + vsplit_count
  uint32_t full_faces = 0;       // faces of the finest LOD
  uint32_t batch_count = 0;      // VSPL chunks in a complete stream
  uint32_t finest_checksum = 0;  // mesh_checksum() of the finest LOD (common/checksum.h)
  float base_error = 0;          // error of the base mesh (units of VertexSplit::error)
  float base_error_model = 0;
};

// The decoded VSPL chunk: vertex splits [first_index, first_index + vsplits.size()).
struct VsplitBatch {
  uint32_t first_index = 0;
  uint32_t vertices_after = 0;  // vertex count once the batch is applied
  uint32_t faces_after = 0;     // face count once the batch is applied
  float error_after = 0;        // error of the mesh after the batch (= last record's error)
  float error_model_after = 0;
  std::vector<VertexSplit> vsplits;
};

// --- Chunk framing (writers) ---------------------------------------------------------------

// Starts a chunk: writes type and a placeholder length. Returns the chunk's start offset.
size_t begin_chunk(ByteWriter& w, uint32_t type);
// Ends the chunk started at `start`: fills in the length and appends the CRC.
void end_chunk(ByteWriter& w, size_t start);

// --- Format-level checks -------------------------------------------------------------------
// Each returns ok or an error whose message says what is wrong but not where; decoders prefix
// the chunk and byte offset. They check counts, indices and ranges, not topology (LodMesh does
// that when it applies a split).

// Version (kUnsupported for another major), flags, quantizer, and consistency of the counts.
Status check_header(const PmHeader& h);

// Vertex and face counts equal the header's, positions in [0, 2^bits), indices < vertex count.
Status check_base_mesh(const QuantizedMesh& base, const PmHeader& h);

// Vertex split number `index` (global): vs < base_vertices + index, vl and vr likewise or
// kInvalidIndex, not both absent, all three distinct, positions on the grid, errors finite.
Status check_vsplit(const VertexSplit& s, uint32_t index, const PmHeader& h);

// The header encode_pm writes for pm (batch_count from the batch plan of encode options).
PmHeader make_header(const ProgressiveMesh& pm, uint32_t finest_checksum, uint32_t batch_count);

// All the checks above over an in-memory PM, i.e. whether encode_pm can write it and
// decode_pm will accept the result.
Status validate_pm(const ProgressiveMesh& pm);

}  // namespace pm
