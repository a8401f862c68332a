#include "proto/byte_reader.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "proto/byte_writer.h"

namespace pm {
namespace {

TEST(ByteReaderTest, ReadsWhatTheWriterWrote) {
  std::vector<uint8_t> bytes;
  ByteWriter w(&bytes);
  w.write_u8(0xAB);
  w.write_u16(0x1234);
  w.write_u32(0xDEADBEEF);
  w.write_u64(0x0102030405060708ull);
  w.write_i32(-5);
  w.write_f32(1.5f);
  w.write_f64(-0.1);
  w.write_zeros(2);
  ASSERT_EQ(bytes.size(), 1u + 2 + 4 + 8 + 4 + 4 + 8 + 2);
  // Little-endian on the wire whatever the host.
  EXPECT_EQ(bytes[1], 0x34);
  EXPECT_EQ(bytes[2], 0x12);
  EXPECT_EQ(bytes[3], 0xEF);
  EXPECT_EQ(bytes[7], 0x08);

  ByteReader r(bytes.data(), bytes.size());
  uint8_t u8;
  uint16_t u16;
  uint32_t u32;
  uint64_t u64;
  int32_t i32;
  float f32;
  double f64;
  ASSERT_TRUE(r.read_u8(&u8, "a").is_ok());
  ASSERT_TRUE(r.read_u16(&u16, "b").is_ok());
  ASSERT_TRUE(r.read_u32(&u32, "c").is_ok());
  ASSERT_TRUE(r.read_u64(&u64, "d").is_ok());
  ASSERT_TRUE(r.read_i32(&i32, "e").is_ok());
  ASSERT_TRUE(r.read_f32(&f32, "f").is_ok());
  ASSERT_TRUE(r.read_f64(&f64, "g").is_ok());
  EXPECT_EQ(u8, 0xAB);
  EXPECT_EQ(u16, 0x1234);
  EXPECT_EQ(u32, 0xDEADBEEFu);
  EXPECT_EQ(u64, 0x0102030405060708ull);
  EXPECT_EQ(i32, -5);
  EXPECT_EQ(f32, 1.5f);
  EXPECT_EQ(f64, -0.1);
  EXPECT_EQ(r.remaining(), 2u);
  ASSERT_TRUE(r.skip(2, "pad").is_ok());
  EXPECT_EQ(r.remaining(), 0u);
}

TEST(ByteReaderTest, TruncationSaysWhatAndWhereAndDoesNotMove) {
  const std::vector<uint8_t> bytes = {1, 2, 3, 4, 5, 6};
  ByteReader r(bytes.data(), bytes.size(), /*base_offset=*/100);
  uint32_t v;
  ASSERT_TRUE(r.read_u32(&v, "first").is_ok());
  const Status s = r.read_u32(&v, "vsplit count");
  ASSERT_FALSE(s.is_ok());
  EXPECT_EQ(s.code(), StatusCode::kTruncated);
  EXPECT_NE(s.message().find("vsplit count at byte 104"), std::string::npos) << s.message();
  EXPECT_EQ(r.position(), 4u);
  EXPECT_EQ(r.offset(), 104u);
  uint8_t out[3];
  EXPECT_FALSE(r.read_bytes(out, 3, "bytes").is_ok());
  EXPECT_FALSE(r.skip(3, "skip").is_ok());
  EXPECT_TRUE(r.read_bytes(out, 2, "bytes").is_ok());
  uint8_t b;
  EXPECT_FALSE(r.read_u8(&b, "past the end").is_ok());
}

TEST(ByteReaderTest, EveryReadFailsOnAnEmptyBuffer) {
  ByteReader r(nullptr, 0);
  uint8_t u8;
  uint16_t u16;
  uint32_t u32;
  uint64_t u64;
  float f;
  double d;
  EXPECT_FALSE(r.read_u8(&u8, "x").is_ok());
  EXPECT_FALSE(r.read_u16(&u16, "x").is_ok());
  EXPECT_FALSE(r.read_u32(&u32, "x").is_ok());
  EXPECT_FALSE(r.read_u64(&u64, "x").is_ok());
  EXPECT_FALSE(r.read_f32(&f, "x").is_ok());
  EXPECT_FALSE(r.read_f64(&d, "x").is_ok());
  EXPECT_TRUE(r.skip(0, "x").is_ok());
}

TEST(ByteReaderTest, CheckCountRefusesCountsThatDoNotFit) {
  const std::vector<uint8_t> bytes(88);
  ByteReader r(bytes.data(), bytes.size());
  EXPECT_TRUE(r.check_count(2, 44, "vsplits").is_ok());
  EXPECT_FALSE(r.check_count(3, 44, "vsplits").is_ok());
  // Would overflow if multiplied.
  EXPECT_FALSE(r.check_count(UINT64_MAX / 2, 44, "vsplits").is_ok());
  EXPECT_FALSE(r.check_count(uint64_t(1) << 62, 4, "vsplits").is_ok());
}

TEST(ByteWriterTest, PatchOverwritesInPlace) {
  std::vector<uint8_t> bytes = {9};
  ByteWriter w(&bytes);
  w.write_u32(0);
  w.patch_u32(1, 0x11223344);
  EXPECT_EQ(bytes, (std::vector<uint8_t>{9, 0x44, 0x33, 0x22, 0x11}));
}

}  // namespace
}  // namespace pm
