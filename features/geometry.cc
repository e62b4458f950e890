#include "features/geometry.h"

namespace mmst::features {

double WrapAngle(double a) {
  a = std::remainder(a, 2 * M_PI);  // [-pi, pi]
  return a <= -M_PI ? a + 2 * M_PI : a;
}

AgentFrame::AgentFrame(const Pose2& origin)
    : origin_(origin), cos_(std::cos(origin.heading)), sin_(std::sin(origin.heading)) {}

Vec2 AgentFrame::ToAgent(const Vec2& w) const {
  const double dx = w.x - origin_.x, dy = w.y - origin_.y;
  return {cos_ * dx + sin_ * dy, -sin_ * dx + cos_ * dy};
}

Vec2 AgentFrame::ToWorld(const Vec2& a) const {
  return {origin_.x + cos_ * a.x - sin_ * a.y, origin_.y + sin_ * a.x + cos_ * a.y};
}

}  // namespace mmst::features
