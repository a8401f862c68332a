// Little-endian writes appended to a std::vector<uint8_t>. Writing cannot fail (short of
// running out of memory), so the functions return nothing.
#pragma once

#include <bit>
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <vector>

namespace pm {

class ByteWriter {
 public:
  // Appends to *out, which must outlive the writer; bytes already in it are kept.
  explicit ByteWriter(std::vector<uint8_t>* out) : out_(out) {}

  void write_u8(uint8_t v) { out_->push_back(v); }
  void write_u16(uint16_t v) { write_le(v); }
  void write_u32(uint32_t v) { write_le(v); }
  void write_u64(uint64_t v) { write_le(v); }
  void write_i32(int32_t v) { write_le(uint32_t(v)); }
  void write_f32(float v) { write_le(std::bit_cast<uint32_t>(v)); }
  void write_f64(double v) { write_le(std::bit_cast<uint64_t>(v)); }
  void write_bytes(const uint8_t* data, size_t n) { out_->insert(out_->end(), data, data + n); }
  void write_zeros(size_t n) { out_->insert(out_->end(), n, 0); }

  // Overwrites 4 bytes already written at `pos` (e.g. a length known only later).
  void patch_u32(size_t pos, uint32_t v) {
    assert(pos + 4 <= out_->size());
    for (int i = 0; i < 4; ++i) (*out_)[pos + i] = uint8_t(v >> (8 * i));
  }

  void reserve_more(size_t n) { out_->reserve(out_->size() + n); }
  size_t size() const { return out_->size(); }
  std::vector<uint8_t>& bytes() { return *out_; }

 private:
  template <typename T>
  void write_le(T v) {
    static_assert(std::is_unsigned_v<T>);
    for (size_t i = 0; i < sizeof(T); ++i) out_->push_back(uint8_t(v >> (8 * i)));
  }

  std::vector<uint8_t>* out_;
};

}  // namespace pm
