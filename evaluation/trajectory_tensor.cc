#include "evaluation/trajectory_tensor.h"

namespace mmst::evaluation {

std::vector<Trajectory> ToTrajectories(const torch::Tensor& trajectories) {
  TORCH_CHECK(trajectories.dim() == 3 && trajectories.size(2) == 2, "trajectories must be [k, F, 2], got ",
              trajectories.sizes());
  const auto c = trajectories.to(torch::kFloat64).contiguous();
  const double* p = c.data_ptr<double>();
  std::vector<Trajectory> out(static_cast<size_t>(c.size(0)));
  for (auto& t : out) {
    t.reserve(static_cast<size_t>(c.size(1)));
    for (int64_t f = 0; f < c.size(1); ++f, p += 2) t.push_back({p[0], p[1]});
  }
  return out;
}

}  // namespace mmst::evaluation
