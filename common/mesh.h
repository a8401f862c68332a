// In-memory triangle meshes: struct of arrays, 32-bit indices.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace pm {

inline constexpr uint32_t kInvalidIndex = UINT32_MAX;

// A triangle mesh with float positions, as read from a file.
struct Mesh {
  std::vector<float> positions;   // 3 per vertex
  std::vector<uint32_t> indices;  // 3 per triangle, counter-clockwise seen from outside
  uint32_t vertex_count() const { return uint32_t(positions.size() / 3); }
  uint32_t face_count() const { return uint32_t(indices.size() / 3); }
};

// A triangle mesh on the integer grid of a Quantizer (see quantize.h).
struct QuantizedMesh {
  std::vector<int32_t> positions;  // 3 per vertex, each in [0, 2^bits - 1]
  std::vector<uint32_t> indices;   // 3 per triangle
  uint32_t vertex_count() const { return uint32_t(positions.size() / 3); }
  uint32_t face_count() const { return uint32_t(indices.size() / 3); }
};

using Int3 = std::array<int32_t, 3>;

}  // namespace pm
