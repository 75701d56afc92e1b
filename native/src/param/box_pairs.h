#pragma once
// Pairs of overlapping axis-aligned boxes through a uniform grid (internal to the param stage:
// the injectivity tests and the relaxation's boundary barrier share it).
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace paragraph::param::detail {

struct Box {
  double x0, y0, x1, y1;
};

// Calls visit(i, j), i < j, once for every pair of boxes that overlap (closed), using a uniform
// grid of about boxes.size() cells. Stops and returns true as soon as visit returns true.
template <class Visit>
bool for_each_overlapping_pair(const std::vector<Box>& boxes, Visit&& visit) {
  const int n = static_cast<int>(boxes.size());
  if (n < 2) return false;
  double X0 = std::numeric_limits<double>::infinity(), Y0 = std::numeric_limits<double>::infinity(), X1 = -std::numeric_limits<double>::infinity(), Y1 = -std::numeric_limits<double>::infinity();
  for (const Box& b : boxes) {
    X0 = std::min(X0, b.x0);
    Y0 = std::min(Y0, b.y0);
    X1 = std::max(X1, b.x1);
    Y1 = std::max(Y1, b.y1);
  }
  const double W = X1 - X0, H = Y1 - Y0;
  int nx = 1, ny = 1;
  if (W > 0 && H > 0) {
    const double cell = std::sqrt(W * H / n);
    nx = static_cast<int>(std::clamp(std::ceil(W / cell), 1.0, static_cast<double>(n)));
    ny = static_cast<int>(std::clamp(std::ceil(H / cell), 1.0, static_cast<double>(n)));
  } else if (W > 0) {
    nx = n;
  } else if (H > 0) {
    ny = n;
  }
  // Monotone in the coordinate, so a box's cell range contains the cell of any point in it.
  auto cx = [&](double x) {
    if (nx == 1) return 0;
    return std::clamp(static_cast<int>((x - X0) / W * nx), 0, nx - 1);
  };
  auto cy = [&](double y) {
    if (ny == 1) return 0;
    return std::clamp(static_cast<int>((y - Y0) / H * ny), 0, ny - 1);
  };
  const size_t cells = static_cast<size_t>(nx) * ny;
  std::vector<size_t> start(cells + 1, 0);
  for (const Box& b : boxes)
    for (int j = cy(b.y0); j <= cy(b.y1); ++j)
      for (int i = cx(b.x0); i <= cx(b.x1); ++i) ++start[static_cast<size_t>(j) * nx + i + 1];
  for (size_t c = 0; c < cells; ++c) start[c + 1] += start[c];
  std::vector<int> items(start[cells]);
  std::vector<size_t> fill(start.begin(), start.end() - 1);
  for (int k = 0; k < n; ++k) {
    const Box& b = boxes[k];
    for (int j = cy(b.y0); j <= cy(b.y1); ++j)
      for (int i = cx(b.x0); i <= cx(b.x1); ++i) items[fill[static_cast<size_t>(j) * nx + i]++] = k;
  }
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const size_t c = static_cast<size_t>(j) * nx + i;
      for (size_t a = start[c]; a < start[c + 1]; ++a) {
        const Box& ba = boxes[items[a]];
        for (size_t b = a + 1; b < start[c + 1]; ++b) {
          const Box& bb = boxes[items[b]];
          if (ba.x0 > bb.x1 || bb.x0 > ba.x1 || ba.y0 > bb.y1 || bb.y0 > ba.y1) continue;
          // Visit the pair only in the cell holding the lower-left corner of the boxes' overlap.
          if (cx(std::max(ba.x0, bb.x0)) != i || cy(std::max(ba.y0, bb.y0)) != j) continue;
          if (visit(std::min(items[a], items[b]), std::max(items[a], items[b]))) return true;
        }
      }
    }
  }
  return false;
}

}  // namespace paragraph::param::detail
