#pragma once
// Where a training batch sits in a data-parallel group's batch. Header only, plain C++.

#include <cstdint>

namespace mmst {

/// Rank `rank` of `ranks`, each with the same number of agents. A model that draws random numbers
/// per agent in training (MMST's posterior noise, MTP's mode for an agent no mode is near) draws
/// them for the whole group batch and keeps its own rows, so the ranks together draw what one
/// process draws on that batch.
struct GroupRows {
  int64_t rank = 0;
  int64_t ranks = 1;
};

}  // namespace mmst
