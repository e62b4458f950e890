#pragma once
// Thread count for LibTorch. at::get_num_threads() returns 1 on these VMs (cpuinfo sees one
// physical core), so every binary sets it explicitly (docs/DESIGN.md section 5).

#include <vector>

namespace mmst {

/// The CPUs of this process's affinity mask (the container's cpuset); {0} if it cannot be read.
std::vector<int> AllowedCpus();

/// How many: AllowedCpus().size(), at least 1.
int AllowedCpuCount();

/// Sets LibTorch's intra-op threads (and OpenMP's, which OpenBLAS uses) to `threads`, or to
/// AllowedCpuCount() when threads <= 0. Returns the number set.
int ConfigureTorchThreads(int threads);

}  // namespace mmst
