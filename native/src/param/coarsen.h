#pragma once
// Coarse-to-fine relaxation of large charts (in the manner of Sander, Snyder, Gortler and Hoppe's
// texture mapping of progressive meshes, 2001). Every step of the relaxation (relax.h) solves a
// system over the whole chart, and a 300k-vertex chart needs a dozen of them: most of what those
// steps even out is distortion at the scale of the chart, which a chart of 15k vertices shows as
// well. So a large chart is coarsened by half-edge collapses of its interior vertices, the coarse
// chart is flattened and relaxed, and the collapses are undone one by one, each vertex put back
// inside its star where its triangles keep their orientation and then moved to lower its star's
// symmetric Dirichlet energy. The boundary is never collapsed: the fine chart's boundary is the
// coarse chart's, so a map that flips no triangle stays globally injective.
#include <optional>
#include <vector>

#include "paragraph/mesh/mesh.h"
#include "paragraph/param/charts.h"
#include "paragraph/param/metrics.h"

namespace paragraph::param::detail {

struct CoarsenOptions {
  int target_vertices = 20000;  // stop at about this many vertices (the boundary stays whole)
  // ... but keep at least this many times the vertices that are never collapsed (the kept ones
  // and their neighbours): a coarse chart that is mostly boundary has too few triangles inside
  // to give its boundary the right shape.
  int held_multiple = 3;
  // ... but beyond held_limit vertices (if > 0) only as many as that or held_multiple_beyond
  // times the held vertices, whichever is more: a long boundary would otherwise make the coarse
  // chart, and with it the relaxation, three times as large as the boundary's band.
  int held_limit = 0;
  int held_multiple_beyond = 2;
  // A collapse may not turn a triangle's 3D normal by more than this (cosine), nor leave a
  // triangle below this shape quality (4 sqrt(3) area / sum of squared edges; 1 is equilateral)
  // where it was above it.
  double min_normal_cosine = 0.3;
  double min_quality = 0.3;
};

// A third of the chart's vertices, but at most options.coarse_chart_vertices (at least 100);
// the held vertices may raise that by a third at most.
CoarsenOptions coarsen_options(const ChartOptions& options, int chart_vertices);

// The chart at its coarsest and the record of the collapses that led there.
struct CoarseChart {
  TriMesh mesh;                // the surviving vertices (at their own positions) and triangles
  std::vector<int> to_fine;    // coarse vertex -> chart vertex
  std::vector<int> to_coarse;  // chart vertex -> coarse vertex, or -1 if collapsed
  // The record, for prolong_chart: the chart's triangles at the coarsest level (collapsed
  // vertices replaced), which of them are left, and per collapse of v into u the corners
  // (3 face + corner) that held v.
  Triangles triangles;
  std::vector<char> alive;
  struct Collapse {
    int v = -1, u = -1;
    int begin = 0, end = 0;  // its corners in `corners`
  };
  std::vector<Collapse> collapses;
  std::vector<int> corners;
  // Round r's collapses are collapses[rounds[r] .. rounds[r + 1]): within a round no collapsed
  // vertex is in another's star, so a round can be undone in any order, or in parallel.
  std::vector<int> rounds;

  // Chart vertices the coarsening kept (a boundary loop, say) as coarse chart vertices.
  std::vector<int> coarse_vertices(const std::vector<int>& chart_vertices) const {
    std::vector<int> out;
    out.reserve(chart_vertices.size());
    for (int v : chart_vertices) out.push_back(to_coarse[v]);
    return out;
  }
  // A map of the chart restricted to the coarse chart's vertices.
  UVs coarse_rows(const UVs& chart_uv) const {
    UVs out(static_cast<Eigen::Index>(to_fine.size()), 2);
    for (size_t i = 0; i < to_fine.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = chart_uv.row(to_fine[i]);
    return out;
  }
};

// Collapses interior vertices of a manifold chart into a neighbour, shortest edges first, in
// rounds of collapses with disjoint stars, until target_vertices remain or no collapse is
// allowed. Collapses keep the chart's topology (the link condition) and its shape (options);
// the kept vertices (keep[v] != 0: the boundary, for prolong_chart's guarantee) and their
// neighbours are never collapsed, nor is any boundary vertex, kept or not.
// With uv (an injective map of the chart), a collapse must also keep every triangle's
// orientation in it, so that the coarse chart's rows of uv are an injective map of it too.
CoarseChart coarsen_chart(const TriMesh& chart, const std::vector<char>& keep, const CoarsenOptions& options = {},
                          const UVs* uv = nullptr);

// Puts v back into the corners of triangles that collapse c took from it (coarse.triangles
// as replayed so far, every later collapse undone).
inline void undo_collapse(const CoarseChart& coarse, const CoarseChart::Collapse& c, Triangles& tris) {
  for (int i = c.begin; i < c.end; ++i) tris(coarse.corners[i] / 3, coarse.corners[i] % 3) = c.v;
}

// A triangle's 3D area and the gradients of its barycentric coordinates in a frame of its own
// plane: the Jacobian of a map with corner images uv_i is J = sum_i uv_i g_i^T.
struct FaceFrame {
  double area = 0;
  Eigen::Matrix<double, 3, 2> g;
};

// What prolong_chart's sweeps need of the chart alone, not of any uv (so that it can be made on
// one core while the other maps the coarse chart): each vertex's triangles, each triangle's
// frame, and the vertices that are not kept, by the half of the chart they move in (own) or on
// the seam between the halves.
struct SweepPlan {
  std::vector<int> offset, incident;  // the triangles of v: incident[offset[v] .. offset[v + 1])
  std::vector<FaceFrame> frames;
  std::vector<int> own[2], seam;
};
SweepPlan plan_sweeps(const TriMesh& chart, const std::vector<char>& keep);

// The chart's uv from an injective coarse_uv of coarse.mesh: the collapses undone in reverse,
// each vertex placed where its star keeps its orientation and then moved to lower its star's
// energy, followed by `sweeps` rounds of such moves over every vertex not kept (after the
// first, only over those the previous round moved by more than 1% of their star). The kept
// vertices stay where coarse_uv puts them. Empty if a vertex could not be put back without
// flipping a triangle (the caller then relaxes the chart at full size). plan: plan_sweeps of
// the chart and keep, made here if not given.
std::optional<UVs> prolong_chart(const TriMesh& chart, const std::vector<char>& keep, const CoarseChart& coarse,
                                 const UVs& coarse_uv, int sweeps = 2, const SweepPlan* plan = nullptr);

// The chart's uv from any coarse_uv, each collapsed vertex put back at the mean of its star's
// other corners: no orientation kept, for guiding searches (a cut near a segment's pre-image).
UVs interpolate_chart(const TriMesh& chart, const CoarseChart& coarse, const UVs& coarse_uv);

}  // namespace paragraph::param::detail
