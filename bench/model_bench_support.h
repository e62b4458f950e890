#pragma once
// What the model benchmarks share: the preset by name, the routing path for one benchmark's body,
// and the thread count from the environment.

#include <cstdlib>
#include <string>

#include "model/mmst/capsules.h"
#include "model/mmst/config.h"
#include "model/util/threads.h"

namespace mmst::bench {

/// A preset name, or "custom" for the config file named by MMST_BENCH_CONFIG (for sizing new presets).
inline MmstConfig PresetOrDie(const std::string& name) {
  auto c = name == "custom" ? LoadMmstConfig(std::getenv("MMST_BENCH_CONFIG")) : Preset(name);
  if (!c.ok()) std::abort();
  return *c;
}

/// Runs a benchmark's body with the given routing implementation, the fused kernel restored after.
class RoutingFor {
 public:
  explicit RoutingFor(RoutingPath path) { SetRoutingPath(path); }
  ~RoutingFor() { SetRoutingPath(RoutingPath::kFused); }
};

/// LibTorch threads: MMST_BENCH_THREADS, else every CPU this process may use.
inline void ConfigureBenchThreads() {
  const char* threads = std::getenv("MMST_BENCH_THREADS");
  ConfigureTorchThreads(threads ? std::atoi(threads) : 0);
}

}  // namespace mmst::bench
