// Damage that checksums cannot catch, for tests of what a decoder or a server checks beyond
// them: chunks changed in place and signed again with a right CRC.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <optional>
#include <vector>

#include "common/crc32c.h"
#include "common/lod_mesh.h"
#include "common/pm.h"
#include "proto/pm_format.h"

namespace pm::test {

inline uint32_t read_u32_le(const std::vector<uint8_t>& b, size_t at) {
  return uint32_t(b[at]) | uint32_t(b[at + 1]) << 8 | uint32_t(b[at + 2]) << 16 |
         uint32_t(b[at + 3]) << 24;
}

inline void write_u32_le(std::vector<uint8_t>& b, size_t at, uint32_t v) {
  for (int k = 0; k < 4; ++k) b[at + k] = uint8_t(v >> (8 * k));
}

// Writes the CRC of the chunk at `chunk` again (after its bytes were changed).
inline void resign_chunk(std::vector<uint8_t>& b, size_t chunk) {
  const uint32_t length = read_u32_le(b, chunk + 4);
  write_u32_le(b, chunk + 8 + length, crc32c(b.data() + chunk, 8 + length));
}

struct BrokenSplit {
  size_t chunk = 0;    // stream offset of the VSPL chunk changed
  uint32_t split = 0;  // the index of the split that no longer applies (its first record)
  QuantizedMesh before;  // the mesh before that split
};

// In a stream of raw VSPL chunks (`bytes`, encoded from `pm`), makes the first record of the last
// VSPL chunk name as vl a vertex that shares no face with its vs: every index stays in range
// and every CRC right, so only a decoder that applies the split finds it wrong. Nullopt if the
// stream has no raw VSPL chunk or vs is beside every vertex.
inline std::optional<BrokenSplit> break_last_raw_split(std::vector<uint8_t>& bytes,
                                                       const ProgressiveMesh& pm) {
  BrokenSplit out;
  for (size_t at = kPmSignature.size(); at + 8 <= bytes.size(); at += 12 + read_u32_le(bytes, at + 4)) {
    if (std::memcmp(&bytes[at], "VSPL", 4) == 0) out.chunk = at;
  }
  if (out.chunk == 0 || bytes[out.chunk + 8 + 24] != kVsplitEncodingRaw) return std::nullopt;
  const size_t record = out.chunk + 8 + 28;
  out.split = read_u32_le(bytes, out.chunk + 8);
  const uint32_t vs = read_u32_le(bytes, record);
  Result<QuantizedMesh> before = extract_lod(pm, out.split);
  if (!before) return std::nullopt;
  out.before = std::move(*before);
  std::vector<bool> ring(out.before.vertex_count(), false);
  for (size_t f = 0; f < out.before.indices.size(); f += 3) {
    const uint32_t* c = &out.before.indices[f];
    if (c[0] == vs || c[1] == vs || c[2] == vs) ring[c[0]] = ring[c[1]] = ring[c[2]] = true;
  }
  const auto away = std::find(ring.begin(), ring.end(), false);
  if (away == ring.end()) return std::nullopt;
  write_u32_le(bytes, record + 4, uint32_t(away - ring.begin()));
  resign_chunk(bytes, out.chunk);
  return out;
}

}  // namespace pm::test
