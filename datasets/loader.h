#pragma once
// Batches of model inputs from a Dataset, built by worker threads ahead of the consumer (so both
// cores stay busy while the trainer runs the model), in a seeded order that does not depend on
// the thread count.

#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "absl/status/statusor.h"
#include "datasets/dataset.h"

namespace mmst::datasets {

struct LoaderOptions {
  int batch_size = 64;
  bool shuffle = true;
  uint64_t seed = 0;      ///< epoch e shuffles with (seed, e)
  int threads = 2;        ///< feature-building threads
  int prefetch = 4;       ///< batches built ahead of the consumer
  bool drop_last = false; ///< drop a final partial batch
  /// Data-parallel shards: the epoch's seeded order is cut into group batches of
  /// batch_size x shard_count samples and shard i takes the i-th batch_size of each, so the
  /// shards of an epoch are disjoint and shard i's batch b with the others' batch b is batch b of
  /// one loader with batch_size x shard_count. A final partial group batch is dropped with
  /// drop_last (training: every rank steps on a full batch), else split in order (evaluation).
  int shard_index = 0;
  int shard_count = 1;
};

class BatchLoader {
 public:
  BatchLoader(const Dataset& dataset, const features::FeatureBuilder& builder, LoaderOptions options);
  ~BatchLoader();
  BatchLoader(const BatchLoader&) = delete;
  BatchLoader& operator=(const BatchLoader&) = delete;

  /// Starts epoch `epoch` (stops any epoch in progress).
  void StartEpoch(int epoch);
  /// The next batch of the epoch, an empty vector at its end, or the first build error.
  absl::StatusOr<std::vector<features::FeatureSample>> Next();
  int64_t batches_per_epoch() const { return BatchesPerEpoch(dataset_.size(), options_); }
  static int64_t BatchesPerEpoch(size_t samples, const LoaderOptions& options);
  /// Dataset indices of batch b in the current epoch's order.
  std::vector<size_t> BatchIndices(int64_t b) const;

 private:
  void Stop();
  void Work();

  const Dataset& dataset_;
  const features::FeatureBuilder& builder_;
  LoaderOptions options_;
  std::vector<size_t> order_;
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable changed_;
  int64_t next_to_build_ = 0;     // guarded by mutex_
  int64_t next_to_return_ = 0;    // guarded by mutex_
  bool stopping_ = false;         // guarded by mutex_
  std::map<int64_t, absl::StatusOr<std::vector<features::FeatureSample>>> ready_;  // guarded by mutex_
};

}  // namespace mmst::datasets
