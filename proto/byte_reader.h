// Bounds-checked little-endian reads from untrusted bytes. Every read returns a Status whose
// message says what was being read and at which byte offset of the stream, never reads past
// the end and never aborts (STYLE.md, "Error handling at boundaries").
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>

#include "common/status.h"

namespace pm {

class ByteReader {
 public:
  // Reads `size` bytes at `data`, which must outlive the reader. `base_offset` is the stream
  // offset of data[0]; it is only used in messages, so errors point into the whole file.
  ByteReader(const uint8_t* data, size_t size, uint64_t base_offset = 0)
      : data_(data), size_(size), base_offset_(base_offset) {}

  Status read_u8(uint8_t* out, const char* what) { return read_le(out, what); }
  Status read_u16(uint16_t* out, const char* what) { return read_le(out, what); }
  Status read_u32(uint32_t* out, const char* what) { return read_le(out, what); }
  Status read_u64(uint64_t* out, const char* what) { return read_le(out, what); }
  Status read_i32(int32_t* out, const char* what) { return read_le(out, what); }

  Status read_f32(float* out, const char* what) {
    uint32_t bits;
    PM_RETURN_IF_ERROR(read_u32(&bits, what));
    *out = std::bit_cast<float>(bits);
    return Status::ok();
  }
  Status read_f64(double* out, const char* what) {
    uint64_t bits;
    PM_RETURN_IF_ERROR(read_u64(&bits, what));
    *out = std::bit_cast<double>(bits);
    return Status::ok();
  }

  // Copies n bytes to out.
  Status read_bytes(uint8_t* out, size_t n, const char* what) {
    PM_RETURN_IF_ERROR(require(n, what));
    if (n > 0) std::memcpy(out, data_ + pos_, n);
    pos_ += n;
    return Status::ok();
  }

  Status skip(size_t n, const char* what) {
    PM_RETURN_IF_ERROR(require(n, what));
    pos_ += n;
    return Status::ok();
  }

  // Succeeds if `count` items of `item_size` bytes each fit in the bytes left. Call it before
  // allocating anything sized by an untrusted count. Does not move the read position.
  Status check_count(uint64_t count, size_t item_size, const char* what) const {
    if (item_size != 0 && count > remaining() / item_size) {
      return Status::truncated(std::string(what) + " at byte " + std::to_string(offset()) + ": " +
                               std::to_string(count) + " items of " + std::to_string(item_size) +
                               " bytes do not fit in the " + std::to_string(remaining()) +
                               " bytes left");
    }
    return Status::ok();
  }

  size_t remaining() const { return size_ - pos_; }
  size_t position() const { return pos_; }                 // relative to data
  uint64_t offset() const { return base_offset_ + pos_; }  // in the whole stream
  const uint8_t* current() const { return data_ + pos_; }

 private:
  Status require(size_t n, const char* what) const {
    if (remaining() < n) {
      return Status::truncated(std::string(what) + " at byte " + std::to_string(offset()) +
                               " needs " + std::to_string(n) + " bytes, " +
                               std::to_string(remaining()) + " left");
    }
    return Status::ok();
  }

  template <typename T>
  Status read_le(T* out, const char* what) {
    PM_RETURN_IF_ERROR(require(sizeof(T), what));
    // Assemble from bytes so the result does not depend on the host byte order.
    std::make_unsigned_t<T> v = 0;
    for (size_t i = sizeof(T); i-- > 0;) v = std::make_unsigned_t<T>((v << 8) | data_[pos_ + i]);
    *out = T(v);
    pos_ += sizeof(T);
    return Status::ok();
  }

  const uint8_t* data_;
  size_t size_;
  uint64_t base_offset_;
  size_t pos_ = 0;
};

// Reads a little-endian u32 from 4 bytes the caller has already bounds-checked.
inline uint32_t load_u32_le(const uint8_t* p) {
  return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}

}  // namespace pm
