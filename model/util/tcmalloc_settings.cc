// Compiled into every binary that links mmst::tcmalloc (cmake/Dependencies.cmake).
//
// tcmalloc hands freed spans back to the OS at a steady rate (TCMALLOC_RELEASE_RATE, default 1).
// On these VMs the first touch of a page mapped anew is slow, and a training step of the paper
// preset allocates and frees several hundred MB of activations and gradients: with the default
// rate 21,000 - 56,000 pages a step were mapped again (docs/DESIGN.md section 5). Keeping freed
// memory makes the working set stay mapped from the second step on; the price is that a process
// keeps its peak footprint, which a server with a bounded batch and a training run reach anyway.
// TCMALLOC_RELEASE_RATE, when set, still decides.
#include <gperftools/malloc_extension.h>

#include <cstdlib>

namespace {

[[maybe_unused]] const bool kKeepFreedMemory = [] {
  if (std::getenv("TCMALLOC_RELEASE_RATE") == nullptr) MallocExtension::instance()->SetMemoryReleaseRate(0.0);
  return true;
}();

}  // namespace
