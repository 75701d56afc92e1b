#pragma once
// Pictures of an atlas in the unit square: an SVG document and a rasterized image (PNG through
// encode_png). Charts are filled with their primitive's color (primitive_colors), chart
// outlines are dark, and triangle edges are drawn when they are large enough to read.
#include <array>
#include <string>
#include <vector>

#include "paragraph/param/charts.h"
#include "paragraph/report/json.h"
#include "paragraph/report/render.h"
#include "paragraph/segment/segmentation.h"

namespace paragraph::report {

// What both pictures draw, gathered once from the atlas.
struct UvLayout {
  param::UVs corner_uv;                       // 3F by 2 atlas UVs over Segmentation::mesh faces
  std::vector<std::vector<int>> chart_faces;  // per chart: faces of Segmentation::mesh
  std::vector<Color> chart_colors;            // per chart
  // Chart outlines (boundary edges of each cut-open chart, seams included), as pairs of rows
  // of corner_uv.
  std::vector<std::pair<Eigen::Index, Eigen::Index>> outline;
};

// Colors from primitive_colors(segmentation), indexed by each chart's primitive (call it after
// build_atlas, which may have split primitives). Throws InvalidInputError if a chart's
// face_source does not match its mesh or the atlas' corner UVs.
UvLayout make_uv_layout(const Segmentation& segmentation, const param::Atlas& atlas);

struct LayoutOptions {
  int size = 1024;                // picture side in pixels (SVG: user units)
  // Thin triangle edges when the mean uv edge is at least this many pixels; <= 0 never.
  double edges_min_pixels = 6.0;
  bool outlines = true;
  int supersampling = 2;          // image only: samples per pixel along each axis (1..4)
};

// A standalone SVG 1.1 document: white unit square with a grey frame, v pointing up.
std::string layout_svg(const UvLayout& layout, const LayoutOptions& options = {});

// The same picture as an RGB image of options.size by options.size pixels.
Image layout_image(const UvLayout& layout, const LayoutOptions& options = {});

}  // namespace paragraph::report
