#pragma once
// Distortion and validity of a parameterization (paper, Table 2; Sander, Snyder, Gortler and
// Hoppe 2001): per-triangle and per-chart L2 / L-infinity stretch, angle and area distortion,
// and injectivity decided with exact orientation predicates.
#include <vector>

#include <Eigen/Core>

#include "paragraph/mesh/mesh.h"

namespace paragraph::param {

using UVs = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;  // #V (or 3#F) by 2

// Exact sign of the orientation of (a, b, c): +1 counter-clockwise, -1 clockwise, 0 collinear.
// Exact for all finite doubles (no rounding can flip the sign).
int orient2d(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c);

struct TriangleStretch {
  double l2 = 0, linf = 0;  // Sander's stretch of the map uv -> 3D; +inf for a degenerate uv
};
TriangleStretch triangle_stretch(const Eigen::Vector3d& q1, const Eigen::Vector3d& q2,
                                 const Eigen::Vector3d& q3, const Eigen::Vector2d& p1,
                                 const Eigen::Vector2d& p2, const Eigen::Vector2d& p3);

struct DistortionReport {
  double l2 = 0;              // sqrt(sum L2(T)^2 A3D(T) / sum A3D(T)), raw (paper's scale)
  double linf = 0;            // max over triangles, raw
  double l2_normalized = 0;   // l2 * sqrt(sum A_uv / sum A3D): 1 means isometric
  double linf_normalized = 0;
  double area_3d = 0, area_uv = 0;
  double angle_distortion = 0;  // area-weighted mean of (sigma1/sigma2 + sigma2/sigma1)/2, 1 = conformal
  double area_distortion = 0;   // area-weighted mean of max(r, 1/r), r = normalized area ratio, 1 = equiareal
  int flipped = 0;              // uv triangles with negative orientation (exact)
  int degenerate = 0;           // uv triangles with zero area (exact)
};

// uv: one row per vertex of `mesh` (corner_uvs == false) or one row per corner, 3f + c
// (corner_uvs == true). faces: the triangles to measure (all when empty).
DistortionReport measure_distortion(const TriMesh& mesh, const UVs& uv, bool corner_uvs,
                                    const std::vector<int>& faces = {});

// Per-vertex L2 stretch (area-weighted root mean square over incident triangles), used to
// reweight barycentric maps. Rows of uv are per vertex.
Eigen::VectorXd vertex_stretch(const TriMesh& mesh, const UVs& uv);

struct InjectivityReport {
  int flipped = 0, degenerate = 0;
  bool boundary_simple = true;      // the chart boundary polygon does not self-intersect
  std::vector<int> bad_faces;       // first few flipped or degenerate faces
  bool injective() const { return flipped == 0 && degenerate == 0 && boundary_simple; }
};

// Injectivity of a disk chart: every triangle positively oriented and the boundary loop (chart
// vertex indices, in order) a simple polygon. Exact predicates throughout.
InjectivityReport check_injective(const Triangles& triangles, const UVs& uv,
                                  const std::vector<int>& boundary_loop);

// True when no two of the given triangles (per-corner uv rows 3f+c) overlap with positive area:
// for checking a packed atlas. Runs in O(n log n) expected time with a grid.
bool atlas_overlaps(const UVs& corner_uv, const std::vector<std::vector<int>>& chart_faces,
                    std::vector<std::pair<int, int>>* overlapping_charts = nullptr);

}  // namespace paragraph::param
