#pragma once
// OBJ text of an atlas: positions, one texture coordinate per face corner (equal ones shared) and
// faces `f v/vt`. Either the input's polygons (a quad stays a quad) or the segmented triangles.
#include <string>

#include "paragraph/mesh/mesh.h"
#include "paragraph/param/charts.h"
#include "paragraph/segment/segmentation.h"

namespace paragraph::report {

struct UvObjStats {
  int vertices = 0;   // `v` lines
  int uvs = 0;        // distinct `vt` lines
  int faces = 0;      // `f` lines
  // polygons whose outline could not be recovered, or that read_mesh would split into other
  // triangles than the atlas's: as triangles
  int polygons_written_as_triangles = 0;
  int polygons_split_by_seams = 0;        // polygons in two charts or cut by a seam: as triangles
};

// The input's polygons with the atlas UVs. Polygon p is the set of faces f of segmentation.mesh
// with input.polygon_of(segmentation.source_face[f]) == p, written in polygon-id (file) order
// and in the segmented mesh's orientation (so uv triangles stay counter-clockwise); its outline
// is recovered from its triangles, and it starts at the corner from which read_mesh splits it
// into those triangles again (the UVs were measured on them). Vertices are those of segmentation.mesh, which in edges mode
// are the input's. Precondition: the segmentation was made in edges mode (no vertex inserted).
// A polygon whose triangles lie in two charts, or one of whose corners would need two UVs (a
// seam through the polygon, where a cut found no other way), is written as its triangles, which
// keep every uv, and counted in stats.
std::string uv_obj_polygons(const Segmentation& segmentation, const TriMesh& input,
                            const param::Atlas& atlas, UvObjStats* stats = nullptr);

// The triangles of segmentation.mesh (split triangles included in exact mode) with the atlas
// UVs. Throws InvalidInputError if atlas.corner_uv does not have 3 rows per face.
std::string uv_obj_triangles(const Segmentation& segmentation, const param::Atlas& atlas,
                             UvObjStats* stats = nullptr);

}  // namespace paragraph::report
