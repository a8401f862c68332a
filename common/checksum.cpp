#include "common/checksum.h"

#include <bit>
#include <cstring>

#include "common/crc32c.h"
#include "common/lod_mesh.h"

namespace pm {
namespace {

// Extends crc with 32-bit words in little-endian order.
template <typename T>
uint32_t extend_words_le(uint32_t crc, const std::vector<T>& words) {
  static_assert(sizeof(T) == 4);
  if constexpr (std::endian::native == std::endian::little) {
    return crc32c_extend(crc, reinterpret_cast<const uint8_t*>(words.data()), words.size() * 4);
  } else {
    // Byte-swap through a small buffer rather than copying the whole array.
    uint8_t buf[4096];
    size_t n = 0;
    for (T w : words) {
      uint32_t u;
      std::memcpy(&u, &w, 4);
      for (int b = 0; b < 4; ++b) buf[n++] = uint8_t(u >> (8 * b));
      if (n == sizeof(buf)) {
        crc = crc32c_extend(crc, buf, n);
        n = 0;
      }
    }
    return crc32c_extend(crc, buf, n);
  }
}

}  // namespace

uint32_t mesh_checksum(const QuantizedMesh& mesh) {
  uint32_t crc = extend_words_le(0, mesh.positions);
  return extend_words_le(crc, mesh.indices);
}

Result<uint32_t> finest_lod_checksum(const ProgressiveMesh& pm) {
  PM_ASSIGN_OR_RETURN(QuantizedMesh finest, extract_lod(pm, pm.vsplits.size()));
  return mesh_checksum(finest);
}

}  // namespace pm
