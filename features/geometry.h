#pragma once
// Plain 2-D geometry in metres: points, poses, the agent frame (features/input_geometry.h states the
// convention: origin at the agent at t, +x along its heading, +y to its left).

#include <cmath>
#include <vector>

namespace mmst::features {

struct Vec2 {
  double x = 0, y = 0;
};

/// A pose in some world frame: position in metres, heading in radians counter-clockwise from +x.
struct Pose2 {
  double x = 0, y = 0, heading = 0;
};

/// Wraps an angle to (-pi, pi].
double WrapAngle(double radians);

/// The agent frame of a pose: transforms between it and the world frame the pose is given in.
class AgentFrame {
 public:
  explicit AgentFrame(const Pose2& origin);
  Vec2 ToAgent(const Vec2& world) const;
  Vec2 ToWorld(const Vec2& agent) const;
  const Pose2& origin() const { return origin_; }

 private:
  Pose2 origin_;
  double cos_, sin_;
};

using Polygon = std::vector<Vec2>;   ///< closed ring, world frame
using Polyline = std::vector<Vec2>;  ///< open, world frame

}  // namespace mmst::features
