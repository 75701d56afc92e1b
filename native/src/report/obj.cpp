#include "paragraph/report/obj.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <unordered_map>
#include <utility>
#include <vector>

#include "paragraph/errors.h"
#include "paragraph/mesh/triangulate.h"

namespace paragraph::report {
namespace {

std::string format_g17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

void check_corner_uv(const Segmentation& seg, const param::Atlas& atlas) {
  if (atlas.corner_uv.rows() != 3 * static_cast<Eigen::Index>(seg.mesh.num_faces()))
    throw InvalidInputError("OBJ export: the atlas has " + std::to_string(atlas.corner_uv.rows()) +
                            " corner UVs for " + std::to_string(seg.mesh.num_faces()) +
                            " triangles (3 per triangle expected)");
  for (Eigen::Index r = 0; r < atlas.corner_uv.rows(); ++r)
    if (!std::isfinite(atlas.corner_uv(r, 0)) || !std::isfinite(atlas.corner_uv(r, 1)))
      throw InvalidInputError("OBJ export: the UV of corner " + std::to_string(r % 3) + " of triangle " +
                              std::to_string(r / 3) + " is not finite");
}

// Shared `vt` lines: equal (bitwise) UVs get one index, in the order first seen. Hashed: with an
// ordered map the lookups took half a second of writing the cow subdivided three times (375k
// faces, 1.1 million corners).
class UvTable {
 public:
  explicit UvTable(int expected) { ids_.reserve(static_cast<size_t>(std::max(expected, 0))); }
  int index(double u, double v) {
    std::pair<uint64_t, uint64_t> key;
    const double nu = u == 0 ? 0.0 : u, nv = v == 0 ? 0.0 : v;  // -0 and +0 are one vt
    std::memcpy(&key.first, &nu, sizeof nu);
    std::memcpy(&key.second, &nv, sizeof nv);
    const auto [it, inserted] = ids_.emplace(key, static_cast<int>(ids_.size()));
    if (inserted) text_ += "vt " + format_g17(nu) + ' ' + format_g17(nv) + '\n';
    return it->second;
  }
  const std::string& text() const { return text_; }
  int size() const { return static_cast<int>(ids_.size()); }

 private:
  struct BitsHash {
    size_t operator()(const std::pair<uint64_t, uint64_t>& key) const {
      // splitmix64's finalizer over both words: the bit patterns of nearby doubles differ
      // mostly in their low bits.
      uint64_t h = key.first * 0x9E3779B97F4A7C15ull ^ (key.second + 0x632BE59BD9B4E019ull);
      h ^= h >> 30;
      h *= 0xBF58476D1CE4E5B9ull;
      h ^= h >> 27;
      h *= 0x94D049BB133111EBull;
      return static_cast<size_t>(h ^ (h >> 31));
    }
  };
  std::unordered_map<std::pair<uint64_t, uint64_t>, int, BitsHash> ids_;
  std::string text_;
};

std::string vertex_lines(const TriMesh& mesh) {
  std::string s;
  s.reserve(static_cast<size_t>(mesh.num_vertices()) * 60);
  for (int v = 0; v < mesh.num_vertices(); ++v)
    s += "v " + format_g17(mesh.positions(v, 0)) + ' ' + format_g17(mesh.positions(v, 1)) + ' ' +
         format_g17(mesh.positions(v, 2)) + '\n';
  return s;
}

// Chart of every face of the segmented mesh (-1: in no chart).
std::vector<int> chart_of_face(const Segmentation& seg, const param::Atlas& atlas) {
  std::vector<int> chart(static_cast<size_t>(seg.mesh.num_faces()), -1);
  for (size_t c = 0; c < atlas.charts.size(); ++c)
    for (const int f : atlas.charts[c].face_source)
      if (f >= 0 && f < seg.mesh.num_faces()) chart[static_cast<size_t>(f)] = static_cast<int>(c);
  return chart;
}


// The corner of `outline` (the polygon of triangles `faces`) to start the polygon's `f` line at
// so that read_mesh, triangulating it again, gives back these very triangles (the ones its UVs
// were made and measured on), or -1 if no start does. Ear clipping takes the first corner's ear
// first where it can, and a quad read from a file starts one corner after its first triangle's.
int start_reproducing(const TriMesh& mesh, const std::vector<int>& faces, const std::vector<int>& outline) {
  auto canonical = [](std::array<int, 3> t) {
    std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
    return t;
  };
  std::vector<std::array<int, 3>> wanted;
  for (const int f : faces) wanted.push_back(canonical({mesh.triangles(f, 0), mesh.triangles(f, 1), mesh.triangles(f, 2)}));
  std::sort(wanted.begin(), wanted.end());
  const size_t n = outline.size();
  const size_t first = static_cast<size_t>(std::find(outline.begin(), outline.end(), mesh.triangles(faces[0], 1)) - outline.begin());
  std::vector<int> rotated(n);
  std::vector<std::array<int, 3>> got;
  // A few starts at most: the first is right for a polygon read_mesh split, and ear clipping a
  // large n-gon from every corner would cost O(n^3) for one that no start reproduces.
  for (size_t i = 0; i < std::min<size_t>(n, 8); ++i) {
    const size_t start = (first + i) % n;
    for (size_t k = 0; k < n; ++k) rotated[k] = outline[(start + k) % n];
    got.clear();
    triangulate_polygon(rotated, mesh.positions, got);
    for (auto& t : got) t = canonical(t);
    std::sort(got.begin(), got.end());
    if (got == wanted) return static_cast<int>(start);
  }
  return -1;
}

}  // namespace

std::string uv_obj_polygons(const Segmentation& seg, const TriMesh& input, const param::Atlas& atlas,
                            UvObjStats* stats) {
  check_corner_uv(seg, atlas);
  const TriMesh& mesh = seg.mesh;
  if (static_cast<int>(seg.source_face.size()) != mesh.num_faces())
    throw InvalidInputError("OBJ export: the segmentation has no source face per triangle");
  const std::vector<int> chart = chart_of_face(seg, atlas);

  int num_polygons = 0;
  std::vector<int> polygon(static_cast<size_t>(mesh.num_faces()));
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const int src = seg.source_face[static_cast<size_t>(f)];
    if (src < 0 || src >= input.num_faces())
      throw InvalidInputError("OBJ export: triangle " + std::to_string(f) + " has no input face");
    polygon[static_cast<size_t>(f)] = input.polygon_of(src);
    num_polygons = std::max(num_polygons, polygon[static_cast<size_t>(f)] + 1);
  }
  std::vector<std::vector<int>> faces_of(static_cast<size_t>(num_polygons));
  for (int f = 0; f < mesh.num_faces(); ++f) faces_of[static_cast<size_t>(polygon[static_cast<size_t>(f)])].push_back(f);

  UvTable uvs(mesh.num_vertices());  // about one vt per vertex, more along the seams
  UvObjStats st;
  std::string face_text;
  for (int p = 0; p < num_polygons; ++p) {
    const std::vector<int>& faces = faces_of[static_cast<size_t>(p)];
    if (faces.empty()) continue;
    auto write_face = [&](const std::vector<Eigen::Index>& rows) {
      face_text += 'f';
      for (const Eigen::Index row : rows) {
        const int v = mesh.triangles(row / 3, static_cast<int>(row % 3));
        const int t = uvs.index(atlas.corner_uv(row, 0), atlas.corner_uv(row, 1));
        face_text += ' ' + std::to_string(v + 1) + '/' + std::to_string(t + 1);
      }
      face_text += '\n';
      ++st.faces;
    };
    auto write_triangles = [&] {
      for (const int f : faces) {
        const Eigen::Index row = 3 * static_cast<Eigen::Index>(f);
        write_face({row, row + 1, row + 2});
      }
    };
    // One chart, and one UV per corner vertex; else the polygon's triangles keep every uv.
    const int c0 = chart[static_cast<size_t>(faces[0])];
    std::unordered_map<int, Eigen::Index> uv_row;  // vertex -> corner row
    bool one_uv_per_corner = true;
    for (const int f : faces) {
      one_uv_per_corner = one_uv_per_corner && chart[static_cast<size_t>(f)] == c0;
      for (int k = 0; k < 3; ++k) {
        const Eigen::Index row = 3 * static_cast<Eigen::Index>(f) + k;
        const auto [it, inserted] = uv_row.emplace(mesh.triangles(f, k), row);
        if (!inserted && (atlas.corner_uv.row(it->second) - atlas.corner_uv.row(row)).cwiseAbs().maxCoeff() > 1e-12)
          one_uv_per_corner = false;
      }
    }
    if (!one_uv_per_corner) {
      ++st.polygons_split_by_seams;
      write_triangles();
      continue;
    }
    const std::vector<int> outline = faces.size() == 1
                                         ? std::vector<int>{mesh.triangles(faces[0], 0), mesh.triangles(faces[0], 1),
                                                            mesh.triangles(faces[0], 2)}
                                         : polygon_outline(mesh, faces);
    const int start = outline.size() == faces.size() + 2 ? start_reproducing(mesh, faces, outline) : -1;
    if (start >= 0) {
      std::vector<Eigen::Index> rows;
      for (size_t i = 0; i < outline.size(); ++i) rows.push_back(uv_row.at(outline[(start + i) % outline.size()]));
      write_face(rows);
    } else {
      // A polygon with an interior vertex or a pinched outline, or one that reading the file
      // would split into other triangles than the ones the UVs were made on: its triangles.
      ++st.polygons_written_as_triangles;
      write_triangles();
    }
  }
  st.vertices = mesh.num_vertices();
  st.uvs = uvs.size();
  if (stats) *stats = st;
  return "# paragraph unwrap: " + std::to_string(st.faces) + " faces, " + std::to_string(atlas.charts.size()) +
         " charts, one vt per face corner\n" + vertex_lines(mesh) + uvs.text() + face_text;
}

std::string uv_obj_triangles(const Segmentation& seg, const param::Atlas& atlas, UvObjStats* stats) {
  check_corner_uv(seg, atlas);
  const TriMesh& mesh = seg.mesh;
  UvTable uvs(mesh.num_vertices());  // about one vt per vertex, more along the seams
  std::string face_text;
  face_text.reserve(static_cast<size_t>(mesh.num_faces()) * 32);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    face_text += 'f';
    for (int k = 0; k < 3; ++k) {
      const Eigen::Index row = 3 * static_cast<Eigen::Index>(f) + k;
      const int t = uvs.index(atlas.corner_uv(row, 0), atlas.corner_uv(row, 1));
      face_text += ' ' + std::to_string(mesh.triangles(f, k) + 1) + '/' + std::to_string(t + 1);
    }
    face_text += '\n';
  }
  if (stats) {
    stats->vertices = mesh.num_vertices();
    stats->uvs = uvs.size();
    stats->faces = mesh.num_faces();
    stats->polygons_written_as_triangles = 0;
    stats->polygons_split_by_seams = 0;
  }
  return "# paragraph unwrap: " + std::to_string(mesh.num_faces()) + " triangles, " +
         std::to_string(atlas.charts.size()) + " charts, one vt per face corner\n" + vertex_lines(mesh) +
         uvs.text() + face_text;
}

}  // namespace paragraph::report
