#pragma once
// What a batch of work costs, learned from the batches the workers ran: seconds = a * agents +
// b * draws, where an agent's share (a) is its encoders and feature tensors and a draw's share (b)
// one sampled trajectory through the generator (and its on-road check). A request's cost so
// depends on its k (or its modes' draws) and not on its agents alone: one agent at k = 8192 is
// not one agent at k = 10.
//
// The fit is weighted least squares over the recent batches (each earlier batch weighs 7/8 of the
// next). When the batches seen cannot tell the two shares apart (every batch had the same draws
// per agent, or none), the draw's share is taken as `prior_draw_share` of an agent's and only the
// scale is fitted: estimates for the traffic seen are then exact whatever the prior, and the prior
// only splits them. Plain C++, not thread-safe (the scheduler holds its lock).

#include <cmath>

namespace mmst::server {

/// A draw's cost as a share of an agent's, b / a, assumed until mixed traffic tells them apart
/// (measured: bench/README.md, "Cost of a request").
inline constexpr double kPriorDrawShare = 1.0 / 250;

class CostModel {
 public:
  explicit CostModel(double prior_draw_share = kPriorDrawShare) : prior_(prior_draw_share) {}

  /// A batch of `agents` agents and `draws` draws in all ran in `seconds`. An empty batch or an
  /// unmeasured one (seconds NaN or negative) teaches nothing.
  void Observe(double agents, double draws, double seconds) {
    if (!(agents > 0) || !(seconds >= 0)) return;
    constexpr double kKeep = 7.0 / 8.0;
    aa_ = kKeep * aa_ + agents * agents;
    ad_ = kKeep * ad_ + agents * draws;
    dd_ = kKeep * dd_ + draws * draws;
    at_ = kKeep * at_ + agents * seconds;
    dt_ = kKeep * dt_ + draws * seconds;
    Fit();
  }

  /// Estimated seconds for this much work; 0 until a batch was observed.
  double Seconds(double agents, double draws) const { return a_ * agents + b_ * draws; }
  bool known() const { return aa_ > 0; }
  double agent_seconds() const { return a_; }  ///< a
  double draw_seconds() const { return b_; }   ///< b

 private:
  void Fit() {
    const double det = aa_ * dd_ - ad_ * ad_;
    // Two shares apart only if the batches' draws per agent varied (relative determinant well
    // above rounding), and only if both come out non-negative.
    if (det > 1e-6 * aa_ * dd_) {
      const double a = (dd_ * at_ - ad_ * dt_) / det, b = (aa_ * dt_ - ad_ * at_) / det;
      if (a >= 0 && b >= 0) {
        a_ = a;
        b_ = b;
        return;
      }
    }
    // One scale along cost = agents + prior * draws.
    const double r = prior_;
    a_ = (at_ + r * dt_) / (aa_ + 2 * r * ad_ + r * r * dd_);
    b_ = r * a_;
  }

  double prior_;
  double aa_ = 0, ad_ = 0, dd_ = 0, at_ = 0, dt_ = 0;  // decayed sums of products with (agents, draws)
  double a_ = 0, b_ = 0;
};

}  // namespace mmst::server
