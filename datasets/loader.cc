#include "datasets/loader.h"

#include <algorithm>
#include <numeric>
#include <random>

namespace mmst::datasets {

BatchLoader::BatchLoader(const Dataset& dataset, const features::FeatureBuilder& builder, LoaderOptions options)
    : dataset_(dataset), builder_(builder), options_(options) {
  options_.batch_size = std::max(1, options_.batch_size);
  options_.threads = std::max(1, options_.threads);
  options_.prefetch = std::max(1, options_.prefetch);
  options_.shard_count = std::max(1, options_.shard_count);
  options_.shard_index = std::clamp(options_.shard_index, 0, options_.shard_count - 1);
}

BatchLoader::~BatchLoader() { Stop(); }

int64_t BatchLoader::BatchesPerEpoch(size_t samples, const LoaderOptions& options) {
  const int64_t n = static_cast<int64_t>(samples), b = std::max(1, options.batch_size);
  if (options.shard_count > 1) {
    const int64_t group = b * options.shard_count, whole = n / group, rest = n % group;
    return whole + (!options.drop_last && rest > b * options.shard_index ? 1 : 0);
  }
  return options.drop_last ? n / b : (n + b - 1) / b;
}

std::vector<size_t> BatchLoader::BatchIndices(int64_t b) const {
  const size_t begin = static_cast<size_t>(b * options_.batch_size);
  const size_t end = std::min(order_.size(), begin + static_cast<size_t>(options_.batch_size));
  return {order_.begin() + static_cast<std::ptrdiff_t>(begin), order_.begin() + static_cast<std::ptrdiff_t>(end)};
}

void BatchLoader::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  changed_.notify_all();
  for (auto& w : workers_) w.join();
  workers_.clear();
}

void BatchLoader::StartEpoch(int epoch) {
  Stop();
  order_.resize(dataset_.size());
  std::iota(order_.begin(), order_.end(), size_t{0});
  if (options_.shuffle) {
    std::mt19937_64 rng(options_.seed * 1000003ULL + static_cast<uint64_t>(epoch));
    std::shuffle(order_.begin(), order_.end(), rng);
  }
  if (options_.shard_count > 1) {
    const size_t b = static_cast<size_t>(options_.batch_size), group = b * static_cast<size_t>(options_.shard_count);
    std::vector<size_t> shard;
    for (size_t start = 0; start < order_.size(); start += group) {
      if (start + group > order_.size() && options_.drop_last) break;
      const size_t first = std::min(order_.size(), start + b * static_cast<size_t>(options_.shard_index));
      const size_t last = std::min(order_.size(), first + b);
      shard.insert(shard.end(), order_.begin() + static_cast<std::ptrdiff_t>(first),
                   order_.begin() + static_cast<std::ptrdiff_t>(last));
    }
    order_ = std::move(shard);
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = false;
    next_to_build_ = next_to_return_ = 0;
    ready_.clear();
  }
  for (int i = 0; i < options_.threads; ++i) workers_.emplace_back([this] { Work(); });
}

void BatchLoader::Work() {
  const int64_t total = batches_per_epoch();
  for (;;) {
    int64_t b;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [&] { return stopping_ || next_to_build_ < next_to_return_ + options_.prefetch; });
      if (stopping_ || next_to_build_ >= total) return;
      b = next_to_build_++;
    }
    absl::StatusOr<std::vector<features::FeatureSample>> batch = std::vector<features::FeatureSample>{};
    for (size_t i : BatchIndices(b)) {
      auto sample = dataset_.Build(i, builder_);
      if (!sample.ok()) {
        batch = sample.status();
        break;
      }
      batch->push_back(std::move(*sample));
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ready_.emplace(b, std::move(batch));
    }
    changed_.notify_all();
  }
}

absl::StatusOr<std::vector<features::FeatureSample>> BatchLoader::Next() {
  std::unique_lock<std::mutex> lock(mutex_);
  if (next_to_return_ >= batches_per_epoch()) return std::vector<features::FeatureSample>{};
  changed_.wait(lock, [&] { return ready_.count(next_to_return_) > 0; });
  auto node = ready_.extract(next_to_return_);
  ++next_to_return_;
  lock.unlock();
  changed_.notify_all();
  return std::move(node.mapped());
}

}  // namespace mmst::datasets
