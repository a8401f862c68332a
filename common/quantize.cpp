#include "common/quantize.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace pm {

int32_t Quantizer::to_grid(double v, int axis) const {
  const double g = std::round((v - origin[axis]) / step);
  return int32_t(std::clamp(g, 0.0, double(max_value())));
}

Result<Quantizer> fit_quantizer(const Mesh& mesh, int bits) {
  if (bits < kMinQuantBits || bits > kMaxQuantBits) {
    return Status::invalid_argument("quantization bits must be in [" + std::to_string(kMinQuantBits) +
                                    ", " + std::to_string(kMaxQuantBits) + "], got " +
                                    std::to_string(bits));
  }
  if (mesh.vertex_count() == 0) return Status::invalid_argument("mesh has no vertices");
  std::array<double, 3> lo, hi;
  lo.fill(std::numeric_limits<double>::max());
  hi.fill(std::numeric_limits<double>::lowest());
  for (uint32_t v = 0; v < mesh.vertex_count(); ++v) {
    for (int a = 0; a < 3; ++a) {
      const double x = mesh.positions[3 * v + a];
      if (!std::isfinite(x)) {
        return Status::invalid_argument("vertex " + std::to_string(v) +
                                        " has a non-finite coordinate");
      }
      lo[a] = std::min(lo[a], x);
      hi[a] = std::max(hi[a], x);
    }
  }
  Quantizer q;
  q.bits = bits;
  q.origin = lo;
  const double extent = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
  // A single point (or a flat box) still gets a valid, positive step.
  q.step = extent > 0 ? extent / q.max_value() : 1.0;
  return q;
}

QuantizedMesh quantize(const Mesh& mesh, const Quantizer& q) {
  QuantizedMesh out;
  out.positions.resize(mesh.positions.size());
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    out.positions[i] = q.to_grid(mesh.positions[i], int(i % 3));
  }
  out.indices = mesh.indices;
  return out;
}

Mesh dequantize(QuantizedMesh mesh, const Quantizer& q) {
  Mesh out;
  const std::vector<int32_t>& grid = mesh.positions;
  out.positions.resize(grid.size());
  for (size_t i = 0; i + 2 < grid.size(); i += 3) {
    for (int a = 0; a < 3; ++a) {
      out.positions[i + size_t(a)] = float(q.to_model(grid[i + size_t(a)], a));
    }
  }
  out.indices = std::move(mesh.indices);
  return out;
}

}  // namespace pm
