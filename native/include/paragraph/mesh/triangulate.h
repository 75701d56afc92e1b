#pragma once
// Polygons as triangles: ear clipping of one polygon, the outline of a triangulated polygon, and
// mending the triangulations that left a polygon a triangle of zero area.
#include <array>
#include <vector>

#include "paragraph/mesh/mesh.h"

namespace paragraph {

// Appends the triangles of polygon `corners` (vertex indices in order, positions by index) to
// `out`, by ear clipping in the plane of its Newell normal, so that non-convex polygons work and
// a flat corner (three vertices in a line, up to validate_mesh's tolerance) is an ear only when
// no other corner is. Falls back to a fan when the polygon
// is degenerate or no ear is left (self-intersecting input). An n-gon gives n - 2 triangles; a
// face of fewer than 3 corners one triangle repeating a vertex.
void triangulate_polygon(const std::vector<int>& corners, const Positions& positions,
                         std::vector<std::array<int, 3>>& out);

// The outline of a polygon from its triangles (faces of mesh, all oriented alike): the directed
// edges whose reverse is not among them, chained. Empty if they do not form one simple cycle.
std::vector<int> polygon_outline(const TriMesh& mesh, const std::vector<int>& faces);

// True if the triangle of vertices i, j, k has zero area by validate_mesh's test: its doubled
// area at most tolerance times its longest edge squared (ValidationOptions::degenerate_tolerance).
bool is_flat_triangle(const Positions& positions, int i, int j, int k, double tolerance);

// Triangulates again, by ear clipping of its outline, every polygon (mesh.polygon_ids) whose
// triangulation holds a triangle of zero area while the polygon itself has none to hold: a
// quad with three corners in a line, which Blender's tessellation may split along the line.
// The polygon keeps its corners and its number of triangles, in the same rows. Returns the
// polygons changed, ascending; a polygon that has no simple outline, or whose ear clipping is
// flat too, is left as it was (validate_mesh then reports it).
std::vector<int> mend_flat_polygons(TriMesh& mesh, double tolerance);

}  // namespace paragraph
