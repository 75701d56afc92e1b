#pragma once
// Validation of caller meshes. Every rejection is an InvalidInputError whose message names what
// is wrong, how often, and the first few indices, so a user can find the defect.
#include <string>
#include <vector>

#include "paragraph/mesh/mesh.h"
#include "paragraph/mesh/topology.h"

namespace paragraph {

struct ValidationOptions {
  // A triangle whose doubled area is below this fraction of its longest edge squared is
  // degenerate (zero area or a needle flattened to a segment).
  double degenerate_tolerance = 1e-12;
};

struct ValidationReport {
  int reoriented_faces = 0;       // faces flipped so each component is consistently oriented
  int unreferenced_vertices = 0;  // ignored, not an error
  int components = 0;
  int boundary_loops = 0;
};

// A mesh that passed validation, consistently oriented, with its connectivity.
struct ValidMesh {
  TriMesh mesh;
  Topology topology;
  FaceComponents components;  // the same as face_components(topology), found on the way
  ValidationReport report;
};

// Rejects: an empty mesh, out-of-range indices, NaN/inf coordinates on referenced vertices,
// repeated indices in a face, zero-area faces, repeated faces, non-manifold edges, non-manifold
// vertices, non-orientable components, a polygon_ids array of the wrong size.
ValidMesh validate_mesh(const TriMesh& input, const ValidationOptions& options = {});

}  // namespace paragraph
