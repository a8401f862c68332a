// Tests common/checksum.* (the finest-LOD checksum of the .pm header).
#include "common/checksum.h"

#include <gtest/gtest.h>

#include <vector>

#include "common/crc32c.h"
#include "pm_test_helpers.h"

namespace pm {
namespace {

TEST(ChecksumTest, IsCrcOfPositionsThenIndicesLittleEndian) {
  QuantizedMesh m;
  m.positions = {1, 0x01020304, -1};
  m.indices = {0, 0, 0x0A0B0C0D};
  const std::vector<uint8_t> expected_bytes = {
      1, 0, 0, 0, 4, 3, 2, 1, 0xFF, 0xFF, 0xFF, 0xFF,  // positions
      0, 0, 0, 0, 0, 0, 0, 0, 0x0D, 0x0C, 0x0B, 0x0A,  // indices
  };
  EXPECT_EQ(mesh_checksum(m), crc32c(expected_bytes.data(), expected_bytes.size()));
}

TEST(ChecksumTest, EmptyMeshIsZero) { EXPECT_EQ(mesh_checksum(QuantizedMesh{}), 0u); }

TEST(ChecksumTest, ChangesWithAnyValue) {
  const QuantizedMesh m = test::grid_tetrahedron();
  const uint32_t c = mesh_checksum(m);
  for (size_t i = 0; i < m.positions.size(); ++i) {
    QuantizedMesh n = m;
    n.positions[i] ^= 1;
    EXPECT_NE(mesh_checksum(n), c) << "position " << i;
  }
  for (size_t i = 0; i < m.indices.size(); ++i) {
    QuantizedMesh n = m;
    n.indices[i] ^= 1;
    EXPECT_NE(mesh_checksum(n), c) << "index " << i;
  }
}

}  // namespace
}  // namespace pm
