#pragma once
// Packing of charts into the unit square: each chart scaled by sqrt(3D area / uv area) so
// texel density is uniform, optionally rotated to its minimum-area bounding box, and placed
// without overlap with a margin between charts.
#include <vector>

#include <Eigen/Core>

#include "paragraph/param/metrics.h"

namespace paragraph::param {

struct PackOptions {
  double margin = 0.005;  // gap between charts and to the border, as a fraction of the atlas side
  bool rotate = true;     // rotate each chart to its minimum-area bounding rectangle
};

// uv -> scale * rotation * uv + offset, into [0,1]^2.
struct ChartPlacement {
  double scale = 1;
  Eigen::Matrix2d rotation = Eigen::Matrix2d::Identity();
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();
  Eigen::Vector2d apply(const Eigen::Vector2d& p) const { return scale * (rotation * p) + offset; }
};

// charts[i]: the uv points of chart i (any layout); area_3d[i]: its surface area; area_uv[i]:
// the area of its uv triangles (optional; the convex hull of the points stands in for it).
// Placements put the charts' bounding boxes apart by at least the margin, inside [0,1]^2.
std::vector<ChartPlacement> pack_charts(const std::vector<UVs>& charts,
                                        const std::vector<double>& area_3d,
                                        const PackOptions& options = {},
                                        const std::vector<double>& area_uv = {});

}  // namespace paragraph::param
