#include "model/util/batch_norm.h"

#include <mutex>
#include <utility>
#include <vector>

#include <torch/autograd.h>

namespace mmst {
namespace {

std::mutex group_mutex;
GroupSum group_sum;  // guarded by group_mutex

GroupSum CurrentGroupSum() {
  std::lock_guard<std::mutex> lock(group_mutex);
  return group_sum;
}

// y = the sum over ranks of x. Its gradient is the sum over ranks of y's gradients: every rank's
// loss depends on y, so x's share of the group's loss reaches x from every rank. Backward runs
// within the step that ran forward, under the same group sum.
struct GroupSumFunction : public torch::autograd::Function<GroupSumFunction> {
  static torch::Tensor forward(torch::autograd::AutogradContext*, const torch::Tensor& x) { return Summed(x); }
  static torch::autograd::variable_list backward(torch::autograd::AutogradContext*, torch::autograd::variable_list grads) {
    return {Summed(grads[0])};
  }
  static torch::Tensor Summed(const torch::Tensor& x) {
    auto sum = CurrentGroupSum();
    TORCH_CHECK(sum, "batch norm over the group: no group sum is set");
    auto out = x.clone(at::MemoryFormat::Contiguous);
    sum(out);
    return out;
  }
};

template <size_t D, typename Derived>
torch::Tensor GroupNormalize(torch::nn::BatchNormImplBase<D, Derived>& bn, const torch::Tensor& x, const GroupSum& sum) {
  // Statistics over every dimension but the channels (1), over the whole group: two passes
  // (mean, then the centred second moment), as exact as the one-process layer.
  std::vector<int64_t> dims{0};
  for (int64_t d = 2; d < x.dim(); ++d) dims.push_back(d);
  std::vector<int64_t> shape(static_cast<size_t>(x.dim()), 1);
  shape[1] = x.size(1);
  auto count = torch::tensor({static_cast<double>(x.numel() / x.size(1))}, torch::kFloat64);
  sum(count);
  const double rows = count.item<double>();
  const auto group_sum = [](const torch::Tensor& t) { return GroupSumFunction::apply(t); };
  auto mean = group_sum(x.sum(dims)) / rows;
  auto centred = x - mean.view(shape);
  auto var = group_sum((centred * centred).sum(dims)) / rows;
  auto y = centred * torch::rsqrt(var + bn.options.eps()).view(shape);
  if (bn.options.affine()) y = y * bn.weight.view(shape) + bn.bias.view(shape);
  if (bn.options.track_running_stats()) {
    torch::NoGradGuard no_grad;
    bn.num_batches_tracked += 1;
    const double momentum = bn.options.momentum().has_value()
                                ? *bn.options.momentum()
                                : 1.0 / bn.num_batches_tracked.template item<double>();
    // The running variance is the unbiased one, as LibTorch's layer keeps it.
    const double unbias = rows > 1 ? rows / (rows - 1) : 1.0;
    bn.running_mean.mul_(1 - momentum).add_(mean.detach(), momentum);
    bn.running_var.mul_(1 - momentum).add_(var.detach() * unbias, momentum);
  }
  return y;
}

template <typename Layer>
torch::Tensor NormalizeLayer(Layer& bn, const torch::Tensor& x) {
  if (bn->is_training()) {
    if (auto sum = CurrentGroupSum()) return GroupNormalize(*bn, x, sum);
  }
  return bn->forward(x);
}

}  // namespace

void SetBatchNormGroupSum(GroupSum sum) {
  std::lock_guard<std::mutex> lock(group_mutex);
  group_sum = std::move(sum);
}

torch::Tensor Normalize(torch::nn::BatchNorm1d& bn, const torch::Tensor& x) { return NormalizeLayer(bn, x); }
torch::Tensor Normalize(torch::nn::BatchNorm2d& bn, const torch::Tensor& x) { return NormalizeLayer(bn, x); }

}  // namespace mmst
