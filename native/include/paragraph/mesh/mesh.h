#pragma once
// The triangle mesh as plain arrays: the form data has at the Python and Blender boundary.
#include <Eigen/Core>

namespace paragraph {

using Positions = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;  // #V by 3
using Triangles = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;     // #F by 3

struct TriMesh {
  Positions positions;
  Triangles triangles;
  // #F: the input polygon each triangle came from (an n-gon triangulated by the caller or the
  // reader). Empty means every triangle is its own polygon.
  Eigen::VectorXi polygon_ids;

  int num_vertices() const { return static_cast<int>(positions.rows()); }
  int num_faces() const { return static_cast<int>(triangles.rows()); }
  int polygon_of(int face) const { return polygon_ids.size() ? polygon_ids[face] : face; }
};

}  // namespace paragraph
