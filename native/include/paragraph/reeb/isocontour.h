#pragma once
// Exact iso-contours (paper, Figure 5): inserts a vertex wherever a level crosses an edge and
// splits the crossed triangles (a triangle and a quadrilateral, the quadrilateral along its
// shorter diagonal), so every contour becomes a chain of mesh edges.
#include <vector>

#include <Eigen/Core>

#include "paragraph/mesh/mesh.h"

namespace paragraph::reeb {

// Splits mesh along f = level for every level. f gains the (exact) level value at each new
// vertex; parent_face (in/out, one entry per face) keeps for every face the face it came from.
// Faces whose polygon ids are set lose them: a split polygon is no longer one polygon.
// Precondition: no vertex value equals a level (contour_levels ensures it).
void insert_isocontours(TriMesh& mesh, Eigen::VectorXd& f, const std::vector<double>& levels,
                        std::vector<int>& parent_face);

}  // namespace paragraph::reeb
