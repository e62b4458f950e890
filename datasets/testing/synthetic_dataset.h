#pragma once
// A small dataset written to disk for tests: a straight road along +x and vehicles driving it at
// different constant speeds (so their futures are learnable from their pasts).

#include <string>

namespace mmst::datasets::testing {

/// Writes `samples` windows (5 + 12 points at 2 Hz, speeds 3, 4, ... m/s) into `dir` (replaced).
std::string WriteStraightRoadDataset(const std::string& dir, int samples);

}  // namespace mmst::datasets::testing
