#pragma once
// Contour levels, band regions and the Extended Reeb graph (paper, Section 2.1).
#include <string>
#include <vector>

#include <Eigen/Core>

namespace paragraph::reeb {

// Levels f_1 < ... < f_n near the uniform ones over (min f, max f), each moved to the middle of
// the widest gap between vertex values that reaches within a quarter spacing of it, so that no
// contour is degenerate. Fewer than n come back where two targets share one gap or the values
// leave no room.
std::vector<double> contour_levels(const Eigen::VectorXd& f, int count);

enum class RegionKind {
  Minimum,
  Maximum,
  Regular,
  Saddle,
  DegenerateMinimum,  // two or more contours, all above (e.g. a volcano rim seen from below)
  DegenerateMaximum,  // two or more contours, all below (a volcano rim)
  Boundary,           // holds mesh boundary loops and is not a saddle
  Whole,              // the whole component: no contour crosses it
};
const char* to_string(RegionKind kind);

enum class LoopSide { Lower, Upper, MeshBoundary };

struct RegionLoop {
  std::vector<int> vertices;  // ordered, region on the left
  LoopSide side = LoopSide::Lower;
  int neighbor = -1;          // region across the loop; -1 on the mesh boundary
};

struct Region {
  std::vector<int> faces;
  std::vector<RegionLoop> loops;
  int genus = 0;
  double f_min = 0, f_max = 0;  // range of face-centroid values
  RegionKind kind = RegionKind::Regular;
};

struct ReebNode {
  int region = -1;  // the critical area
  RegionKind kind = RegionKind::Regular;
};

// An arc of the ERG: a chain of regular regions between two critical areas (possibly empty
// when the two critical areas touch).
struct ReebArc {
  int node_a = -1, node_b = -1;
  std::vector<int> regions;  // the regular regions, in order from a to b
};

struct ReebGraph {
  std::vector<Region> regions;  // band regions of the component, after refinement
  std::vector<ReebNode> nodes;
  std::vector<ReebArc> arcs;
  int cycles = 0;  // independent cycles: arcs - nodes + connected parts
};

}  // namespace paragraph::reeb
