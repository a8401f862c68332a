// Tests common/crc32c.* (here because it exists for the .pm framing).
#include "common/crc32c.h"

#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <string>
#include <vector>

namespace pm {
namespace {

using ExtendFn = uint32_t (*)(uint32_t, const uint8_t*, size_t);

uint32_t crc_with(ExtendFn fn, const std::vector<uint8_t>& v) { return fn(0, v.data(), v.size()); }

std::vector<uint8_t> bytes_of(const std::string& s) { return {s.begin(), s.end()}; }

// Check values from RFC 3720 (iSCSI), appendix B.4, and the usual "123456789" check.
void expect_known_vectors(ExtendFn fn) {
  EXPECT_EQ(crc_with(fn, {}), 0u);
  EXPECT_EQ(crc_with(fn, bytes_of("123456789")), 0xE3069283u);
  EXPECT_EQ(crc_with(fn, std::vector<uint8_t>(32, 0x00)), 0x8A9136AAu);
  EXPECT_EQ(crc_with(fn, std::vector<uint8_t>(32, 0xFF)), 0x62A8AB43u);
  std::vector<uint8_t> up(32), down(32);
  for (int i = 0; i < 32; ++i) {
    up[i] = uint8_t(i);
    down[i] = uint8_t(31 - i);
  }
  EXPECT_EQ(crc_with(fn, up), 0x46DD794Eu);
  EXPECT_EQ(crc_with(fn, down), 0x113FDB5Cu);
}

TEST(Crc32cTest, PortableMatchesKnownVectors) {
  expect_known_vectors(internal::crc32c_extend_portable);
}

TEST(Crc32cTest, HardwareMatchesKnownVectors) {
  if (!internal::crc32c_hardware_available()) GTEST_SKIP() << "no SSE4.2 on this CPU";
  expect_known_vectors(internal::crc32c_extend_hardware);
}

TEST(Crc32cTest, DispatchedMatchesKnownVectors) { expect_known_vectors(crc32c_extend); }

TEST(Crc32cTest, WholeBufferFunctionMatches) {
  const std::string s = "123456789";
  EXPECT_EQ(crc32c(reinterpret_cast<const uint8_t*>(s.data()), s.size()), 0xE3069283u);
  EXPECT_EQ(crc32c(nullptr, 0), 0u);
}

TEST(Crc32cTest, ImplementationsAgreeOnEveryLengthAndAlignment) {
  std::mt19937 rng(7);
  std::vector<uint8_t> buf(600);
  for (uint8_t& b : buf) b = uint8_t(rng());
  for (size_t start = 0; start < 9; ++start) {
    for (size_t len = 0; start + len <= 300; ++len) {
      const uint32_t portable = internal::crc32c_extend_portable(0, &buf[start], len);
      ASSERT_EQ(internal::crc32c_extend_hardware(0, &buf[start], len), portable)
          << start << " " << len;
      ASSERT_EQ(crc32c(&buf[start], len), portable) << start << " " << len;
    }
  }
}

TEST(Crc32cTest, ExtendEqualsCrcOfConcatenation) {
  const std::string s = "The quick brown fox jumps over the lazy dog, twice over.";
  const auto* p = reinterpret_cast<const uint8_t*>(s.data());
  const uint32_t whole = crc32c(p, s.size());
  for (size_t cut = 0; cut <= s.size(); ++cut) {
    EXPECT_EQ(crc32c_extend(crc32c(p, cut), p + cut, s.size() - cut), whole) << cut;
    EXPECT_EQ(internal::crc32c_extend_portable(internal::crc32c_extend_portable(0, p, cut), p + cut,
                                               s.size() - cut),
              whole);
  }
}

}  // namespace
}  // namespace pm
