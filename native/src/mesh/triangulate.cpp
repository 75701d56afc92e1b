#include "paragraph/mesh/triangulate.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>
#include <utility>

#include <Eigen/Geometry>

namespace paragraph {

void triangulate_polygon(const std::vector<int>& corners, const Positions& positions,
                         std::vector<std::array<int, 3>>& out) {
  const size_t n = corners.size();
  if (n < 3) {
    const int a = n > 0 ? corners[0] : 0;
    const int b = n > 1 ? corners[1] : a;
    out.push_back({a, b, b});
    return;
  }
  if (n == 3) {
    out.push_back({corners[0], corners[1], corners[2]});
    return;
  }
  auto pos = [&](int v) -> Eigen::Vector3d {
    return v >= 0 && v < positions.rows() ? Eigen::Vector3d(positions.row(v).transpose()) : Eigen::Vector3d::Zero();
  };
  auto fan = [&](const std::vector<int>& p) {
    for (size_t i = 1; i + 1 < p.size(); ++i) out.push_back({p[0], p[i], p[i + 1]});
  };
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d a = pos(corners[i]), b = pos(corners[(i + 1) % n]);
    normal += Eigen::Vector3d((a.y() - b.y()) * (a.z() + b.z()), (a.z() - b.z()) * (a.x() + b.x()),
                              (a.x() - b.x()) * (a.y() + b.y()));
  }
  const double len = normal.norm();
  if (!(len > 0) || !std::isfinite(len)) {
    fan(corners);
    return;
  }
  normal /= len;
  // Orthonormal basis (u, w) of the plane with u x w = normal, so the polygon is ccw in 2D.
  Eigen::Vector3d u = std::abs(normal.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  u = (u - normal * u.dot(normal)).normalized();
  const Eigen::Vector3d w = normal.cross(u);
  std::vector<double> x(n), y(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = pos(corners[i]);
    x[i] = p.dot(u);
    y[i] = p.dot(w);
  }
  auto cross = [&](size_t a, size_t b, size_t c) {
    return (x[b] - x[a]) * (y[c] - y[a]) - (y[b] - y[a]) * (x[c] - x[a]);
  };
  // A corner is flat by validate_mesh's own test, not only when it is exactly: a corner in a
  // line up to rounding must not become a triangle of zero area. Corners that flat are ears
  // only when nothing else is.
  constexpr double kFlat = 1e-12;  // ValidationOptions::degenerate_tolerance
  // (A file's corner may be out of range here, before validation reports it.)
  auto in_range = [&](size_t i) { return corners[i] >= 0 && corners[i] < positions.rows(); };
  auto flat = [&](size_t a, size_t b, size_t c) {
    return cross(a, b, c) <= 0 || (in_range(a) && in_range(b) && in_range(c) &&
                                   is_flat_triangle(positions, corners[a], corners[b], corners[c], kFlat));
  };
  std::vector<size_t> ring(n);
  for (size_t i = 0; i < n; ++i) ring[i] = i;
  while (ring.size() > 3) {
    const size_t m = ring.size();
    size_t best = m;
    for (int strict = 1; strict >= 0 && best == m; --strict)
      for (size_t k = 0; k < m && best == m; ++k) {
        const size_t a = ring[(k + m - 1) % m], b = ring[k], c = ring[(k + 1) % m];
        if (strict ? flat(a, b, c) : cross(a, b, c) <= 0) continue;  // reflex or flat corner
        bool empty = true;
        for (size_t j = 0; j < m && empty; ++j) {
          const size_t p = ring[j];
          // A corner repeating a vertex of the ear (the two ends of a bridge into a polygon's
          // hole) lies on the ear's outline, not inside it.
          if (corners[p] == corners[a] || corners[p] == corners[b] || corners[p] == corners[c]) continue;
          if (cross(a, b, p) >= 0 && cross(b, c, p) >= 0 && cross(c, a, p) >= 0) empty = false;
        }
        if (empty) best = k;
      }
    if (best == m) {  // no ear: give up on geometry for the rest
      std::vector<int> rest;
      for (size_t i : ring) rest.push_back(corners[i]);
      fan(rest);
      return;
    }
    const size_t a = ring[(best + m - 1) % m], b = ring[best], c = ring[(best + 1) % m];
    out.push_back({corners[a], corners[b], corners[c]});
    ring.erase(ring.begin() + static_cast<std::ptrdiff_t>(best));
  }
  out.push_back({corners[ring[0]], corners[ring[1]], corners[ring[2]]});
}

std::vector<int> polygon_outline(const TriMesh& mesh, const std::vector<int>& faces) {
  std::map<std::pair<int, int>, int> count;
  for (const int f : faces)
    for (int k = 0; k < 3; ++k) ++count[{mesh.triangles(f, k), mesh.triangles(f, (k + 1) % 3)}];
  std::unordered_map<int, int> next;
  for (const auto& [e, n] : count) {
    if (count.count({e.second, e.first})) continue;
    if (n != 1 || next.count(e.first)) return {};
    next[e.first] = e.second;
  }
  if (next.size() < 3) return {};
  std::vector<int> loop;
  int v = faces.empty() ? -1 : mesh.triangles(faces[0], 0);
  if (!next.count(v)) v = next.begin()->first;
  const int start = v;
  do {
    loop.push_back(v);
    const auto it = next.find(v);
    if (it == next.end() || loop.size() > next.size()) return {};
    v = it->second;
  } while (v != start);
  if (loop.size() != next.size()) return {};
  return loop;
}

bool is_flat_triangle(const Positions& positions, int i, int j, int k, double tolerance) {
  const Eigen::Vector3d a = positions.row(i), b = positions.row(j), c = positions.row(k);
  const Eigen::Vector3d e0 = b - a, e1 = c - b, e2 = a - c;
  const double longest2 = std::max({e0.squaredNorm(), e1.squaredNorm(), e2.squaredNorm()});
  const Eigen::Vector3d n(e0.y() * e2.z() - e0.z() * e2.y(), e0.z() * e2.x() - e0.x() * e2.z(),
                          e0.x() * e2.y() - e0.y() * e2.x());
  return !(n.norm() > tolerance * longest2);
}

std::vector<int> mend_flat_polygons(TriMesh& mesh, double tolerance) {
  std::vector<int> mended;
  if (!mesh.polygon_ids.size()) return mended;
  const int nv = mesh.num_vertices();
  auto in_range = [&](int f) {
    for (int k = 0; k < 3; ++k)
      if (mesh.triangles(f, k) < 0 || mesh.triangles(f, k) >= nv) return false;
    return true;
  };
  std::map<int, std::vector<int>> faces_of;  // only the polygons with a flat triangle
  for (int f = 0; f < mesh.num_faces(); ++f)
    if (in_range(f) && is_flat_triangle(mesh.positions, mesh.triangles(f, 0), mesh.triangles(f, 1), mesh.triangles(f, 2), tolerance))
      faces_of[mesh.polygon_ids[f]];
  if (faces_of.empty()) return mended;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const auto it = faces_of.find(mesh.polygon_ids[f]);
    if (it != faces_of.end()) it->second.push_back(f);
  }
  std::vector<std::array<int, 3>> fresh;
  for (const auto& [polygon, faces] : faces_of) {
    if (faces.size() < 2 || !std::all_of(faces.begin(), faces.end(), in_range)) continue;  // nothing to choose
    const std::vector<int> outline = polygon_outline(mesh, faces);
    if (outline.size() != faces.size() + 2) continue;  // not a simple disk of its corners
    fresh.clear();
    triangulate_polygon(outline, mesh.positions, fresh);
    bool flat = fresh.size() != faces.size();
    for (const auto& t : fresh) flat = flat || is_flat_triangle(mesh.positions, t[0], t[1], t[2], tolerance);
    if (flat) continue;
    for (size_t i = 0; i < faces.size(); ++i)
      for (int k = 0; k < 3; ++k) mesh.triangles(faces[i], k) = fresh[i][k];
    mended.push_back(polygon);
  }
  return mended;
}

}  // namespace paragraph
