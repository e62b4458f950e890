#pragma once
// A small dataset written to disk for tests: a straight road along +x and vehicles driving it at
// different constant speeds (so their futures are learnable from their pasts).

#include <string>

namespace mmst::datasets::testing {

/// Writes `samples` windows (5 + 12 points at 2 Hz, speeds 3, 4, ... m/s) into `dir` (replaced).
/// With `lateral_step_m` > 0 sample i drives (i % 7 - 3) x that off the usual line, so the road
/// lies elsewhere in each agent's rasters (by default every raster is alike).
std::string WriteStraightRoadDataset(const std::string& dir, int samples, double lateral_step_m = 0);

}  // namespace mmst::datasets::testing
