#pragma once
// Test helper: a TriMesh from lists of points and triangles, as the shape builders of the tests
// make them.
#include <vector>

#include <Eigen/Core>

#include "paragraph/mesh/mesh.h"

namespace paragraph {

inline TriMesh mesh_from_lists(const std::vector<Eigen::Vector3d>& points, const std::vector<Eigen::Vector3i>& faces) {
  TriMesh m;
  m.positions.resize(static_cast<Eigen::Index>(points.size()), 3);
  for (size_t v = 0; v < points.size(); ++v) m.positions.row(v) = points[v].transpose();
  m.triangles.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) m.triangles.row(f) = faces[f].transpose();
  return m;
}

}  // namespace paragraph
