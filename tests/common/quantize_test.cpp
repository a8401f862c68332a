#include "common/quantize.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "test_meshes.h"

namespace pm {
namespace {

TEST(QuantizeTest, GridCoversBoundingBoxExactly) {
  Mesh m = test::tetrahedron();
  auto q = fit_quantizer(m, 14);
  ASSERT_TRUE(q.is_ok()) << q.status().message();
  QuantizedMesh g = quantize(m, *q);
  EXPECT_EQ(g.positions[0], 0);
  EXPECT_EQ(g.positions[3], q->max_value());  // x of (1,0,0) is the top of the grid
  Mesh back = dequantize(g, *q);
  for (size_t i = 0; i < m.positions.size(); ++i) EXPECT_NEAR(back.positions[i], m.positions[i], q->step / 2);
}

TEST(QuantizeTest, RejectsBitsOutOfRangeAndNonFinite) {
  Mesh m = test::tetrahedron();
  EXPECT_FALSE(fit_quantizer(m, 7).is_ok());
  EXPECT_FALSE(fit_quantizer(m, 25).is_ok());
  m.positions[4] = std::numeric_limits<float>::quiet_NaN();
  auto q = fit_quantizer(m, 14);
  ASSERT_FALSE(q.is_ok());
  EXPECT_NE(q.status().message().find("vertex 1"), std::string::npos);
  EXPECT_FALSE(fit_quantizer(Mesh{}, 14).is_ok());
}

}  // namespace
}  // namespace pm
