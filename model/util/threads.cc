#include "model/util/threads.h"

#include <sched.h>

#include <ATen/Parallel.h>

namespace mmst {

std::vector<int> AllowedCpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  std::vector<int> cpus;
  if (sched_getaffinity(0, sizeof(set), &set) == 0) {
    for (int c = 0; c < CPU_SETSIZE; ++c)
      if (CPU_ISSET(c, &set)) cpus.push_back(c);
  }
  if (cpus.empty()) cpus.push_back(0);
  return cpus;
}

int AllowedCpuCount() { return static_cast<int>(AllowedCpus().size()); }

int ConfigureTorchThreads(int threads) {
  const int n = threads > 0 ? threads : AllowedCpuCount();
  at::set_num_threads(n);
  return n;
}

}  // namespace mmst
