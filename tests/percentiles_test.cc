// The latency percentile of the load tester and the simulator bridge, against hand-computed ranks.
#include <gtest/gtest.h>

#include "client/percentiles.h"

namespace mmst::client {
namespace {

TEST(Percentile, IsTheNearestRankOfTheSortedValues) {
  const std::vector<double> v = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  EXPECT_DOUBLE_EQ(Percentile(v, 0.0), 1);
  EXPECT_DOUBLE_EQ(Percentile(v, 0.5), 6);    // index floor(0.5 * 10) = 5
  EXPECT_DOUBLE_EQ(Percentile(v, 0.9), 10);   // index 9
  EXPECT_DOUBLE_EQ(Percentile(v, 0.99), 10);  // index 9
  EXPECT_DOUBLE_EQ(Percentile(v, 1.0), 10);   // index 10, clamped to the last
  EXPECT_DOUBLE_EQ(Percentile({7}, 0.5), 7);
}

}  // namespace
}  // namespace mmst::client
