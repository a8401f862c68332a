// CRC-32C (Castagnoli, polynomial 0x1EDC6F41, reflected 0x82F63B78), as in iSCSI (RFC 3720),
// ext4 and SCTP: initial value 0xFFFFFFFF, input and output reflected, final XOR 0xFFFFFFFF.
// crc32c("123456789") == 0xE3069283.
//
// Uses the SSE4.2 `crc32` instruction when the CPU has it (checked once, at run time) and a
// portable slice-by-8 table otherwise. Both give the same result on every input.
#pragma once

#include <cstddef>
#include <cstdint>

namespace pm {

// CRC-32C of `size` bytes at `data` (data may be null when size is 0).
uint32_t crc32c(const uint8_t* data, size_t size);

// Continues a CRC: crc32c_extend(crc32c(a), b) == crc32c(a followed by b), and
// crc32c_extend(0, b) == crc32c(b). Lets a caller checksum data that is not contiguous.
uint32_t crc32c_extend(uint32_t crc, const uint8_t* data, size_t size);

namespace internal {
// The two implementations behind crc32c_extend, exposed so tests can compare them.
uint32_t crc32c_extend_portable(uint32_t crc, const uint8_t* data, size_t size);
// Requires crc32c_hardware_available(); otherwise returns the portable result.
uint32_t crc32c_extend_hardware(uint32_t crc, const uint8_t* data, size_t size);
bool crc32c_hardware_available();
}  // namespace internal

}  // namespace pm
