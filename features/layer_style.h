#pragma once
// How map layers look in pictures (`mmst viz`, `mmst-client --png`, `mmst sim --png-every`): one
// colour per semantic layer, painted in channel order so later layers sit on top.

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace mmst::features {

/// BGR colour of a layer.
cv::Scalar LayerColour(const std::string& layer);

/// `count` stacked rows x cols 0/1 bitmaps (MapRaster::Cut's output) painted on white, each pixel
/// scaled to scale x scale.
cv::Mat PaintLayers(const uint8_t* layers, int count, int rows, int cols, const std::vector<std::string>& names,
                    int scale);

}  // namespace mmst::features
