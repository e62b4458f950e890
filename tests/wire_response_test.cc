// The answer encoder: trajectories in both frames, and an answer of the wrong shape refused.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "wire/response.h"

namespace mmst::wire {
namespace {

using ::testing::HasSubstr;

TEST(EncodePrediction, WritesBothFramesAndRefusesAnAnswerOfTheWrongShape) {
  AgentAnswer a;
  a.origin = {10, 20, M_PI / 2};  // facing +y: agent x is world +y
  a.time_s = 3;
  a.agent_frame = {1, 0, 2, 0, /* second trajectory */ 1, 1, 2, 2};  // k 2 x 2 steps x 2
  v1::AgentPrediction out;
  ASSERT_TRUE(EncodePrediction("car", a, 2, 0.5, &out).ok());
  ASSERT_EQ(out.trajectories_size(), 2);
  EXPECT_DOUBLE_EQ(out.trajectories(0).probability(), 0.5);
  EXPECT_DOUBLE_EQ(out.trajectories(0).agent(1).x(), 2);
  EXPECT_DOUBLE_EQ(out.trajectories(0).agent(1).time_s(), 4);
  EXPECT_NEAR(out.trajectories(0).world(1).x(), 10, 1e-12);
  EXPECT_NEAR(out.trajectories(0).world(1).y(), 22, 1e-12);
  EXPECT_NEAR(out.trajectories(1).world(0).x(), 9, 1e-12);  // agent (1, 1): one ahead, one to the left

  a.agent_frame.push_back(7);  // a remainder: not k x 2 x 2
  v1::AgentPrediction bad;
  auto s = EncodePrediction("car", a, 2, 0.5, &bad);
  EXPECT_EQ(s.code(), absl::StatusCode::kInternal);
  EXPECT_THAT(std::string(s.message()), HasSubstr("9 numbers"));
  a.agent_frame.pop_back();
  a.probabilities = {1.0};  // one probability for two trajectories
  s = EncodePrediction("car", a, 2, 0.5, &bad);
  EXPECT_EQ(s.code(), absl::StatusCode::kInternal);
  EXPECT_THAT(std::string(s.message()), HasSubstr("1 probabilities"));
  a.agent_frame.clear();
  a.probabilities.clear();
  EXPECT_FALSE(EncodePrediction("car", a, 2, 0.5, &bad).ok());  // no trajectory at all
}

}  // namespace
}  // namespace mmst::wire
