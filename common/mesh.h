// In-memory triangle meshes: struct of arrays, 32-bit indices.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace pm {

inline constexpr uint32_t kInvalidIndex = UINT32_MAX;

// A triangle mesh with float positions, as read from a file.
struct Mesh {
  std::vector<float> positions;   // 3 per vertex
  std::vector<uint32_t> indices;  // 3 per triangle, counter-clockwise seen from outside
  // What the file held besides positions and faces, which pmstream does not keep ("normals",
  // "texture coordinates", "colors", "materials", "vertex property 'quality'", ...), sorted,
  // each once: read_mesh fills it so that the build summary can say what was left out.
  std::vector<std::string> ignored;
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
