#pragma once
// Measures of a TriMesh's faces that several stages take (fields' sampling, the charts, the
// report).
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "paragraph/mesh/mesh.h"

namespace paragraph {

// The 3D area of face f.
inline double triangle_area(const TriMesh& mesh, int f) {
  const Eigen::Vector3d a = mesh.positions.row(mesh.triangles(f, 0)).transpose();
  const Eigen::Vector3d b = mesh.positions.row(mesh.triangles(f, 1)).transpose();
  const Eigen::Vector3d c = mesh.positions.row(mesh.triangles(f, 2)).transpose();
  return 0.5 * (b - a).cross(c - a).norm();
}

}  // namespace paragraph
