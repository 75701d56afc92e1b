#pragma once
// Pieces of a surface that are topological disks of bounded curvature, grown face by face: the
// charts of last resort for a primitive that no contour of f splits cleanly (a primitive that
// kept many handles, such as the struts of a wireframe, where cutting the handles open leaves
// one chart folded around all of them). A disk whose interior holds little Gaussian curvature
// flattens with little stretch once its boundary is free; a developable tube, however long,
// is one piece, rolled open along a line of edges.
#include <optional>
#include <vector>

#include "paragraph/mesh/mesh.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/param/metrics.h"

namespace paragraph::param::detail {

struct DiskGrowthOptions {
  // A piece takes a vertex inside only while the absolute angle deficits of its inside
  // vertices add up to at most this (radians).
  double max_curvature = 1.0;
  // ... and stops once it holds this much 3D area (if > 0): a developable strip wound round a
  // strut (a wireframe's, triangulated) takes nothing inside against the budget, yet its flat
  // map overlaps itself unless it is shorter.
  double max_area = 0;
};

// A partition of `faces` (faces of mesh, whose topology is t) into pieces, each a topological
// disk: one boundary loop and no handle, as a set of faces glued along their shared edges.
// Each piece grows from the lowest-numbered face not yet taken, nearest faces first, by
// faces that keep it a disk and within the curvature budget and area, and that leave no vertex
// on its boundary with a full turn of angle or more in the piece. Deterministic.
std::vector<std::vector<int>> grow_disks(const TriMesh& mesh, const Topology& t, const std::vector<int>& faces,
                                         const DiskGrowthOptions& options = {});

// The isometric unfolding of a developable disk: one whose inside vertices, if any, are flat
// (their angles add up to a full turn, up to rounding), as strips, grown pieces of thin walls
// and struts, and flat caps are. Its triangles are laid out one after the other across their
// shared edges, each vertex where the first of its triangles puts it. Empty if an inside
// vertex is not flat. The unfolding may overlap itself: the caller checks.
std::optional<UVs> unfold_developable_disk(const TriMesh& chart, const Topology& t);

}  // namespace paragraph::param::detail
