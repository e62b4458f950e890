#include "features/layer_style.h"

#include <opencv2/imgproc.hpp>

namespace mmst::features {

cv::Scalar LayerColour(const std::string& layer) {
  if (layer == "drivable_area") return {200, 200, 200};
  if (layer == "road_segment") return {170, 170, 150};
  if (layer == "lane") return {120, 120, 120};
  if (layer == "walkway") return {120, 200, 120};
  if (layer == "ped_crossing") return {60, 200, 240};
  if (layer == "neighbors") return {70, 70, 70};
  return {200, 120, 200};
}

cv::Mat PaintLayers(const uint8_t* layers, int count, int rows, int cols, const std::vector<std::string>& names,
                    int scale) {
  cv::Mat image(rows, cols, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int l = 0; l < count; ++l) {
    cv::Mat mask(rows, cols, CV_8U, const_cast<uint8_t*>(layers + static_cast<size_t>(l) * rows * cols));
    image.setTo(LayerColour(names[static_cast<size_t>(l)]), mask);
  }
  if (scale == 1) return image;
  cv::Mat big;
  cv::resize(image, big, {cols * scale, rows * scale}, 0, 0, cv::INTER_NEAREST);
  return big;
}

}  // namespace mmst::features
