#include "common/peak_rss.h"

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

namespace pm {
namespace {

// The peak follows this process's own memory: it rises by at least what was touched.
TEST(PeakRssTest, RisesWithTouchedMemory) {
  const uint64_t before = peak_rss_bytes();
  EXPECT_GT(before, 0u);
  constexpr size_t kBytes = size_t(64) << 20;
  std::vector<char> block(kBytes);
  std::memset(block.data(), 1, block.size());
  EXPECT_GE(peak_rss_bytes(), kBytes);
  EXPECT_GE(peak_rss_bytes(), before);
}

}  // namespace
}  // namespace pm
