#include <algorithm>
#include <cmath>

#include "paragraph/errors.h"
#include "paragraph/reeb/reeb_graph.h"

namespace paragraph::reeb {

std::vector<double> contour_levels(const Eigen::VectorXd& f, int count) {
  if (count < 0) throw InvalidInputError("contour levels: count must be >= 0, got " + std::to_string(count));
  std::vector<double> levels;
  if (f.size() == 0 || count == 0) return levels;
  std::vector<double> sorted(f.data(), f.data() + f.size());
  std::sort(sorted.begin(), sorted.end());
  const double lo = sorted.front(), hi = sorted.back();
  if (!(hi > lo)) return levels;
  const double spacing = (hi - lo) / (count + 1);
  for (int i = 1; i <= count; ++i) {
    const double target = lo + spacing * i;
    // A level through (or very near) a vertex value gives a degenerate contour and, in exact
    // mode, slivers: an edge from that vertex is split a hair from it. Take the middle of the
    // widest gap between vertex values within a quarter spacing of the target, so that the
    // level keeps as far from every vertex value as the sampling allows (meshes whose values
    // come in near-equal clusters, such as repeated turns of a helix, would otherwise get a
    // level between two members of one cluster).
    auto first = std::lower_bound(sorted.begin(), sorted.end(), target - 0.25 * spacing);
    auto last = std::upper_bound(sorted.begin(), sorted.end(), target + 0.25 * spacing);
    if (first != sorted.begin()) --first;  // the gaps that reach into the window from outside
    if (last == sorted.end()) --last;
    // Only gaps with a double strictly inside count: between values a unit in the last place
    // apart (a flat part whose ties were broken, as CGAL's boeing.off under height) the middle
    // rounds onto a vertex value, and exact mode then inserted vertices onto old ones.
    double level = target, widest = -1;
    for (auto it = first; it != last; ++it) {
      const double gap = *(it + 1) - *it, middle = 0.5 * (*it + *(it + 1));
      if (gap > widest && middle > *it && middle < *(it + 1)) {
        widest = gap;
        level = middle;
      }
    }
    if (!(widest > 0)) continue;  // all values equal here, or a unit apart: no room
    if (levels.empty() || level > levels.back()) levels.push_back(level);
  }
  return levels;
}

const char* to_string(RegionKind kind) {
  switch (kind) {
    case RegionKind::Minimum: return "minimum";
    case RegionKind::Maximum: return "maximum";
    case RegionKind::Regular: return "regular";
    case RegionKind::Saddle: return "saddle";
    case RegionKind::DegenerateMinimum: return "degenerate_minimum";
    case RegionKind::DegenerateMaximum: return "degenerate_maximum";
    case RegionKind::Boundary: return "boundary";
    case RegionKind::Whole: return "whole";
  }
  return "unknown";
}

}  // namespace paragraph::reeb
