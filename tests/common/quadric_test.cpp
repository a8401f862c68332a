#include "common/quadric.h"

#include <gtest/gtest.h>

namespace pm {
namespace {

TEST(QuadricTest, PlaneQuadricOfKnownTriangle) {
  // Triangle in z = 2 with area 2: Q(x) = 2 (z - 2)^2.
  const Quadric q = triangle_quadric({0, 0, 2}, {2, 0, 2}, {0, 2, 2});
  EXPECT_DOUBLE_EQ(q.weight, 2.0);
  EXPECT_DOUBLE_EQ(q.a22, 2.0);
  EXPECT_DOUBLE_EQ(q.a00, 0.0);
  EXPECT_DOUBLE_EQ(q.b2, -4.0);
  EXPECT_DOUBLE_EQ(q.c, 8.0);
  EXPECT_DOUBLE_EQ(q.evaluate({5, -3, 2}), 0.0);
  EXPECT_DOUBLE_EQ(q.evaluate({0, 0, 5}), 18.0);
}

TEST(QuadricTest, DegenerateTriangleHasNoQuadric) {
  const Quadric q = triangle_quadric({0, 0, 0}, {1, 1, 1}, {2, 2, 2});
  EXPECT_EQ(q.weight, 0.0);
  EXPECT_EQ(q.evaluate({3, 4, 5}), 0.0);
}

TEST(QuadricTest, ThreePlanesMeetAtTheirCorner) {
  Quadric q = Quadric::plane({1, 0, 0}, -1, 1) + Quadric::plane({0, 1, 0}, -2, 1) +
              Quadric::plane({0, 0, 1}, -3, 1);
  Vec3 x;
  ASSERT_TRUE(q.minimize(0, {0, 0, 0}, &x));
  EXPECT_NEAR(x[0], 1, 1e-12);
  EXPECT_NEAR(x[1], 2, 1e-12);
  EXPECT_NEAR(x[2], 3, 1e-12);
  EXPECT_NEAR(q.evaluate(x), 0, 1e-12);
}

TEST(QuadricTest, RankDeficientSystemNeedsRegularization) {
  // Two planes meet in a line (the z axis shifted to x=1, y=2): singular without a prior.
  Quadric q = Quadric::plane({1, 0, 0}, -1, 1) + Quadric::plane({0, 1, 0}, -2, 1);
  Vec3 x;
  EXPECT_FALSE(q.minimize(0, {0, 0, 0}, &x));
  // With a small prior the minimum is the point of the line closest to the center.
  ASSERT_TRUE(q.minimize(1e-6, {5, 5, 7}, &x));
  EXPECT_NEAR(x[0], 1, 1e-5);
  EXPECT_NEAR(x[1], 2, 1e-5);
  EXPECT_NEAR(x[2], 7, 1e-9);
}

TEST(QuadricTest, SumOfQuadricsAddsErrors) {
  const Quadric a = Quadric::plane({0, 0, 1}, 0, 2);
  const Quadric b = Quadric::plane({1, 0, 0}, 0, 3);
  const Vec3 x{1, 5, 2};
  EXPECT_DOUBLE_EQ((a + b).evaluate(x), a.evaluate(x) + b.evaluate(x));
  EXPECT_DOUBLE_EQ((a + b).evaluate(x), 2 * 4 + 3 * 1);
}

}  // namespace
}  // namespace pm
