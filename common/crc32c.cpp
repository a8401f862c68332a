#include "common/crc32c.h"

#include <array>
#include <bit>
#include <cstring>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define PM_CRC32C_X86 1
#include <nmmintrin.h>
#endif

namespace pm {
namespace {

constexpr uint32_t kPolyReflected = 0x82F63B78u;

// kTables[k][b] is the CRC contribution of byte b followed by k zero bytes, so eight bytes can
// be folded in with eight independent lookups (slice-by-8).
using Tables = std::array<std::array<uint32_t, 256>, 8>;

constexpr Tables make_tables() {
  Tables t{};
  for (uint32_t b = 0; b < 256; ++b) {
    uint32_t c = b;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ kPolyReflected : c >> 1;
    t[0][b] = c;
  }
  for (int k = 1; k < 8; ++k) {
    for (uint32_t b = 0; b < 256; ++b) t[k][b] = (t[k - 1][b] >> 8) ^ t[0][t[k - 1][b] & 0xFF];
  }
  return t;
}

constexpr Tables kTables = make_tables();

// Little-endian load whatever the host order.
inline uint64_t load_le64(const uint8_t* p) {
  uint64_t v;
  std::memcpy(&v, p, 8);
  if constexpr (std::endian::native == std::endian::big) {
    uint64_t r = 0;
    for (int i = 0; i < 8; ++i) r = (r << 8) | (v >> (8 * i) & 0xFF);
    v = r;
  }
  return v;
}

#if PM_CRC32C_X86
__attribute__((target("sse4.2"))) uint32_t extend_sse42(uint32_t crc, const uint8_t* data,
                                                        size_t size) {
  uint64_t c = ~crc;
  for (; size >= 8; size -= 8, data += 8) c = _mm_crc32_u64(c, load_le64(data));
  uint32_t c32 = uint32_t(c);
  for (; size > 0; --size, ++data) c32 = _mm_crc32_u8(c32, *data);
  return ~c32;
}
#endif

using ExtendFn = uint32_t (*)(uint32_t, const uint8_t*, size_t);

ExtendFn pick_implementation() {
#if PM_CRC32C_X86
  if (internal::crc32c_hardware_available()) return extend_sse42;
#endif
  return internal::crc32c_extend_portable;
}

}  // namespace

namespace internal {

uint32_t crc32c_extend_portable(uint32_t crc, const uint8_t* data, size_t size) {
  uint32_t c = ~crc;
  for (; size >= 8; size -= 8, data += 8) {
    const uint64_t w = load_le64(data) ^ c;
    c = kTables[7][w & 0xFF] ^ kTables[6][(w >> 8) & 0xFF] ^ kTables[5][(w >> 16) & 0xFF] ^
        kTables[4][(w >> 24) & 0xFF] ^ kTables[3][(w >> 32) & 0xFF] ^ kTables[2][(w >> 40) & 0xFF] ^
        kTables[1][(w >> 48) & 0xFF] ^ kTables[0][w >> 56];
  }
  for (; size > 0; --size, ++data) c = (c >> 8) ^ kTables[0][(c ^ *data) & 0xFF];
  return ~c;
}

bool crc32c_hardware_available() {
#if PM_CRC32C_X86
  static const bool available = [] {
    __builtin_cpu_init();
    return bool(__builtin_cpu_supports("sse4.2"));
  }();
  return available;
#else
  return false;
#endif
}

uint32_t crc32c_extend_hardware(uint32_t crc, const uint8_t* data, size_t size) {
#if PM_CRC32C_X86
  if (crc32c_hardware_available()) return extend_sse42(crc, data, size);
#endif
  return crc32c_extend_portable(crc, data, size);
}

}  // namespace internal

uint32_t crc32c_extend(uint32_t crc, const uint8_t* data, size_t size) {
  static const ExtendFn fn = pick_implementation();
  if (size == 0) return crc;
  return fn(crc, data, size);
}

uint32_t crc32c(const uint8_t* data, size_t size) { return crc32c_extend(0, data, size); }

}  // namespace pm
