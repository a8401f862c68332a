// Quantization of positions to an integer grid of B bits over the bounding box.
// Every later stage works on that grid, so the finest LOD reproduces the quantized input exactly.
#pragma once

#include <array>
#include <cstdint>

#include "common/mesh.h"
#include "common/status.h"

namespace pm {

inline constexpr int kMinQuantBits = 8;
inline constexpr int kMaxQuantBits = 24;
inline constexpr int kDefaultQuantBits = 14;

// Maps model coordinates to grid coordinates and back. The grid is cubic (one step size for all
// axes, set by the longest side of the box) so that distances stay isotropic.
struct Quantizer {
  int bits = kDefaultQuantBits;
  std::array<double, 3> origin{0, 0, 0};  // bounding-box minimum
  double step = 1.0;                      // model units per grid step

  int32_t max_value() const { return (int32_t(1) << bits) - 1; }
  int32_t to_grid(double v, int axis) const;
  double to_model(int32_t g, int axis) const { return origin[axis] + g * step; }
};

// Fits a quantizer to the bounding box of the positions. Fails on an empty mesh, on NaN or
// infinite coordinates, and on bits outside [kMinQuantBits, kMaxQuantBits].
Result<Quantizer> fit_quantizer(const Mesh& mesh, int bits);

// Quantizes every position (faces are copied as they are).
QuantizedMesh quantize(const Mesh& mesh, const Quantizer& q);

// Converts grid positions back to model units. By value: a caller that moves its mesh in gives
// the faces over instead of having them copied (a million faces: 12 MB less to copy and fault in).
Mesh dequantize(QuantizedMesh mesh, const Quantizer& q);

}  // namespace pm
