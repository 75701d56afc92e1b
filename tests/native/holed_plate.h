#pragma once
// Test helper: a bumpy n x n plate with eight square holes, as charts with many loops need.
#include <cmath>
#include <vector>

#include <Eigen/Core>

#include "paragraph/mesh/mesh.h"

namespace paragraph {

// The plate z = 0.2 sin(3x) cos(2y) over [0, 1]^2 on an n x n grid, without the triangles whose
// centres fall into one of eight square holes (centre x, y and half side), its vertices
// numbered as its triangles first meet them; source, if given, gets each vertex's grid index.
inline TriMesh holed_plate(int n, std::vector<int>* source = nullptr) {
  std::vector<Eigen::Vector3d> grid;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double x = static_cast<double>(j) / (n - 1), y = static_cast<double>(i) / (n - 1);
      grid.emplace_back(x, y, 0.2 * std::sin(3 * x) * std::cos(2 * y));
    }
  const double holes[8][3] = {{0.840, 0.279, 0.022}, {0.401, 0.869, 0.024}, {0.582, 0.523, 0.038},
                               {0.747, 0.694, 0.035}, {0.302, 0.238, 0.048}, {0.815, 0.479, 0.046},
                               {0.232, 0.391, 0.043}, {0.456, 0.558, 0.023}};
  auto in_hole = [&](double x, double y) {
    for (const auto& h : holes)
      if (std::abs(x - h[0]) < h[2] && std::abs(y - h[1]) < h[2]) return true;
    return false;
  };
  std::vector<Eigen::Vector3i> faces;
  for (int i = 0; i + 1 < n; ++i)
    for (int j = 0; j + 1 < n; ++j) {
      const int a = i * n + j, b = a + 1, c = a + n, d = c + 1;
      const Eigen::Vector3i quad[2] = {(i + j) % 2 ? Eigen::Vector3i(a, b, d) : Eigen::Vector3i(a, b, c),
                                       (i + j) % 2 ? Eigen::Vector3i(a, d, c) : Eigen::Vector3i(b, d, c)};
      for (const Eigen::Vector3i& f : quad) {
        const Eigen::Vector3d centre = (grid[f[0]] + grid[f[1]] + grid[f[2]]) / 3;
        if (!in_hole(centre.x(), centre.y())) faces.push_back(f);
      }
    }
  std::vector<int> local(grid.size(), -1), from_grid;
  TriMesh plate;
  plate.triangles.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      int& l = local[faces[f][k]];
      if (l < 0) {
        l = static_cast<int>(from_grid.size());
        from_grid.push_back(faces[f][k]);
      }
      plate.triangles(static_cast<Eigen::Index>(f), k) = l;
    }
  plate.positions.resize(static_cast<Eigen::Index>(from_grid.size()), 3);
  for (size_t v = 0; v < from_grid.size(); ++v) plate.positions.row(v) = grid[from_grid[v]].transpose();
  if (source) *source = std::move(from_grid);
  return plate;
}

}  // namespace paragraph
