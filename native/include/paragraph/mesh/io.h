#pragma once
// File input/output. Reading goes into a raw polygon soup (OBJ, PLY, STL and ASCII OFF by our
// own readers, binary OFF through OpenMesh's), so that defects are reported by validate_mesh
// instead of being silently dropped.
#include <array>
#include <string>
#include <vector>

#include "paragraph/mesh/mesh.h"

namespace paragraph {

// Reads a polygon mesh (OBJ, OFF, PLY, STL, chosen by extension) and triangulates every n-gon
// (ear clipping in the polygon's best-fit plane, so non-convex polygons work); polygon_ids holds
// the file's face index of each triangle. Vertices are kept as in the file (STL corners are welded
// where their coordinates are equal), unreferenced ones included; nothing is repaired: defects are left for
// validate_mesh. A face of fewer than 3 corners becomes a triangle repeating a vertex (OBJ: an
// error naming its line). Throws IOError naming the path if the file is missing, of an unknown
// format, or unreadable, and for OBJ, ASCII PLY, ASCII STL and ASCII OFF the line of a malformed
// record (binary PLY and STL: what the data lacks).
TriMesh read_mesh(const std::string& path);

// Writes text to path atomically: a temporary file beside it, renamed over it on success, so a
// failed run never leaves a half-written file. Throws IOError.
void write_file_atomic(const std::string& path, const std::string& contents);

// Writes an ASCII PLY with one RGB color per face (0..255), atomically.
void write_colored_ply(const std::string& path, const TriMesh& mesh,
                       const std::vector<std::array<unsigned char, 3>>& face_colors);

// Writes a triangle mesh as an OBJ file (vertices with 17 significant digits), atomically.
void write_obj(const std::string& path, const TriMesh& mesh);

}  // namespace paragraph
