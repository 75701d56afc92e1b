#include "paragraph/report/svg.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <utility>

#include "paragraph/errors.h"

namespace paragraph::report {
namespace {

const Color kOutline = {30, 30, 30};
const Color kFrame = {150, 150, 150};

std::string hex(const Color& c) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", c[0], c[1], c[2]);
  return buf;
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

// Margin around the unit square, in pixels, so the frame and outlines at 0 and 1 show whole.
double pad(int size) { return std::max(2.0, 0.01 * size); }

// uv -> picture coordinates (y down).
Eigen::Vector2d to_picture(const UvLayout& layout, Eigen::Index row, int size, double scale = 1.0) {
  const double p = pad(size), side = size - 2 * p;
  return scale * Eigen::Vector2d(p + side * layout.corner_uv(row, 0), p + side * (1.0 - layout.corner_uv(row, 1)));
}

bool draw_edges(const UvLayout& layout, const LayoutOptions& o) {
  if (o.edges_min_pixels <= 0) return false;
  double sum = 0;
  long long count = 0;
  const double side = o.size - 2 * pad(o.size);
  for (const std::vector<int>& faces : layout.chart_faces) {
    const size_t step = std::max<size_t>(1, faces.size() / 500);
    for (size_t i = 0; i < faces.size(); i += step) {
      const Eigen::Index r = 3 * static_cast<Eigen::Index>(faces[i]);
      sum += (layout.corner_uv.row(r + 1) - layout.corner_uv.row(r)).norm() * side;
      ++count;
    }
  }
  return count > 0 && sum / static_cast<double>(count) >= o.edges_min_pixels;
}

}  // namespace

UvLayout make_uv_layout(const Segmentation& seg, const param::Atlas& atlas) {
  const int nf = seg.mesh.num_faces();
  if (atlas.corner_uv.rows() != 3 * static_cast<Eigen::Index>(nf))
    throw InvalidInputError("uv layout: " + std::to_string(atlas.corner_uv.rows()) + " corner UVs for " +
                            std::to_string(nf) + " triangles");
  UvLayout layout;
  layout.corner_uv = atlas.corner_uv;
  const std::vector<Color> colors = primitive_colors(seg);
  for (size_t c = 0; c < atlas.charts.size(); ++c) {
    const param::Chart& chart = atlas.charts[c];
    if (static_cast<int>(chart.face_source.size()) != chart.mesh.num_faces())
      throw InvalidInputError("uv layout: chart " + std::to_string(c) + " has " +
                              std::to_string(chart.face_source.size()) + " source faces for " +
                              std::to_string(chart.mesh.num_faces()) + " faces");
    std::vector<int> faces;
    faces.reserve(chart.face_source.size());
    // Boundary of the cut-open chart: directed edges (in chart vertex ids) without a reverse.
    std::map<std::pair<int, int>, Eigen::Index> edges;
    for (int i = 0; i < chart.mesh.num_faces(); ++i) {
      const int f = chart.face_source[static_cast<size_t>(i)];
      if (f < 0 || f >= nf)
        throw InvalidInputError("uv layout: chart " + std::to_string(c) + " face " + std::to_string(i) +
                                " has no source face");
      faces.push_back(f);
      for (int k = 0; k < 3; ++k)
        edges[{chart.mesh.triangles(i, k), chart.mesh.triangles(i, (k + 1) % 3)}] = 3 * static_cast<Eigen::Index>(f) + k;
    }
    for (const auto& [e, row] : edges)
      if (!edges.count({e.second, e.first})) {
        const Eigen::Index f = row / 3, k = row % 3;
        layout.outline.emplace_back(row, 3 * f + (k + 1) % 3);
      }
    layout.chart_faces.push_back(std::move(faces));
    const int p = chart.primitive;
    layout.chart_colors.push_back(p >= 0 && p < static_cast<int>(colors.size()) ? colors[static_cast<size_t>(p)]
                                                                               : Color{160, 160, 160});
  }
  return layout;
}

std::string layout_svg(const UvLayout& layout, const LayoutOptions& o) {
  if (o.size <= 0) throw InvalidInputError("layout_svg: the size must be positive");
  const int size = o.size;
  const double p = pad(size), side = size - 2 * p;
  const bool edges = draw_edges(layout, o);
  std::string s;
  s += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  s += "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"" + std::to_string(size) +
       "\" height=\"" + std::to_string(size) + "\" viewBox=\"0 0 " + std::to_string(size) + ' ' +
       std::to_string(size) + "\">\n";
  s += "<title>UV layout: " + std::to_string(layout.chart_faces.size()) + " charts</title>\n";
  s += "<rect x=\"0\" y=\"0\" width=\"" + std::to_string(size) + "\" height=\"" + std::to_string(size) +
       "\" fill=\"#ffffff\"/>\n";
  s += "<rect x=\"" + num(p) + "\" y=\"" + num(p) + "\" width=\"" + num(side) + "\" height=\"" + num(side) +
       "\" fill=\"none\" stroke=\"" + hex(kFrame) + "\" stroke-width=\"1\"/>\n";
  for (size_t c = 0; c < layout.chart_faces.size(); ++c) {
    const std::string color = hex(layout.chart_colors[c]);
    // One path per chart; the thin stroke in the fill color hides anti-aliasing cracks.
    s += "<path id=\"chart" + std::to_string(c) + "\" fill=\"" + color + "\" stroke=\"" +
         (edges ? std::string("#000000\" stroke-opacity=\"0.35") : color) + "\" stroke-width=\"" +
         (edges ? "0.5" : "0.3") + "\" stroke-linejoin=\"round\" d=\"";
    for (const int f : layout.chart_faces[c]) {
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector2d q = to_picture(layout, 3 * static_cast<Eigen::Index>(f) + k, size);
        s += (k == 0 ? "M" : "L") + num(q.x()) + ' ' + num(q.y());
      }
      s += 'Z';
    }
    s += "\"/>\n";
  }
  if (o.outlines && !layout.outline.empty()) {
    s += "<path fill=\"none\" stroke=\"" + hex(kOutline) + "\" stroke-width=\"1.2\" stroke-linecap=\"round\" d=\"";
    for (const auto& [r0, r1] : layout.outline) {
      const Eigen::Vector2d a = to_picture(layout, r0, size), b = to_picture(layout, r1, size);
      s += 'M' + num(a.x()) + ' ' + num(a.y()) + 'L' + num(b.x()) + ' ' + num(b.y());
    }
    s += "\"/>\n";
  }
  s += "</svg>\n";
  return s;
}

Image layout_image(const UvLayout& layout, const LayoutOptions& o) {
  if (o.size <= 0) throw InvalidInputError("layout_image: the size must be positive");
  const int ss = std::clamp(o.supersampling, 1, 4);
  const int size = o.size;
  const double scale = ss;
  Image img = blank_image(size * ss, size * ss, {255, 255, 255});
  const bool edges = draw_edges(layout, o);
  for (size_t c = 0; c < layout.chart_faces.size(); ++c)
    for (const int f : layout.chart_faces[c]) {
      const Eigen::Index r = 3 * static_cast<Eigen::Index>(f);
      fill_triangle(img, to_picture(layout, r, size, scale), to_picture(layout, r + 1, size, scale),
                    to_picture(layout, r + 2, size, scale), layout.chart_colors[c]);
    }
  if (edges)
    for (const std::vector<int>& faces : layout.chart_faces)
      for (const int f : faces)
        for (int k = 0; k < 3; ++k) {
          const Eigen::Index r = 3 * static_cast<Eigen::Index>(f);
          draw_segment(img, to_picture(layout, r + k, size, scale), to_picture(layout, r + (k + 1) % 3, size, scale),
                       0.6 * ss, {0, 0, 0}, 0.35);
        }
  // The frame of the unit square.
  const double p = pad(size) * scale, q = (size - pad(size)) * scale;
  const Eigen::Vector2d corners[4] = {{p, p}, {q, p}, {q, q}, {p, q}};
  for (int i = 0; i < 4; ++i) draw_segment(img, corners[i], corners[(i + 1) % 4], 1.0 * ss, kFrame);
  if (o.outlines)
    for (const auto& [r0, r1] : layout.outline)
      draw_segment(img, to_picture(layout, r0, size, scale), to_picture(layout, r1, size, scale), 1.2 * ss, kOutline);
  return downsample(img, ss);
}

}  // namespace paragraph::report
