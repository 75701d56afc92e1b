#pragma once
// Segmentation of one connected component (internal to the segment stage).
#include <string>
#include <vector>

#include <Eigen/Core>

#include "paragraph/mesh/mesh.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/reeb/band_regions.h"
#include "paragraph/reeb/reeb_graph.h"

namespace paragraph::segment_detail {

// Mean of face-centroid values of f over each face's polygon (its own value when polygon_of_face
// is empty), so a polygon is always labeled, and hence segmented, as one piece.
std::vector<double> polygon_values(const TriMesh& mesh, const Eigen::VectorXd& f,
                                   const std::vector<int>& polygon_of_face);

struct ComponentResult {
  reeb::ReebGraph reeb;               // regions with local face indices
  std::vector<int> primitive_of_face;  // local primitive ids 0..count-1
  int primitive_count = 0;
  std::vector<double> levels;          // the contour levels used (a subset of those asked for)
  std::vector<std::string> notes;
};

// polygon_of_face: empty, or the polygon of each face; a polygon always stays in one region.
// genus: the component's (as ComponentSummary has it), which bounds the handle cuts it needs.
ComponentResult segment_component(const TriMesh& mesh, const Topology& topology,
                                  const std::vector<double>& face_value,
                                  const std::vector<int>& polygon_of_face,
                                  const std::vector<double>& levels, int max_refinement_depth, int genus);

}  // namespace paragraph::segment_detail
