#pragma once
// A free-boundary conformal start for the relaxation of a disk chart, in the manner of
// boundary-first flattening (Sawhney and Crane 2017): the conformal scale factor u that keeps
// every boundary edge its length and makes the interior flat (a Poisson problem with u = 0 on
// the boundary), the boundary curvature that this scaling implies (the Dirichlet-to-Neumann map
// of u), a polygon with those lengths and turning angles, closed by the least change of its edge
// lengths (where it crosses itself, one turning partly as a circle would), and the interior: the harmonic extension of that polygon with the cotangent weights
// (boundary-first flattening's own), or where that folds, a barycentric map inside it.
//
// Mapping to a circle puts most of a chart's distortion into a shape the chart does not have; the
// relaxation then spends most of its steps undoing it. From this start it has only the
// conformal map's area distortion left to even out. The polygon need not be convex, so the
// interior map is checked exactly and the start refused when neither interior is injective.
#include <optional>
#include <string>
#include <vector>

#include "paragraph/mesh/mesh.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/param/barycentric.h"

namespace paragraph::param::detail {

struct FlattenOptions {
  // The harmonic interior first. It is the better start for the relaxation (on fertility as
  // one chart, relaxed L2 1.034 -> 1.030) and, with no weights to compute and a symmetric
  // system, half as costly (the 590k torus's coarse chart: 95 -> 43 ms); where it folds, the
  // barycentric one is computed after it.
  bool harmonic = true;
  WeightKind weights = WeightKind::ShapePreserving;  // of the barycentric interior
  std::vector<int> tips;  // boundary vertices where a slit ends (its two sides meet)
};

struct FlattenResult {
  std::optional<UVs> uv;  // one row per vertex, injective; empty when refused
  bool harmonic_folded = false;  // the harmonic interior was tried and not injective
  // The conformal boundary polygon crossed itself: the start was refused, or (uv given) its
  // boundary curvature is `blend` times the conformal map's, the rest a circle's.
  bool polygon_crossed = false;
  double blend = 1;
  std::string refused;    // why there is no start (a closing that collapses an edge, a solve, an overlap)
};

// mesh: a disk whose boundary is `loop` (vertex indices in boundary order).
FlattenResult flatten_boundary_first(const TriMesh& mesh, const Topology& topology, const std::vector<int>& loop,
                                     const FlattenOptions& options = {});

}  // namespace paragraph::param::detail
