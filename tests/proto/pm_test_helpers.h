// Hand-made progressive meshes and byte surgery on .pm streams, for the proto tests.
// (Kept here rather than in tests/test_meshes.h while the PM builder is being written.)
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "common/crc32c.h"
#include "common/pm.h"
#include "proto/byte_reader.h"
#include "proto/byte_writer.h"
#include "proto/pm_format.h"

namespace pm::test {

// The cases a test suite builds once (in SetUpTestSuite) and its tests look up by name.
template <class Case>
class SuiteCases {
 public:
  void add(Case c) { cases_.push_back(std::move(c)); }
  auto begin() const { return cases_.begin(); }
  auto end() const { return cases_.end(); }
  // The case named `name` (it has a member `name`); a test failure if there is none.
  const Case& find(const std::string& name) const {
    for (const Case& c : cases_) {
      if (c.name == name) return c;
    }
    ADD_FAILURE() << "no case " << name;
    return cases_.front();
  }

 private:
  std::vector<Case> cases_;
};

// The tetrahedron on a 10-bit grid, faces oriented outwards.
inline QuantizedMesh grid_tetrahedron() {
  QuantizedMesh m;
  m.positions = {0, 0, 0, 1023, 0, 0, 0, 1023, 0, 0, 0, 1023};
  m.indices = {0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2};
  return m;
}

// A PM with `vsplits` records that are valid for the format (indices in range, distinct,
// positions on the grid, errors decreasing) but not geometrically: vl need not be next to vs.
inline ProgressiveMesh format_valid_pm(uint32_t vsplits, uint32_t seed = 1) {
  ProgressiveMesh pm;
  pm.quantizer.bits = 10;
  pm.quantizer.origin = {-1.5, 0.25, 3.0};
  pm.quantizer.step = 1.0 / 1023;
  pm.base = grid_tetrahedron();
  pm.base_error = 1000.5f;
  pm.base_error_model = 0.125f;
  std::mt19937 rng(seed);
  for (uint32_t i = 0; i < vsplits; ++i) {
    const uint32_t n = pm.base_vertices() + i;
    VertexSplit s;
    s.vs = rng() % n;
    do s.vl = rng() % n;
    while (s.vl == s.vs);
    do s.vr = rng() % n;
    while (s.vr == s.vs || s.vr == s.vl);
    // Every fifth split is on a boundary, alternating the missing side.
    if (i % 5 == 3) s.vl = kInvalidIndex;
    if (i % 5 == 4) s.vr = kInvalidIndex;
    for (int a = 0; a < 3; ++a) {
      s.vs_position[a] = int32_t(rng() % 1024);
      s.vt_position[a] = int32_t(rng() % 1024);
    }
    s.error = 900.0f - float(i);
    s.error_model = 0.1f - 0.001f * float(i);
    pm.vsplits.push_back(s);
  }
  return pm;
}

// A geometrically valid PM: the tetrahedron and one split of vertex 0 (vl = 1, vr = 2) that
// moves face (0, 2, 1) to the new vertex 4. The finest mesh is closed with 5 vertices, 6 faces.
inline ProgressiveMesh tetrahedron_pm() {
  ProgressiveMesh pm;
  pm.quantizer.bits = 10;
  pm.base = grid_tetrahedron();
  VertexSplit s;
  s.vs = 0;
  s.vl = 1;
  s.vr = 2;
  s.vs_position = {0, 0, 0};
  s.vt_position = {300, 300, 0};
  s.error = 2.0f;
  s.error_model = 0.01f;
  pm.base_error = 3.0f;
  pm.base_error_model = 0.02f;
  pm.vsplits.push_back(s);
  return pm;
}

struct RawChunk {
  uint32_t type;
  size_t offset;    // of the type field
  uint32_t length;  // payload bytes
  size_t payload() const { return offset + kChunkPrefixSize; }
  size_t end() const { return offset + kChunkOverhead + length; }
};

// Walks the framing of a well-formed stream without the decoder (so tests do not trust it).
inline std::vector<RawChunk> walk_chunks(const std::vector<uint8_t>& bytes) {
  std::vector<RawChunk> chunks;
  for (size_t at = kPmSignature.size(); at + kChunkOverhead <= bytes.size();) {
    RawChunk c{load_u32_le(&bytes[at]), at, load_u32_le(&bytes[at + 4])};
    chunks.push_back(c);
    at = c.end();
  }
  return chunks;
}

inline void put_u32(std::vector<uint8_t>& bytes, size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) bytes[at + i] = uint8_t(v >> (8 * i));
}

// Recomputes the CRC of the chunk at `chunk_offset` after its type or payload was edited.
inline void fix_crc(std::vector<uint8_t>& bytes, size_t chunk_offset) {
  const uint32_t length = load_u32_le(&bytes[chunk_offset + 4]);
  put_u32(bytes, chunk_offset + kChunkPrefixSize + length,
          crc32c(&bytes[chunk_offset], kChunkPrefixSize + length));
}

// A framed chunk with a correct CRC.
inline std::vector<uint8_t> make_chunk(uint32_t type, const std::vector<uint8_t>& payload) {
  std::vector<uint8_t> out;
  ByteWriter w(&out);
  const size_t start = begin_chunk(w, type);
  w.write_bytes(payload.data(), payload.size());
  end_chunk(w, start);
  return out;
}

inline void insert_at(std::vector<uint8_t>& bytes, size_t at, const std::vector<uint8_t>& more) {
  bytes.insert(bytes.begin() + std::ptrdiff_t(at), more.begin(), more.end());
}

}  // namespace pm::test
