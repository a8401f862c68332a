// Adaptive binary range coder (the LZMA "rc" construction: 32-bit range, 11-bit probabilities,
// adaptation shift 5, carry propagation through a cached byte) and the binarizations the coded
// vertex-split encoding builds on. proto/PROTOCOL.md section 3.6 specifies every step exactly;
// keep the two in sync.
//
// The encoder writes N + 5 bytes for N renormalizations and the decoder reads exactly as many,
// so a decoder checks that it consumed its payload exactly: reading past the end yields zeros
// and sets overrun(), never touches memory outside the buffer.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace pm {

inline constexpr int kProbBits = 11;
inline constexpr uint16_t kProbOne = 1u << kProbBits;  // probabilities are of a 0 bit, in 1/2048
inline constexpr int kProbShift = 5;
inline constexpr uint32_t kRangeTop = 1u << 24;
inline constexpr uint32_t kRangeCoderFlushBytes = 5;

// One adaptive binary context.
struct BitModel {
  uint16_t p = kProbOne / 2;
};

class RangeEncoder {
 public:
  explicit RangeEncoder(std::vector<uint8_t>* out) : out_(out) {}

  // While set, every coded bit adds its ideal cost in bits (-log2 of its probability) to *sink:
  // how the benchmark splits a stream's size by field.
  void set_cost_sink(double* sink) { sink_ = sink; }

  void encode(BitModel& m, uint32_t bit) {
    if (sink_ != nullptr) *sink_ -= std::log2((bit ? kProbOne - m.p : m.p) / double(kProbOne));
    const uint32_t bound = (range_ >> kProbBits) * m.p;
    if (bit == 0) {
      range_ = bound;
      m.p = uint16_t(m.p + ((kProbOne - m.p) >> kProbShift));
    } else {
      low_ += bound;
      range_ -= bound;
      m.p = uint16_t(m.p - (m.p >> kProbShift));
    }
    normalize();
  }

  // A bit with fixed probability 1/2 (no context).
  void encode_direct(uint32_t bit) {
    if (sink_ != nullptr) *sink_ += 1;
    range_ >>= 1;
    if (bit != 0) low_ += range_;
    normalize();
  }

  void flush() {
    for (uint32_t i = 0; i < kRangeCoderFlushBytes; ++i) shift_low();
  }

 private:
  void normalize() {
    while (range_ < kRangeTop) {
      range_ <<= 8;
      shift_low();
    }
  }
  // Emits the top byte of low, holding back 0xFF bytes until a carry into them is settled.
  void shift_low() {
    if (uint32_t(low_) < 0xFF000000u || (low_ >> 32) != 0) {
      const uint8_t carry = uint8_t(low_ >> 32);
      uint8_t temp = cache_;
      do {
        out_->push_back(uint8_t(temp + carry));
        temp = 0xFF;
      } while (--cache_size_ != 0);
      cache_ = uint8_t(uint32_t(low_) >> 24);
    }
    ++cache_size_;
    low_ = uint64_t(uint32_t(low_) << 8);
  }

  std::vector<uint8_t>* out_;
  double* sink_ = nullptr;
  uint64_t low_ = 0;
  uint32_t range_ = 0xFFFFFFFFu;
  uint8_t cache_ = 0;
  uint64_t cache_size_ = 1;
};

class RangeDecoder {
 public:
  // Reads [data, data + size); data must outlive the decoder. The first byte an encoder writes
  // is always 0: init_ok() is false if it is not (or if fewer than 5 bytes are there).
  RangeDecoder(const uint8_t* data, size_t size) : data_(data), size_(size) {
    init_ok_ = size >= kRangeCoderFlushBytes && data[0] == 0;
    for (uint32_t i = 0; i < kRangeCoderFlushBytes; ++i) code_ = (code_ << 8) | next_byte();
    if (code_ == 0xFFFFFFFFu) init_ok_ = false;
  }

  // The decoder's functions are always inlined: a call that takes the decoder's address makes
  // the compiler keep its state in memory (a store and a load per bit) in the whole caller.
  // The bit decoders normalize with one `if`, not a loop: range >= 2^24 before a bit and
  // probabilities stay in [31, 2017] (the adaptation cannot leave that interval), so after a
  // context bit range >= 2^13 * 31 and after a direct bit >= 2^23; one byte brings either back
  // above 2^24. (The same bytes are read as with the loop of PROTOCOL.md 3.6.1.)
  [[gnu::always_inline]] uint32_t decode(BitModel& m) {
    const uint32_t p = m.p;
    const uint32_t bound = (range_ >> kProbBits) * p;
    uint32_t bit;
    if (code_ < bound) {
      range_ = bound;
      m.p = uint16_t(p + ((kProbOne - p) >> kProbShift));
      bit = 0;
    } else {
      code_ -= bound;
      range_ -= bound;
      m.p = uint16_t(p - (p >> kProbShift));
      bit = 1;
    }
    normalize_once();
    return bit;
  }

  // Without a branch on the bit (it is as likely 0 as 1, so a branch would be mispredicted
  // half the time); exactly PROTOCOL.md's comparison, also for a corrupt stream.
  [[gnu::always_inline]] uint32_t decode_direct() {
    range_ >>= 1;
    const uint32_t bit = code_ >= range_ ? 1u : 0u;
    code_ -= range_ & (0u - bit);
    normalize_once();
    return bit;
  }

  // `count` direct bits, the first one the most significant (count <= 32).
  [[gnu::always_inline]] uint32_t decode_direct_bits(int count) {
    uint32_t value = 0;
    for (int i = 0; i < count; ++i) value = (value << 1) | decode_direct();
    return value;
  }

  bool init_ok() const { return init_ok_; }
  bool overrun() const { return overrun_; }
  size_t position() const { return pos_; }
  // True when every byte was read and none past the end: the payload was consumed exactly.
  bool consumed_exactly() const { return !overrun_ && pos_ == size_; }

 private:
  [[gnu::always_inline]] uint8_t next_byte() {
    if (pos_ < size_) [[likely]] return data_[pos_++];
    overrun_ = true;
    return 0;
  }
  [[gnu::always_inline]] void normalize_once() {
    if (range_ < kRangeTop) {
      range_ <<= 8;
      code_ = (code_ << 8) | next_byte();
    }
  }

  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  uint32_t code_ = 0;
  uint32_t range_ = 0xFFFFFFFFu;
  bool init_ok_ = false;
  bool overrun_ = false;
};

// --- Binarizations ---------------------------------------------------------------------------

// Unsigned integers u in [0, 2^kMaxExponent) as Elias-gamma of n = u + 1: the exponent
// e = floor(log2 n) in unary (bit i coded with exp[i]: 1 = "more"), then the e bits of n below
// its leading one, most significant first: the first with mant[e], the others direct.
inline constexpr int kMaxExponent = 40;

struct UIntModel {
  BitModel exp[kMaxExponent];
  BitModel mant[kMaxExponent];
};

// Signed integers: a zero flag, then a sign (1 = negative), then |v| - 1 as an unsigned.
struct SIntModel {
  BitModel zero;
  BitModel sign;
  UIntModel magnitude;
};

inline int bit_length(uint64_t n) { return n == 0 ? 0 : 64 - __builtin_clzll(n); }

// u < 2^kMaxExponent - 1 (the caller guarantees it).
inline void encode_uint(RangeEncoder& rc, UIntModel& m, uint64_t u) {
  const uint64_t n = u + 1;
  const int e = bit_length(n) - 1;
  for (int i = 0; i < e; ++i) rc.encode(m.exp[i], 1);
  if (e < kMaxExponent - 1) rc.encode(m.exp[e], 0);
  for (int i = e - 1; i >= 0; --i) {
    const uint32_t bit = uint32_t(n >> i) & 1;
    if (i == e - 1) {
      rc.encode(m.mant[e], bit);
    } else {
      rc.encode_direct(bit);
    }
  }
}

[[gnu::always_inline]] inline uint64_t decode_uint(RangeDecoder& rc, UIntModel& m) {
  int e = 0;
  while (e < kMaxExponent - 1 && rc.decode(m.exp[e]) != 0) ++e;
  if (e == 0) return 0;
  // The leading one, the bit below it with mant[e], then e - 1 direct bits.
  uint64_t n = 2 | rc.decode(m.mant[e]);
  int rest = e - 1;
  if (rest > 32) {
    n = (n << (rest - 32)) | rc.decode_direct_bits(rest - 32);
    rest = 32;
  }
  n = (n << rest) | rc.decode_direct_bits(rest);
  return n - 1;
}

inline void encode_sint(RangeEncoder& rc, SIntModel& m, int64_t v) {
  rc.encode(m.zero, v == 0 ? 0 : 1);
  if (v == 0) return;
  rc.encode(m.sign, v < 0 ? 1 : 0);
  encode_uint(rc, m.magnitude, uint64_t(v < 0 ? -v : v) - 1);
}

[[gnu::always_inline]] inline int64_t decode_sint(RangeDecoder& rc, SIntModel& m) {
  if (rc.decode(m.zero) == 0) return 0;
  const bool negative = rc.decode(m.sign) != 0;
  const int64_t magnitude = int64_t(decode_uint(rc, m.magnitude)) + 1;
  return negative ? -magnitude : magnitude;
}

// An index in [0, size) as bit_length(size - 1) bits, most significant first, each coded with
// the context of its node in the binary tree (node 1 is the root, a bit b from node k leads to
// node 2k + b). Tables cover sizes up to kMaxTreeSize; larger sizes use direct bits. The
// decoder can produce values >= size when size is not a power of two: the caller checks.
inline constexpr uint32_t kMaxTreeSize = 32;

struct IndexTreeModel {
  BitModel node[kMaxTreeSize + 1][2 * kMaxTreeSize];  // [size][node]
};

inline void encode_index(RangeEncoder& rc, IndexTreeModel& m, uint32_t size, uint32_t value) {
  const int bits = bit_length(size - 1);
  uint32_t node = 1;
  for (int i = bits - 1; i >= 0; --i) {
    const uint32_t bit = (value >> i) & 1;
    if (size <= kMaxTreeSize) {
      rc.encode(m.node[size][node], bit);
    } else {
      rc.encode_direct(bit);
    }
    node = 2 * node + bit;
  }
}

[[gnu::always_inline]] inline uint32_t decode_index(RangeDecoder& rc, IndexTreeModel& m, uint32_t size) {
  const int bits = bit_length(size - 1);
  if (size > kMaxTreeSize) return rc.decode_direct_bits(bits);
  // The node after the bits is 2^bits + value: the leading one marks the depth.
  BitModel* tree = m.node[size];
  uint32_t node = 1;
  for (int i = 0; i < bits; ++i) node = 2 * node + rc.decode(tree[node]);
  return node - (uint32_t(1) << bits);
}

}  // namespace pm
