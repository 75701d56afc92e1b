#include "grow_disks.h"

#include <algorithm>
#include <cmath>
#include <queue>
#include <utility>

#include <Eigen/Dense>

#include "chart_detail.h"

namespace paragraph::param::detail {

std::vector<std::vector<int>> grow_disks(const TriMesh& mesh, const Topology& t, const std::vector<int>& faces,
                                         const DiskGrowthOptions& options) {
  const int nv = mesh.num_vertices(), nf = mesh.num_faces();
  const Triangles& tris = mesh.triangles;
  std::vector<char> in_set(nf, 0);
  for (int f : faces) in_set[f] = 1;
  // Per vertex of `faces`, over its whole star in the mesh: its faces, whether it is on the mesh
  // boundary, and its angle deficit. A vertex becomes a piece's inside vertex only once all its
  // faces are in the piece, so faces outside `faces` keep it on every piece's boundary.
  std::vector<int> star_size(nv, 0);
  std::vector<char> on_boundary(nv, 0);
  std::vector<double> deficit(nv, 0);
  for (int f : faces)
    for (int k = 0; k < 3; ++k) {
      const int v = tris(f, k);
      if (star_size[v] > 0) continue;
      double angles = 0;
      int last = -1;
      for_each_outgoing(t, v, [&](int h) {
        angles += corner_angle(mesh, he_face(h), h % 3);  // h leaves v from its corner in its face
        ++star_size[v];
        last = h;
      });
      on_boundary[v] = he_rotate_cw(t, last) < 0;  // the walk ended at the boundary, not back at its start
      deficit[v] = 2 * M_PI - angles;
    }
  // The faces of `faces` around each vertex, to wake the last face of a star when the rest of
  // it has joined a piece (it may share no edge with the face that joined last).
  std::vector<int> offset(nv + 1, 0), around;
  for (int f : faces)
    for (int k = 0; k < 3; ++k) ++offset[tris(f, k) + 1];
  for (int v = 0; v < nv; ++v) offset[v + 1] += offset[v];
  around.resize(offset[nv]);
  {
    std::vector<int> fill(offset.begin(), offset.end() - 1);
    for (int f : faces)
      for (int k = 0; k < 3; ++k) around[fill[tris(f, k)]++] = f;
  }
  auto centroid = [&](int f) {
    return ((point(mesh, tris(f, 0)) + point(mesh, tris(f, 1)) + point(mesh, tris(f, 2))) / 3.0).eval();
  };

  // The triangles of each polygon among `faces`, group by group: a polygon joins a piece whole
  // or not at all (split between charts, it would need two uvs at one of its corners).
  std::vector<int> group_start, group_faces;
  std::vector<int> group_of(nf, -1);
  {
    std::vector<std::pair<int, int>> by_polygon;  // (polygon, face)
    for (int f : faces) by_polygon.emplace_back(mesh.polygon_of(f), f);
    std::sort(by_polygon.begin(), by_polygon.end());
    for (size_t i = 0; i < by_polygon.size(); ++i) {
      if (i == 0 || by_polygon[i].first != by_polygon[i - 1].first) group_start.push_back(static_cast<int>(i));
      group_of[by_polygon[i].second] = static_cast<int>(group_start.size()) - 1;
      group_faces.push_back(by_polygon[i].second);
    }
    group_start.push_back(static_cast<int>(by_polygon.size()));
  }

  std::vector<int> piece_of(nf, -1);
  std::vector<int> count(nv, 0), count_piece(nv, -1);  // a vertex's faces in piece count_piece
  std::vector<double> angle(nv, 0);                     // ... and the sum of their angles there
  std::vector<std::vector<int>> pieces;
  std::vector<int> seeds = faces;
  std::sort(seeds.begin(), seeds.end());
  using Entry = std::pair<double, int>;
  for (int seed : seeds) {
    if (piece_of[seed] >= 0) continue;
    const int p = static_cast<int>(pieces.size());
    pieces.emplace_back();
    std::vector<int>& piece = pieces.back();
    const Eigen::Vector3d origin = centroid(seed);
    std::priority_queue<Entry, std::vector<Entry>, std::greater<>> frontier;
    auto offer = [&](int f) {
      if (in_set[f] && piece_of[f] < 0) frontier.emplace((centroid(f) - origin).squaredNorm(), f);
    };
    auto count_of = [&](int v) { return count_piece[v] == p ? count[v] : 0; };
    auto angle_of = [&](int v) { return count_piece[v] == p ? angle[v] : 0.0; };
    double curvature = 0, area = 0;
    bool full = false;
    // Adds f if the piece stays a disk within its budget. Joined along one edge, f brings a
    // vertex the piece must not have yet; along two, it closes the star of the vertex between
    // them, which goes inside; along three it would close the piece into a sphere.
    auto try_add = [&](int f) {
      bool shared[3];
      int k = 0;
      for (int c = 0; c < 3; ++c) {
        const int o = t.twin[3 * f + c];
        shared[c] = o >= 0 && piece_of[he_face(o)] == p;
        k += shared[c];
      }
      int inside = -1;
      if (!piece.empty()) {
        if (k == 0 || k == 3) return false;
        if (k == 1) {
          const int c = shared[0] ? 0 : shared[1] ? 1 : 2;
          if (count_of(tris(f, (c + 2) % 3)) > 0) return false;
        } else {
          const int open = !shared[0] ? 0 : !shared[1] ? 1 : 2;  // the edge not shared
          inside = tris(f, (open + 2) % 3);
          // A vertex sharper than the whole budget stays on the boundary of every piece (as the
          // corners of a wireframe's joints do): the piece grows on around it.
          if (on_boundary[inside] || count_of(inside) + 1 != star_size[inside] ||
              std::abs(deficit[inside]) > options.max_curvature)
            return false;
          if (curvature + std::abs(deficit[inside]) > options.max_curvature) {
            // Spent: the piece stops here, whole rings round its seed. (Growing on by faces
            // that take no vertex inside would wind strips around the rest.)
            full = true;
            return false;
          }
        }
      }
      // Nor may a vertex left on the piece's boundary gather more than a full turn of angle:
      // no flat map keeps such a fan's angles, and one that squeezes them stretches its thin
      // triangles (a strip of four of a wireframe's, wound 1.25 turns round a joint's vertex,
      // came out at 1.31).
      for (int c = 0; c < 3; ++c) {
        const int v = tris(f, c);
        if (v != inside && angle_of(v) + corner_angle(mesh, f, c) >= 2 * M_PI) return false;
      }
      piece_of[f] = p;
      piece.push_back(f);
      if (inside >= 0) curvature += std::abs(deficit[inside]);
      for (int c = 0; c < 3; ++c) {
        const int v = tris(f, c);
        if (count_piece[v] != p) {
          count_piece[v] = p;
          count[v] = 0;
          angle[v] = 0;
        }
        ++count[v];
        angle[v] += corner_angle(mesh, f, c);
      }
      return true;
    };
    // f's polygon, f first and then each triangle next to one already in; all or none.
    auto try_add_polygon = [&](int f) {
      const int q = group_of[f];
      double polygon_area = 0;
      if (options.max_area > 0) {
        for (int i = group_start[q]; i < group_start[q + 1]; ++i) polygon_area += triangle_area(mesh, group_faces[i]);
        if (!piece.empty() && area + polygon_area > options.max_area) {
          full = true;  // the piece's seed polygon joins whatever its area
          return false;
        }
      }
      const size_t before = piece.size();
      const double curvature_before = curvature;
      bool refused = !try_add(f);
      for (bool progress = true; !refused && progress;) {
        progress = false;
        for (int i = group_start[q]; i < group_start[q + 1] && !refused; ++i) {
          const int g = group_faces[i];
          if (piece_of[g] >= 0) continue;
          bool next_to = false;
          for (int c = 0; c < 3; ++c) {
            const int o = t.twin[3 * g + c];
            next_to |= o >= 0 && piece_of[he_face(o)] == p && group_of[he_face(o)] == q;
          }
          if (!next_to) continue;
          refused = !try_add(g);
          progress = !refused;
        }
      }
      const size_t added = piece.size() - before;
      if (refused || added != static_cast<size_t>(group_start[q + 1] - group_start[q])) {
        for (size_t i = before; i < piece.size(); ++i) {
          piece_of[piece[i]] = -1;
          for (int c = 0; c < 3; ++c) {
            --count[tris(piece[i], c)];
            angle[tris(piece[i], c)] -= corner_angle(mesh, piece[i], c);
          }
        }
        piece.resize(before);
        curvature = curvature_before;
        return false;
      }
      area += polygon_area;
      for (size_t i = before; i < piece.size(); ++i) {
        const int g = piece[i];
        for (int c = 0; c < 3; ++c) {
          const int v = tris(g, c);
          // The last face of a star may share no edge with the face that joined last.
          if (count[v] + 1 == star_size[v])
            for (int j = offset[v]; j < offset[v + 1]; ++j) offer(around[j]);
          const int o = t.twin[3 * g + c];
          if (o >= 0) offer(he_face(o));
        }
      }
      return true;
    };
    frontier.emplace(0.0, seed);
    while (!frontier.empty() && !full) {
      const int f = frontier.top().second;
      frontier.pop();
      if (piece_of[f] < 0) try_add_polygon(f);
    }
    if (piece.empty()) {
      // A polygon that is no disk of triangles on its own (never from a valid mesh's
      // triangulation): its triangles go one by one.
      piece.push_back(seed);
      piece_of[seed] = p;
    }
  }
  return pieces;
}

std::optional<UVs> unfold_developable_disk(const TriMesh& chart, const Topology& t) {
  const int nv = chart.num_vertices(), nf = chart.num_faces();
  if (nf == 0) return std::nullopt;
  std::vector<char> on_loop(nv, 0);
  for (int h = 0; h < 3 * nf; ++h)
    if (t.twin[h] < 0) on_loop[t.tail[h]] = 1;
  // Inside vertices must be flat, up to rounding; the first that is not ends the search (on a
  // curved chart, at once).
  constexpr double kFlat = 1e-8;  // radians
  for (int v = 0; v < nv; ++v) {
    if (on_loop[v] || t.vertex_halfedge[v] < 0) continue;
    double angles = 0;
    for_each_outgoing(t, v, [&](int h) { angles += corner_angle(chart, he_face(h), h % 3); });
    if (std::abs(2 * M_PI - angles) > kFlat) return std::nullopt;
  }
  UVs uv = UVs::Zero(nv, 2);
  std::vector<char> placed(nv, 0), visited(nf, 0);
  // Corner k of face f placed from the other two, on the side that keeps the face
  // counter-clockwise, at its 3D distances from them.
  auto place = [&](int f, int k) {
    const int a = chart.triangles(f, (k + 1) % 3), b = chart.triangles(f, (k + 2) % 3), c = chart.triangles(f, k);
    const Eigen::Vector3d e = point(chart, b) - point(chart, a), q = point(chart, c) - point(chart, a);
    const double length = e.norm();
    const Eigen::Vector2d along = (uv.row(b) - uv.row(a)).transpose() / length, across(-along.y(), along.x());
    const double x = e.dot(q) / length, y = e.cross(q).norm() / length;
    uv.row(c) = (uv.row(a).transpose() + x * along + y * across).transpose();
    placed[c] = 1;
  };
  const int a = chart.triangles(0, 0), b = chart.triangles(0, 1);
  uv.row(b) << (point(chart, b) - point(chart, a)).norm(), 0.0;
  placed[a] = placed[b] = 1;
  place(0, 2);
  std::vector<int> queue{0};
  visited[0] = 1;
  for (size_t i = 0; i < queue.size(); ++i) {
    const int f = queue[i];
    for (int c = 0; c < 3; ++c) {
      const int o = t.twin[3 * f + c];
      if (o < 0 || visited[he_face(o)]) continue;
      const int g = he_face(o);
      visited[g] = 1;
      queue.push_back(g);
      for (int k = 0; k < 3; ++k)
        if (!placed[chart.triangles(g, k)]) place(g, k);
    }
  }
  return uv;
}

}  // namespace paragraph::param::detail
