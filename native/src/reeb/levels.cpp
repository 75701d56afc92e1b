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
  for (int i = 1; i <= count; ++i) {
    double level = lo + (hi - lo) * i / (count + 1);
    // A level through (or very near) a vertex value gives a degenerate contour and, in exact
    // mode, slivers: snap it to the middle of the gap between vertex values that holds it.
    auto it = std::upper_bound(sorted.begin(), sorted.end(), level);
    if (it == sorted.begin() || it == sorted.end()) continue;
    level = 0.5 * (*(it - 1) + *it);
    if (!(level > *(it - 1) && level < *it)) continue;  // equal neighbours: no room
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
