#pragma once
// Rasterisation (docs/DESIGN.md section 3): a map's layers are rendered once into bitmaps at a fixed
// resolution; every global chunk M and local chunk D is cut out of them with one affine warp per
// layer (nearest neighbour, outside the map = 0). Crops past the edge are safe by construction.
// OpenCV's polygon fill includes boundary pixels, so a rendered edge is accurate to about one map
// pixel: render maps at a resolution finer than the chunks cut from them (half the finest chunk
// resolution or better).

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "features/geometry.h"
#include "features/map_geometry.h"
#include "features/input_geometry.h"

namespace mmst::features {

/// The resolution maps are rendered at, by the dataset builder and by the server for vector
/// patches alike: finer than every preset's chunks (paper: 0.5 m/px local).
inline constexpr double kMapResolutionM = 0.25;

class MapRaster {
 public:
  /// Renders `layers` of `geometry` at `resolution_m` metres per pixel, over the map's bounds plus
  /// `margin_m`. A layer the geometry lacks renders empty; an unknown layer name is refused. Pixel
  /// centres lie on the world grid of multiples of resolution_m, so two renderings of the same
  /// geometry (a whole map for training, a patch of it in a request) cut identical chunks.
  static absl::StatusOr<MapRaster> Render(const MapGeometry& geometry,
                                          const std::vector<std::string>& layers,
                                          double resolution_m, double margin_m = 30.0);
  /// Renders only `area` (world frame; shapes beyond it are clipped), on the same world grid.
  /// `check`, when given, is called before every shape; a non-OK status stops the fill and is
  /// returned (a caller that gave up, a deadline that passed).
  static absl::StatusOr<MapRaster> RenderArea(const MapGeometry& geometry, const std::vector<std::string>& layers,
                                              double resolution_m, const Bounds& area,
                                              const std::function<absl::Status()>& check = {});
  /// About how many pixels RenderArea(geometry, layers, resolution_m, area) writes: each layer's
  /// canvas, each polygon's filled area clipped to `area` (its clipped bounding box, three times,
  /// for a polygon with holes, which is filled through a mask), each line's length times its
  /// width. Linear in the vertices, computed without drawing: the cost of a request's map known at
  /// admission.
  static double FillCost(const MapGeometry& geometry, const std::vector<std::string>& layers, double resolution_m,
                         const Bounds& area);

  /// Wraps existing bitmaps (CV_8U, non-zero = present), all the same size, whose pixel (col 0,
  /// row 0) centre is at world `corner` pose: +col runs along the pose's heading, +row to its right
  /// (image convention), `resolution_m` per pixel. For raster map patches sent by callers.
  static absl::StatusOr<MapRaster> FromBitmaps(std::vector<cv::Mat> bitmaps,
                                               std::vector<std::string> layers,
                                               double resolution_m, const Pose2& corner);

  /// Reassembles a raster from its parts (a dataset's stored maps). Bitmaps CV_8U with 0/1 values.
  static absl::StatusOr<MapRaster> FromParts(std::vector<cv::Mat> bitmaps, std::vector<std::string> layers,
                                             double resolution_m, const cv::Matx23d& world_to_pixel);

  const std::vector<std::string>& layers() const { return layers_; }
  const cv::Mat& bitmap(size_t i) const { return bitmaps_[i]; }
  double resolution_m() const { return resolution_m_; }
  /// World -> continuous pixel (col, row) of the bitmaps; integer coordinates are pixel centres.
  const cv::Matx23d& world_to_pixel() const { return world_to_pixel_; }

  /// Cuts the layers named in `wanted`, in that order (each must exist here), as a window of
  /// rows x cols pixels whose pixel centres (c, r) sit at agent-frame points
  /// (x0 - (r + 0.5) * dx, y0 - (c + 0.5) * dy) of `frame`. Appends rows * cols bytes (0/1) per
  /// layer to `out`.
  absl::Status Cut(const AgentFrame& frame, double x0, double y0, double dx, double dy, int rows,
                   int cols, const std::vector<std::string>& wanted, std::vector<uint8_t>& out) const;
  /// The same on a chunk's grid (RasterConfig::global_window, local_window).
  absl::Status Cut(const AgentFrame& frame, const ChunkWindow& window, const std::vector<std::string>& wanted,
                   std::vector<uint8_t>& out) const;

  /// The map layers of the raster config's global chunk M: [map layers, global_rows, global_cols].
  absl::Status CutGlobal(const AgentFrame& frame, const RasterConfig& c, std::vector<uint8_t>& out) const;
  /// The map layers of one local chunk D_t centred on `frame`'s origin: [map layers, size, size].
  absl::Status CutLocal(const AgentFrame& frame, const RasterConfig& c, std::vector<uint8_t>& out) const;

 private:
  std::vector<std::string> layers_;
  std::vector<cv::Mat> bitmaps_;
  double resolution_m_ = 1.0;
  cv::Matx23d world_to_pixel_;
};

}  // namespace mmst::features
