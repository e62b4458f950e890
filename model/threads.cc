#include "model/threads.h"

#include <sched.h>

#include <ATen/Parallel.h>

namespace mmst {

int AllowedCpuCount() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) != 0) return 1;
  const int count = CPU_COUNT(&set);
  return count > 0 ? count : 1;
}

int ConfigureTorchThreads(int threads) {
  const int n = threads > 0 ? threads : AllowedCpuCount();
  at::set_num_threads(n);
  return n;
}

}  // namespace mmst
