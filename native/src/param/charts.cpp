#include "paragraph/param/charts.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <thread>
#include <chrono>
#include <cmath>
#include <complex>
#include <numeric>
#include <queue>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include <Eigen/Geometry>

#include "paragraph/errors.h"

namespace paragraph::param {
namespace {

using Clock = std::chrono::steady_clock;
long long edge_key(int u, int v) {
  return (static_cast<long long>(std::min(u, v)) << 32) | static_cast<long long>(std::max(u, v));
}

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

Eigen::Vector3d point(const TriMesh& m, int v) { return m.positions.row(v).transpose(); }

// A set of faces as a mesh of its own, glued across every edge between two of its faces except
// the cut edges. A vertex where the set touches itself (two fans of its faces meeting at one
// point) becomes one chart vertex per fan, so the chart is a manifold surface with simple
// boundary loops.
void extract_faces(const Segmentation& seg, const Topology& t, const std::vector<int>& faces,
                   const std::unordered_set<long long>& cut_edges, Chart& chart) {
  std::unordered_map<int, int> local_face;
  for (size_t i = 0; i < faces.size(); ++i) local_face[faces[i]] = static_cast<int>(i);
  // Union-find over corners (3 * local face + c): corners of one vertex in faces glued along
  // an edge belong to the same fan.
  const int nc = 3 * static_cast<int>(faces.size());
  std::vector<int> parent(nc);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  auto corner_of = [&](int face, int vertex) {
    const int lf = local_face.at(face);
    for (int c = 0; c < 3; ++c)
      if (seg.mesh.triangles(face, c) == vertex) return 3 * lf + c;
    return -1;
  };
  for (int f : faces)
    for (int c = 0; c < 3; ++c) {
      const int h = 3 * f + c, o = t.twin[h];
      if (o < 0 || !local_face.count(he_face(o))) continue;
      const int u = t.tail[h], v = he_head(t, h);
      if (cut_edges.count(edge_key(u, v))) continue;
      const int a1 = find(corner_of(f, u)), a2 = find(corner_of(he_face(o), u));
      if (a1 != a2) parent[a1] = a2;
      const int b1 = find(corner_of(f, v)), b2 = find(corner_of(he_face(o), v));
      if (b1 != b2) parent[b1] = b2;
    }
  std::unordered_map<int, int> vertex_of_class;
  chart.mesh.triangles.resize(static_cast<Eigen::Index>(faces.size()), 3);
  chart.face_source = faces;
  for (size_t i = 0; i < faces.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const int cls = find(3 * static_cast<int>(i) + c);
      auto it = vertex_of_class.find(cls);
      if (it == vertex_of_class.end()) {
        it = vertex_of_class.emplace(cls, static_cast<int>(chart.vertex_source.size())).first;
        chart.vertex_source.push_back(seg.mesh.triangles(faces[i], c));
      }
      chart.mesh.triangles(i, c) = it->second;
    }
  chart.mesh.positions.resize(static_cast<Eigen::Index>(chart.vertex_source.size()), 3);
  for (size_t v = 0; v < chart.vertex_source.size(); ++v)
    chart.mesh.positions.row(v) = seg.mesh.positions.row(chart.vertex_source[v]);
  if (seg.mesh.polygon_ids.size()) {
    chart.mesh.polygon_ids.resize(static_cast<Eigen::Index>(faces.size()));
    for (size_t i = 0; i < faces.size(); ++i) chart.mesh.polygon_ids[i] = seg.mesh.polygon_ids[faces[i]];
  }
}

double loop_length(const TriMesh& m, const std::vector<int>& loop) {
  double len = 0;
  for (size_t i = 0; i < loop.size(); ++i) len += (point(m, loop[i]) - point(m, loop[(i + 1) % loop.size()])).norm();
  return len;
}

// Cumulative chord-length parameter in [0, 1) of each vertex of a closed loop, from loop[0].
std::vector<double> chord_parameters(const TriMesh& m, const std::vector<int>& loop) {
  std::vector<double> s(loop.size(), 0.0);
  double acc = 0;
  for (size_t i = 1; i < loop.size(); ++i) {
    acc += (point(m, loop[i]) - point(m, loop[i - 1])).norm();
    s[i] = acc;
  }
  const double total = acc + (point(m, loop.front()) - point(m, loop.back())).norm();
  for (double& x : s) x = total > 0 ? x / total : 0;
  return s;
}

struct Pinned {
  std::vector<int> fixed;  // per vertex: row in uv, or -1
  UVs uv;
  void pin(int v, const Eigen::Vector2d& p) {
    fixed[v] = static_cast<int>(uv.rows());
    uv.conservativeResize(uv.rows() + 1, 2);
    uv.row(uv.rows() - 1) = p.transpose();
  }
};

Pinned pin_on_circle(const TriMesh& m, const std::vector<int>& loop) {
  Pinned p{std::vector<int>(m.num_vertices(), -1), UVs(0, 2)};
  const std::vector<double> s = chord_parameters(m, loop);
  for (size_t i = 0; i < loop.size(); ++i) {
    const double a = 2 * M_PI * s[i];
    p.pin(loop[i], Eigen::Vector2d(std::cos(a), std::sin(a)));
  }
  return p;
}

// The barycentric map with the chart's weights; with stretch reduction, the reweighted map
// when it lowers the L2 stretch of the first real_faces triangles (the others are virtual).
UVs solve(const TriMesh& m, const Topology& t, const Pinned& pinned, const ChartOptions& options,
          int real_faces = -1) {
  const WeightMatrix w = barycentric_weights(m, t, options.weights);
  UVs uv = solve_barycentric(w, pinned.fixed, pinned.uv);
  if (!options.reduce_stretch) return uv;
  UVs reduced = reduce_stretch(m, w, pinned.fixed, pinned.uv, options.reduction).uv;
  // Strongly uneven weights make the system ill-conditioned: keep the reweighted map only if
  // no triangle came out flipped or flat in floating point, and only if it helps.
  const DistortionReport all = measure_distortion(m, reduced, false);
  if (all.flipped > 0 || all.degenerate > 0) return uv;
  std::vector<int> faces(real_faces < 0 ? m.num_faces() : real_faces);
  std::iota(faces.begin(), faces.end(), 0);
  if (measure_distortion(m, reduced, false, faces).l2 < measure_distortion(m, uv, false, faces).l2) uv = std::move(reduced);
  return uv;
}

std::vector<int> outgoing(const Topology& t, int v) {
  std::vector<int> out;
  int h = t.vertex_halfedge[v];
  const int start = h;
  do {
    out.push_back(h);
    h = he_rotate_cw(t, h);
  } while (h >= 0 && h != start);
  return out;
}

double point_segment_distance(const Eigen::Vector2d& x, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double s = len2 > 0 ? std::clamp((x - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + s * ab - x).norm();
}

// An edge path from loop A to loop B that follows the pre-image of the straight segment
// [uv(p), uv(q)] (p on A, q on B): Dijkstra over edges with cost = uv length, inflated away
// from the segment, started from every vertex of A (charged for its distance to p) and
// ended at any vertex of B (charged for its distance to q), since p itself may have no
// interior neighbour. Inner vertices avoid every boundary vertex; edges inside a polygon (the
// diagonal of a quad) are avoided so that no polygon is cut, unless no other path exists.
std::vector<int> cut_path(const TriMesh& m, const Topology& t, const UVs& uv, const std::vector<int>& loop_a,
                          const std::vector<int>& loop_b, int p, int q, const std::vector<char>& on_boundary,
                          std::vector<std::string>& notes) {
  const Eigen::Vector2d a = uv.row(p).transpose(), b = uv.row(q).transpose();
  const double scale = std::max((b - a).norm(), 1e-12);
  constexpr double kOffPenalty = 20;
  std::vector<char> in_b(m.num_vertices(), 0);
  for (int v : loop_b) in_b[v] = 1;
  auto is_diagonal = [&](int h) {
    return m.polygon_ids.size() && t.twin[h] >= 0 && m.polygon_ids[he_face(h)] == m.polygon_ids[he_face(t.twin[h])];
  };
  for (int allow_diagonals = 0; allow_diagonals < 2; ++allow_diagonals) {
    std::vector<double> dist(m.num_vertices(), std::numeric_limits<double>::infinity());
    std::vector<int> prev(m.num_vertices(), -1);
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
    for (int s : loop_a) {
      dist[s] = kOffPenalty * (uv.row(s).transpose() - a).norm();
      heap.push({dist[s], s});
    }
    int best_end = -1;
    double best_total = std::numeric_limits<double>::infinity();
    while (!heap.empty()) {
      const auto [d, u] = heap.top();
      heap.pop();
      if (d > dist[u]) continue;
      if (d >= best_total) break;
      if (in_b[u]) {
        const double total = d + kOffPenalty * (uv.row(u).transpose() - b).norm();
        if (total < best_total && prev[u] >= 0) {
          best_total = total;
          best_end = u;
        }
        continue;
      }
      if (prev[u] >= 0 && on_boundary[u]) continue;  // inner path vertices stay off boundaries
      for (int h : outgoing(t, u)) {
        const int v = he_head(t, h);
        if (on_boundary[v] && !in_b[v]) continue;
        if (!allow_diagonals && is_diagonal(h)) continue;
        // Two consecutive path edges on one triangle would leave that triangle flat on a
        // straight side of the domain.
        if (prev[u] >= 0) {
          const int w = prev[u];
          const int x1 = m.triangles(he_face(h), 0) + m.triangles(he_face(h), 1) + m.triangles(he_face(h), 2) - u - v;
          const int x2 = t.twin[h] >= 0 ? m.triangles(he_face(t.twin[h]), 0) + m.triangles(he_face(t.twin[h]), 1) +
                                              m.triangles(he_face(t.twin[h]), 2) - u - v
                                        : -1;
          if (x1 == w || x2 == w) continue;
        }
        const Eigen::Vector2d x = uv.row(u).transpose(), y = uv.row(v).transpose();
        const double off = point_segment_distance(0.5 * (x + y), a, b) / scale;
        const double w = (y - x).norm() * (1 + kOffPenalty * off) + 1e-12 * scale;
        if (d + w < dist[v]) {
          dist[v] = d + w;
          prev[v] = u;
          heap.push({dist[v], v});
        }
      }
    }
    if (best_end < 0) continue;
    std::vector<int> path{best_end};
    while (prev[path.back()] >= 0) path.push_back(prev[path.back()]);
    std::reverse(path.begin(), path.end());
    if (allow_diagonals) notes.push_back("a cut had to cross a polygon diagonal");
    return path;
  }
  std::ostringstream msg;
  msg << "chart: no edge path joins two boundary loops (" << loop_a.size() << " and " << loop_b.size()
      << " vertices) through the inside of the primitive";
  throw TopologyError(msg.str());
}

// Cuts the chart mesh open along a vertex path whose ends lie on boundary loops: every path
// vertex gets a second copy, which the faces on one side of the path take over.
void cut_open(Chart& chart, const Topology& t, const std::vector<int>& path) {
  const int n = static_cast<int>(path.size());
  std::vector<std::pair<int, int>> retarget;  // (corner 3f + c, new vertex)
  const int nv0 = chart.mesh.num_vertices();
  for (int i = 0; i < n; ++i) {
    const int v = path[i];
    std::unordered_set<int> cut_heads;
    if (i > 0) cut_heads.insert(path[i - 1]);
    if (i + 1 < n) cut_heads.insert(path[i + 1]);
    // Clockwise star; consecutive faces share the edge of star[k], so crossing a cut edge
    // switches side. Around an interior vertex the two cut edges close the cycle again.
    const std::vector<int> star = outgoing(t, v);
    const int copy = nv0 + i;
    chart.vertex_source.push_back(chart.vertex_source[v]);
    chart.cut_copies.emplace_back(v, copy);
    int side = 0;
    for (int h : star) {
      if (side == 1) retarget.emplace_back(h, copy);  // h = 3f + c is v's corner in face f
      if (cut_heads.count(he_head(t, h))) side ^= 1;
    }
  }
  chart.mesh.positions.conservativeResize(nv0 + n, 3);
  for (int i = 0; i < n; ++i) chart.mesh.positions.row(nv0 + i) = chart.mesh.positions.row(path[i]);
  for (const auto& [corner, vertex] : retarget) chart.mesh.triangles(corner / 3, corner % 3) = vertex;
}

// Boundary loops of a chart mesh: (loop vertices), longest (3D) first.
std::vector<std::vector<int>> loops_by_length(const TriMesh& m, const Topology& t) {
  std::vector<std::vector<int>> loops = mesh_boundary_loops(t);
  std::stable_sort(loops.begin(), loops.end(), [&](const auto& a, const auto& b) {
    return loop_length(m, a) > loop_length(m, b);
  });
  return loops;
}

// The closest pair (p on loop a, q on loop b) of vertex images.
std::pair<int, int> closest_pair(const UVs& uv, const std::vector<int>& a, const std::vector<int>& b) {
  std::pair<int, int> best{a.front(), b.front()};
  double best_d = std::numeric_limits<double>::infinity();
  for (int p : a)
    for (int q : b) {
      const double d = (uv.row(p) - uv.row(q)).squaredNorm();
      if (d < best_d) {
        best_d = d;
        best = {p, q};
      }
    }
  return best;
}

// The map a cut is found on: the plain barycentric map with the outer loop on the unit circle
// and the other loops free.
UVs cut_map(const TriMesh& m, const Topology& t, const std::vector<int>& outer, const ChartOptions& options) {
  ChartOptions plain;
  plain.weights = options.weights;
  return solve(m, t, pin_on_circle(m, outer), plain);
}

// The shortest segment from the outer loop (loops[0]) to an inner one: its ends (p, q) and the
// index of the inner loop.
std::pair<std::pair<int, int>, size_t> shortest_cut_segment(const UVs& uv, const std::vector<std::vector<int>>& loops) {
  std::pair<int, int> best{-1, -1};
  size_t nearest = 1;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t l = 1; l < loops.size(); ++l) {
    const auto pq = closest_pair(uv, loops[0], loops[l]);
    const double d = (uv.row(pq.first) - uv.row(pq.second)).norm();
    if (d < best_d) {
      best_d = d;
      best = pq;
      nearest = l;
    }
  }
  return {best, nearest};
}

// Cuts a cylinder or body open until one boundary loop remains (Sections 3.1.1 and 3.1.2):
// map with the longest loop on the unit circle and the others free, cut along the pre-image
// of the shortest segment from the outer loop to the nearest inner one, repeat.
void cut_to_disk(Chart& chart, const ChartOptions& options) {
  for (;;) {
    const Topology t = build_topology(chart.mesh);
    const std::vector<std::vector<int>> loops = loops_by_length(chart.mesh, t);
    if (loops.size() <= 1) return;
    const UVs uv = cut_map(chart.mesh, t, loops[0], options);
    const auto [best, nearest] = shortest_cut_segment(uv, loops);
    std::vector<char> on_boundary(chart.mesh.num_vertices(), 0);
    for (const auto& loop : loops)
      for (int v : loop) on_boundary[v] = 1;
    const std::vector<int> path = cut_path(chart.mesh, t, uv, loops[0], loops[nearest], best.first, best.second,
                                           on_boundary, chart.notes);
    std::vector<int> cut;
    for (int v : path) cut.push_back(chart.vertex_source[v]);
    chart.cuts.push_back(std::move(cut));
    cut_open(chart, t, path);
  }
}

// ---------------------------------------------------------------------------------------------
// Exact cuts (Section 3.1.1, Figure 5): in exact boundary mode the cut is not an edge path near
// the segment's pre-image but the pre-image itself, inserted into Segmentation::mesh.

// The cut edges of vertex paths, as edge keys.
std::unordered_set<long long> path_edges(const std::vector<std::vector<int>>& paths) {
  std::unordered_set<long long> keys;
  for (const auto& path : paths)
    for (size_t i = 1; i < path.size(); ++i) keys.insert(edge_key(path[i - 1], path[i]));
  return keys;
}

// Inserts the pre-image of the straight segment from uv(p) to uv(q) (chart vertices of `chart`,
// an extraction of primitive `prim`, mapped by uv) into seg.mesh: a vertex wherever the segment
// crosses an edge, the crossed triangles split so that the pre-image is a chain of edges.
// Returns that chain from p to q as vertices of seg.mesh, or an empty path, leaving seg as it
// was, when the segment leaves the chart or its pre-image is not one chain.
std::vector<int> insert_segment(Segmentation& seg, int prim, const Chart& chart, const UVs& uv, int p, int q) {
  const Eigen::Vector2d a = uv.row(p).transpose(), d = uv.row(q).transpose() - a;
  const double length = d.norm();
  if (!(length > 0)) return {};
  const int nv = chart.mesh.num_vertices(), nf = chart.mesh.num_faces();
  // Signed distance to the segment's line (0 within rounding: the line runs through the
  // vertex) and position along it.
  // A vertex within a twentieth of its shortest uv edge from the line counts as on it, so that
  // no inserted vertex lands right next to an old one (a sliver triangle); the chain then runs
  // through that vertex, off the exact pre-image by at most that much.
  const Topology ct = build_topology(chart.mesh);
  std::vector<double> side(nv), along(nv), shortest(nv, std::numeric_limits<double>::infinity());
  for (int h = 0; h < 3 * nf; ++h) {
    const int u = ct.tail[h], w = he_head(ct, h);
    const double l = (uv.row(u) - uv.row(w)).norm();
    shortest[u] = std::min(shortest[u], l);
    shortest[w] = std::min(shortest[w], l);
  }
  for (int v = 0; v < nv; ++v) {
    const Eigen::Vector2d x = uv.row(v).transpose() - a;
    side[v] = (d.x() * x.y() - d.y() * x.x()) / length;
    along[v] = d.dot(x) / (length * length);
    if (std::abs(side[v]) <= 0.05 * shortest[v]) side[v] = 0;
  }
  side[p] = side[q] = 0;
  auto on_segment = [](double s) { return s > -1e-12 && s < 1 + 1e-12; };
  // Plan: the crossing of every chart edge the segment crosses.
  struct Crossing {
    int id;     // the new vertex of seg.mesh
    double t;   // from the edge's lower chart vertex
  };
  std::unordered_map<long long, Crossing> crossing;
  const int first_new = seg.mesh.num_vertices();
  for (int h = 0; h < 3 * nf; ++h) {
    const int u = ct.tail[h], w = he_head(ct, h);
    if (u > w && ct.twin[h] >= 0) continue;  // each interior edge once
    if (!(side[u] * side[w] < 0)) continue;
    const double t = side[u] / (side[u] - side[w]);
    if (!on_segment((1 - t) * along[u] + t * along[w])) continue;
    if (ct.twin[h] < 0) return {};  // the segment leaves the chart
    const int lo = std::min(u, w), hi = std::max(u, w);
    const int id = first_new + static_cast<int>(crossing.size());
    crossing.emplace(edge_key(lo, hi), Crossing{id, lo == u ? t : 1 - t});
  }
  auto cut_at = [&](int u, int w) -> const Crossing* {
    auto it = crossing.find(edge_key(u, w));
    return it == crossing.end() ? nullptr : &it->second;
  };
  // Plan the split faces (chart face -> triangles over chart vertices and new seg vertices,
  // the new ones tagged by an offset) and the chain's edges.
  constexpr int kNew = 1 << 30;  // tags a new vertex id in the plan
  struct Split {
    int face;
    std::vector<std::array<int, 3>> triangles;
  };
  std::vector<Split> splits;
  std::vector<std::pair<int, int>> chain;  // in seg vertex ids (new ones final)
  auto seg_vertex = [&](int x) { return x >= kNew ? x - kNew : chart.vertex_source[x]; };
  for (int f = 0; f < nf; ++f) {
    int cut_edges = 0, zero = -1;
    for (int c = 0; c < 3; ++c) {
      const int u = chart.mesh.triangles(f, c), w = chart.mesh.triangles(f, (c + 1) % 3);
      cut_edges += cut_at(u, w) != nullptr;
      if (side[u] == 0 && on_segment(along[u])) zero = c;
    }
    if (cut_edges == 0) {
      // The chain may run along an edge whose two ends lie on the line.
      for (int c = 0; c < 3; ++c) {
        const int u = chart.mesh.triangles(f, c), w = chart.mesh.triangles(f, (c + 1) % 3);
        if (side[u] == 0 && side[w] == 0 && on_segment(along[u]) && on_segment(along[w]))
          chain.emplace_back(chart.vertex_source[u], chart.vertex_source[w]);
      }
      continue;
    }
    Split split{f, {}};
    if (cut_edges == 2) {
      // Corner k alone on its side: the triangle (k, on kk1, on kk2) and the quadrilateral
      // beyond it along its shorter diagonal, as insert_isocontours does.
      int k = 0;
      for (int c = 0; c < 3; ++c) {
        const int x = chart.mesh.triangles(f, c);
        const int y = chart.mesh.triangles(f, (c + 1) % 3), z = chart.mesh.triangles(f, (c + 2) % 3);
        if (cut_at(x, y) && cut_at(z, x)) k = c;
      }
      const int x = chart.mesh.triangles(f, k), y = chart.mesh.triangles(f, (k + 1) % 3),
                z = chart.mesh.triangles(f, (k + 2) % 3);
      const int pxy = kNew + cut_at(x, y)->id, pzx = kNew + cut_at(z, x)->id;
      split.triangles.push_back({x, pxy, pzx});
      auto position = [&](int id) -> Eigen::Vector3d {
        if (id < kNew) return point(chart.mesh, id);
        for (const auto& [key, cr] : crossing)
          if (cr.id == id - kNew) {
            const int lo = static_cast<int>(key >> 32), hi = static_cast<int>(key & 0xffffffff);
            return (1 - cr.t) * point(chart.mesh, lo) + cr.t * point(chart.mesh, hi);
          }
        return Eigen::Vector3d::Zero();
      };
      if ((position(pxy) - point(chart.mesh, z)).squaredNorm() <= (point(chart.mesh, y) - position(pzx)).squaredNorm()) {
        split.triangles.push_back({pxy, y, z});
        split.triangles.push_back({pxy, z, pzx});
      } else {
        split.triangles.push_back({pxy, y, pzx});
        split.triangles.push_back({y, z, pzx});
      }
      chain.emplace_back(pxy - kNew, pzx - kNew);
    } else if (cut_edges == 1 && zero >= 0) {
      // The line runs through corner `zero` and crosses the opposite edge.
      const int x = chart.mesh.triangles(f, zero), y = chart.mesh.triangles(f, (zero + 1) % 3),
                z = chart.mesh.triangles(f, (zero + 2) % 3);
      const Crossing* cr = cut_at(y, z);
      if (!cr) return {};
      const int pyz = kNew + cr->id;
      split.triangles.push_back({x, y, pyz});
      split.triangles.push_back({x, pyz, z});
      chain.emplace_back(chart.vertex_source[x], pyz - kNew);
    } else {
      return {};  // the line enters a triangle and does not leave it: not one chain
    }
    splits.push_back(std::move(split));
  }
  // The chain must lead from p to q.
  const int ps = chart.vertex_source[p], qs = chart.vertex_source[q];
  std::unordered_map<int, std::vector<int>> next;
  for (const auto& [u, w] : chain) {
    next[u].push_back(w);
    next[w].push_back(u);
  }
  std::unordered_map<int, int> came_from{{ps, ps}};
  std::queue<int> frontier;
  frontier.push(ps);
  while (!frontier.empty() && !came_from.count(qs)) {
    const int u = frontier.front();
    frontier.pop();
    for (int w : next[u])
      if (came_from.emplace(w, u).second) frontier.push(w);
  }
  if (!came_from.count(qs) || crossing.empty()) return {};
  std::vector<int> path{qs};
  while (path.back() != ps) path.push_back(came_from.at(path.back()));
  std::reverse(path.begin(), path.end());
  // Inside, the chain may not touch the chart's boundary: the cut would split the chart.
  std::unordered_set<int> boundary_sources;
  for (int h = 0; h < 3 * nf; ++h)
    if (ct.twin[h] < 0) boundary_sources.insert(chart.vertex_source[ct.tail[h]]);
  for (size_t i = 1; i + 1 < path.size(); ++i)
    if (path[i] < first_new && boundary_sources.count(path[i])) return {};

  // Apply: new vertices (position and f interpolated along their edge), then the faces.
  const int added = static_cast<int>(crossing.size());
  seg.mesh.positions.conservativeResize(first_new + added, 3);
  seg.field.conservativeResize(first_new + added);
  seg.source_vertex.resize(first_new + added, -1);
  for (const auto& [key, cr] : crossing) {
    const int lo = chart.vertex_source[static_cast<int>(key >> 32)];
    const int hi = chart.vertex_source[static_cast<int>(key & 0xffffffff)];
    seg.mesh.positions.row(cr.id) = (1 - cr.t) * seg.mesh.positions.row(lo) + cr.t * seg.mesh.positions.row(hi);
    seg.field[cr.id] = (1 - cr.t) * seg.field[lo] + cr.t * seg.field[hi];
  }
  int total = seg.mesh.num_faces();
  for (const Split& split : splits) total += static_cast<int>(split.triangles.size()) - 1;
  int next_face = seg.mesh.num_faces();
  seg.mesh.triangles.conservativeResize(total, 3);
  for (const Split& split : splits) {
    const int f = chart.face_source[split.face];
    for (size_t i = 0; i < split.triangles.size(); ++i) {
      const int target = i == 0 ? f : next_face++;
      for (int c = 0; c < 3; ++c) seg.mesh.triangles(target, c) = seg_vertex(split.triangles[i][c]);
      if (i == 0) continue;
      seg.source_face.push_back(seg.source_face[f]);
      seg.primitive_of_face.push_back(prim);
      seg.primitives[prim].faces.push_back(target);
    }
  }
  for (auto& comp : seg.components)
    if (comp.component == seg.primitives[prim].component) comp.faces = 0;
  for (const auto& pr : seg.primitives)
    for (auto& comp : seg.components)
      if (comp.component == pr.component && comp.component == seg.primitives[prim].component)
        comp.faces += static_cast<int>(pr.faces.size());
  return path;
}

// The cuts of a cylinder or body in exact mode, inserted into seg.mesh one at a time, each
// found as cut_to_disk finds it (the longest loop on the circle, the others free, the shortest
// segment from it to the nearest inner loop) on the primitive cut open along the earlier ones.
// Stops early, with a note, if a segment cannot be inserted; cut_to_disk then finishes along
// edges.
std::vector<std::vector<int>> insert_exact_cuts(Segmentation& seg, int prim, const ChartOptions& options,
                                                std::vector<std::string>& notes) {
  std::vector<std::vector<int>> cuts;
  for (;;) {
    const Topology topology = build_topology(seg.mesh);
    Chart chart;
    extract_faces(seg, topology, seg.primitives[prim].faces, path_edges(cuts), chart);
    const Topology t = build_topology(chart.mesh);
    const std::vector<std::vector<int>> loops = loops_by_length(chart.mesh, t);
    if (loops.size() <= 1) break;
    const UVs uv = cut_map(chart.mesh, t, loops[0], options);
    const std::pair<int, int> best = shortest_cut_segment(uv, loops).first;
    std::vector<int> path = insert_segment(seg, prim, chart, uv, best.first, best.second);
    if (path.empty()) {
      notes.push_back("exact cut: the shortest segment between two loops of primitive " + std::to_string(prim) +
                      " leaves the map or does not lift to one chain; cut along edges instead");
      break;
    }
    cuts.push_back(std::move(path));
  }
  return cuts;
}

// Moves the image of vertex c to the centre of the unit disk by the disk automorphism
// z -> (z - a) / (1 - conj(a) z), which keeps the boundary on the circle; kept only if the
// map stays injective.
void center_on(UVs& uv, const Triangles& tris, const std::vector<int>& loop, int c) {
  const std::complex<double> a(uv(c, 0), uv(c, 1));
  if (std::abs(a) >= 0.95 || std::abs(a) < 1e-9) return;
  UVs moved = uv;
  for (Eigen::Index v = 0; v < uv.rows(); ++v) {
    const std::complex<double> z(uv(v, 0), uv(v, 1));
    const std::complex<double> w = (z - a) / (1.0 - std::conj(a) * z);
    moved(v, 0) = w.real();
    moved(v, 1) = w.imag();
  }
  if (check_injective(tris, moved, loop).injective()) uv = std::move(moved);
}

// The multilayered virtual boundary (the paper's reference [26]): rings of virtual vertices
// and triangles outside a boundary chain. The outermost ring is pinned on the convex domain
// and the real boundary moves freely inside it, so a triangle with all three corners on the
// boundary (an ear of a zigzag contour) keeps its shape instead of being flattened onto a
// circle arc or a straight side. The extended map is still a Tutte embedding with a convex
// boundary, so the real triangles stay injective.
constexpr int kVirtualLayers = 2;

struct Extension {
  std::vector<Eigen::Vector3d> points;
  std::vector<std::array<int, 3>> triangles;
  int real_vertices = 0;

  explicit Extension(const TriMesh& m) : real_vertices(m.num_vertices()) {
    for (int v = 0; v < m.num_vertices(); ++v) points.push_back(point(m, v));
    for (int f = 0; f < m.num_faces(); ++f) triangles.push_back({m.triangles(f, 0), m.triangles(f, 1), m.triangles(f, 2)});
  }

  TriMesh mesh() const {
    TriMesh out;
    out.positions.resize(static_cast<Eigen::Index>(points.size()), 3);
    for (size_t v = 0; v < points.size(); ++v) out.positions.row(v) = points[v].transpose();
    out.triangles.resize(static_cast<Eigen::Index>(triangles.size()), 3);
    for (size_t f = 0; f < triangles.size(); ++f)
      for (int c = 0; c < 3; ++c) out.triangles(f, c) = triangles[f][c];
    return out;
  }

  // Adds `layers` rings outside chain (consecutive boundary vertices in loop order, closed or
  // open), each `growth` times wider than the one before, and returns the chains of every
  // layer, the real chain first.
  std::vector<std::vector<int>> add_layers(const TriMesh& m, const Topology& t, const std::vector<int>& loop,
                                           const std::vector<int>& chain, bool closed,
                                           int layers = kVirtualLayers, double growth = 1.0) {
    std::unordered_map<int, size_t> position;
    for (size_t i = 0; i < loop.size(); ++i) position[loop[i]] = i;
    std::vector<Eigen::Vector3d> offset;
    for (int u : chain) {
      const size_t i = position.at(u);
      const Eigen::Vector3d prev = point(m, loop[(i + loop.size() - 1) % loop.size()]);
      const Eigen::Vector3d next = point(m, loop[(i + 1) % loop.size()]);
      const Eigen::Vector3d x = point(m, u);
      Eigen::Vector3d normal = Eigen::Vector3d::Zero(), inner = Eigen::Vector3d::Zero();
      int count = 0;
      for (int h : outgoing(t, u)) {
        const int f = he_face(h);
        normal += (point(m, m.triangles(f, 1)) - point(m, m.triangles(f, 0)))
                      .cross(point(m, m.triangles(f, 2)) - point(m, m.triangles(f, 0)));
        inner += point(m, he_head(t, h));
        ++count;
      }
      Eigen::Vector3d out = (next - prev).cross(normal);
      if (out.norm() < 1e-300) out = x - inner / std::max(count, 1);
      if (out.dot(x - inner / std::max(count, 1)) < 0 && count > 2) out = -out;
      const double length = 0.5 * ((x - prev).norm() + (x - next).norm());
      offset.push_back(out.normalized() * length);
    }
    std::vector<std::vector<int>> rings{chain};
    double width = 1.0;
    for (int layer = 0; layer < layers; ++layer, width *= growth) {
      const std::vector<int>& cur = rings.back();
      std::vector<int> next_chain;
      for (size_t i = 0; i < cur.size(); ++i) {
        points.push_back(points[cur[i]] + width * offset[i]);
        next_chain.push_back(static_cast<int>(points.size()) - 1);
      }
      const size_t edges = closed ? cur.size() : cur.size() - 1;
      for (size_t i = 0; i < edges; ++i) {
        const size_t j = (i + 1) % cur.size();
        triangles.push_back({cur[j], cur[i], next_chain[i]});
        triangles.push_back({cur[j], next_chain[i], next_chain[j]});
      }
      rings.push_back(std::move(next_chain));
    }
    return rings;
  }
};

// Chord-length parameters in [0, 1] along an open chain.
std::vector<double> chain_parameters(const std::vector<Eigen::Vector3d>& pts, const std::vector<int>& chain) {
  std::vector<double> s(chain.size(), 0.0);
  for (size_t i = 1; i < chain.size(); ++i) s[i] = s[i - 1] + (pts[chain[i]] - pts[chain[i - 1]]).norm();
  for (double& x : s) x = s.back() > 0 ? x / s.back() : 0;
  return s;
}

// Disk chart: the virtual ring pinned on the unit circle, or on the unit square with corners at
// its quarter points by chord length. center: a chart vertex to move to the disk's centre, or -1.
UVs map_disk(Chart& chart, const Topology& t, const std::vector<int>& loop, DiskDomain domain,
             const ChartOptions& options, int center) {
  // With relaxation the rings widen outwards, so that the chart sits well inside the circle
  // and has room to take its own shape.
  Extension ext(chart.mesh);
  const std::vector<int> outer = options.relax ? ext.add_layers(chart.mesh, t, loop, loop, true, 4, 2.5).back()
                                               : ext.add_layers(chart.mesh, t, loop, loop, true).back();
  const TriMesh m = ext.mesh();
  const Topology mt = build_topology(m);
  Pinned pinned;
  if (domain == DiskDomain::Circle) {
    pinned = pin_on_circle(m, outer);
  } else {
    pinned = Pinned{std::vector<int>(m.num_vertices(), -1), UVs(0, 2)};
    std::vector<int> closed_outer = outer;
    closed_outer.push_back(outer.front());
    const std::vector<double> s = chain_parameters(ext.points, closed_outer);
    const Eigen::Vector2d corners[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    for (size_t i = 0; i < outer.size(); ++i) {
      const double u = 4 * s[i];
      const int side = std::min(3, static_cast<int>(u));
      // Each side bows out by a hair, so the domain is strictly convex: on exactly straight
      // sides, long runs of pinned vertices leave the solve ill-conditioned near them.
      const double t = u - side;
      const Eigen::Vector2d along = corners[(side + 1) % 4] - corners[side];
      const Eigen::Vector2d outward(along.y(), -along.x());
      pinned.pin(outer[i], corners[side] + t * along + 0.01 * std::sin(M_PI * t) * outward);
    }
  }
  UVs uv = solve(m, mt, pinned, options, chart.mesh.num_faces());
  if (center >= 0 && domain == DiskDomain::Circle) center_on(uv, m.triangles, outer, center);
  if (options.relax) {
    // The chart alone, its boundary free behind the barrier (relax.h). Should that still end
    // in an overlap (the exact check caught what the barrier did not), the chart is relaxed
    // again inside its virtual rings, the outermost ring fixed (relax.h, Scaffold).
    const UVs real = uv.topRows(ext.real_vertices);
    RelaxResult free = relax_chart(chart.mesh, real, loop, {}, options.relax_options);
    if (!free.stopped_by_overlap && !free.kept_initial) {
      chart.domain += "+relaxed";
      return free.uv;
    }
    Scaffold scaffold;
    scaffold.fixed.assign(m.num_vertices(), 0);
    for (int v : outer) scaffold.fixed[v] = 1;
    scaffold.face_weight.assign(m.num_faces(), 1e-3);
    std::fill(scaffold.face_weight.begin(), scaffold.face_weight.begin() + chart.mesh.num_faces(), 1.0);
    RelaxResult relaxed = relax_chart(m, uv, outer, {}, options.relax_options, scaffold);
    if (!relaxed.kept_initial) {
      uv = std::move(relaxed.uv);
      chart.domain += "+relaxed";
    }
  }
  return uv.topRows(ext.real_vertices);
}

// Cylinder chart on [0, width] x [0, 1]: beta_1 along the bottom, beta_2 along the top (each
// behind its virtual rings), the two copies of the cut on the vertical sides at equal heights.
UVs map_cylinder(Chart& chart, const Topology& t, const std::vector<int>& loop, const std::vector<size_t>& corner_at,
                 double width, const ChartOptions& options) {
  auto segment = [&](size_t from, size_t to) {
    std::vector<int> out;
    for (size_t i = corner_at[from];; i = (i + 1) % loop.size()) {
      out.push_back(loop[i]);
      if (i == corner_at[to]) break;
    }
    return out;
  };
  const std::vector<int> bottom = segment(0, 1), right = segment(1, 2), top = segment(2, 3), left = segment(3, 0);
  Extension ext(chart.mesh);
  const auto bottom_layers = ext.add_layers(chart.mesh, t, loop, bottom, false);
  const auto top_layers = ext.add_layers(chart.mesh, t, loop, top, false);
  const TriMesh m = ext.mesh();
  const Topology mt = build_topology(m);
  Pinned pinned{std::vector<int>(m.num_vertices(), -1), UVs(0, 2)};
  const std::vector<double> sb = chain_parameters(ext.points, bottom_layers.back());
  const std::vector<double> st = chain_parameters(ext.points, top_layers.back());
  for (size_t i = 0; i < sb.size(); ++i) pinned.pin(bottom_layers.back()[i], {width * sb[i], 0.0});
  for (size_t i = 0; i < st.size(); ++i) pinned.pin(top_layers.back()[i], {width * (1 - st[i]), 1.0});
  // Heights on the cut: chord length along the real cut between margins that the virtual
  // columns take, the same for both copies (keyed by the vertex they copy).
  const std::vector<double> lambda = chain_parameters(ext.points, right);
  double cut_length = 0, ring = 0;
  for (size_t i = 1; i < right.size(); ++i) cut_length += (ext.points[right[i]] - ext.points[right[i - 1]]).norm();
  for (const auto* layers : {&bottom_layers, &top_layers})
    for (size_t l = 1; l < layers->size(); ++l)
      ring += (ext.points[(*layers)[l].front()] - ext.points[(*layers)[l - 1].front()]).norm() +
              (ext.points[(*layers)[l].back()] - ext.points[(*layers)[l - 1].back()]).norm();
  ring /= 4 * kVirtualLayers;  // mean virtual step
  const double step = ring / (cut_length + 2 * kVirtualLayers * ring);
  std::unordered_map<int, double> height;  // by source vertex
  for (size_t i = 0; i < right.size(); ++i)
    height[chart.vertex_source[right[i]]] = kVirtualLayers * step + (1 - 2 * kVirtualLayers * step) * lambda[i];
  for (int v : right) pinned.pin(v, {width, height.at(chart.vertex_source[v])});
  for (int v : left) pinned.pin(v, {0.0, height.at(chart.vertex_source[v])});
  // The virtual columns under and over the corners.
  for (int l = 1; l < kVirtualLayers; ++l) {
    const double below = (kVirtualLayers - l) * step, above = 1 - below;
    pinned.pin(bottom_layers[l].front(), {0.0, below});
    pinned.pin(bottom_layers[l].back(), {width, below});
    pinned.pin(top_layers[l].front(), {width, above});
    pinned.pin(top_layers[l].back(), {0.0, above});
  }
  UVs uv = solve(m, mt, pinned, options, chart.mesh.num_faces());
  if (options.relax) {
    // The chart alone (as for disks), the cut copies tied by one translation that is itself
    // optimized: the strip picks its own circumference and shear.
    std::vector<PeriodicPair> free_ties;
    for (const auto& [original, copy] : chart.cut_copies) {
      // Either copy may be on the right; one translation ties them right minus left.
      const bool copy_right = uv(copy, 0) > uv(original, 0);
      const int left = copy_right ? original : copy, right = copy_right ? copy : original;
      free_ties.push_back({left, right, (uv.row(right) - uv.row(left)).transpose()});
    }
    const UVs real = uv.topRows(ext.real_vertices);
    RelaxResult free = relax_chart(chart.mesh, real, loop, free_ties, options.relax_options, {}, true);
    if (!free.stopped_by_overlap && !free.kept_initial) {
      chart.domain += "+relaxed";
      return free.uv;
    }
    // Else inside the virtual rings: their outermost chains stay on the bottom and top lines,
    // the two sides (cut copies and virtual columns) stay tied by the translation between
    // them, so the strip keeps closing seamlessly and cannot overlap itself.
    Scaffold scaffold;
    scaffold.fixed.assign(m.num_vertices(), 0);
    for (int v : bottom_layers.back()) scaffold.fixed[v] = 1;
    for (int v : top_layers.back()) scaffold.fixed[v] = 1;
    scaffold.face_weight.assign(m.num_faces(), 1e-3);
    std::fill(scaffold.face_weight.begin(), scaffold.face_weight.begin() + chart.mesh.num_faces(), 1.0);
    std::vector<PeriodicPair> periodic;
    auto tie = [&](int a, int b) { periodic.push_back({a, b, (uv.row(b) - uv.row(a)).transpose()}); };
    for (const auto& [original, copy] : chart.cut_copies) tie(original, copy);
    for (int l = 1; l < kVirtualLayers; ++l) {
      tie(bottom_layers[l].front(), bottom_layers[l].back());
      tie(top_layers[l].back(), top_layers[l].front());
    }
    const std::vector<int> outline = mesh_boundary_loops(mt).front();
    RelaxResult relaxed = relax_chart(m, uv, outline, periodic, options.relax_options, scaffold);
    if (!relaxed.kept_initial) {
      uv = std::move(relaxed.uv);
      chart.domain += "+relaxed";
    }
  }
  return uv.topRows(ext.real_vertices);
}

// Cut edges from the tip of every cone of a component (its extremum of f) to the nearest
// vertex already cut or on the mesh boundary, along shortest edge paths; on a component with
// neither, a tree joining the tips. A single chart then opens its protrusions like the fingers
// of a glove instead of squeezing them through its boundary. Polygon diagonals are avoided.
// Returns the number of tips joined.
int add_tip_cuts(const Segmentation& seg, const Topology& topology, const std::vector<int>& faces, int component,
                 std::unordered_set<long long>& cut_edges) {
  const int nv = seg.mesh.num_vertices();
  std::vector<char> in_faces(seg.mesh.num_faces(), 0);
  for (int f : faces) in_faces[f] = 1;
  std::vector<int> tips;
  for (const Primitive& prim : seg.primitives) {
    if (prim.component != component || prim.type != PrimitiveType::Cone || prim.loops.empty()) continue;
    const BoundaryLoop& loop = seg.loops[prim.loops.front()];
    // A cone bounded by the mesh boundary is already open there (a flat disk needs no cut).
    if (loop.primitive_b < 0) continue;
    double loop_f = 0;
    for (int v : loop.vertices) loop_f += seg.field[v];
    loop_f /= static_cast<double>(loop.vertices.size());
    const std::unordered_set<int> on_loop(loop.vertices.begin(), loop.vertices.end());
    int tip = -1;
    double farthest = -1;
    for (int f : prim.faces)
      for (int c = 0; c < 3; ++c) {
        const int v = seg.mesh.triangles(f, c);
        const double d = std::abs(seg.field[v] - loop_f);
        if (!on_loop.count(v) && d > farthest) {
          farthest = d;
          tip = v;
        }
      }
    if (tip >= 0) tips.push_back(tip);
  }
  if (tips.empty()) return 0;
  std::vector<char> reached(nv, 0);  // on a cut, the boundary or a tip path
  bool any = false;
  for (int f : faces)
    for (int c = 0; c < 3; ++c) {
      const int h = 3 * f + c, u = topology.tail[h], w = he_head(topology, h);
      const int o = topology.twin[h];
      if (o < 0 || !in_faces[he_face(o)] || cut_edges.count(edge_key(u, w))) reached[u] = reached[w] = any = 1;
    }
  size_t first = 0;
  if (!any) reached[tips[first++]] = 1;  // closed genus-0: grow the tree from one tip
  auto diagonal = [&](int h) {
    const int o = topology.twin[h];
    return seg.mesh.polygon_ids.size() && o >= 0 && seg.mesh.polygon_ids[he_face(h)] == seg.mesh.polygon_ids[he_face(o)];
  };
  int joined = 0;
  for (size_t i = first; i < tips.size(); ++i) {
    if (reached[tips[i]]) continue;
    // Dijkstra from the tip to the nearest reached vertex, over the component's edges.
    std::unordered_map<int, double> dist{{tips[i], 0.0}};
    std::unordered_map<int, int> from;
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
    heap.push({0.0, tips[i]});
    int end = -1;
    while (!heap.empty()) {
      const auto [d, u] = heap.top();
      heap.pop();
      if (d > dist[u]) continue;
      if (reached[u]) {
        end = u;
        break;
      }
      for (int h : outgoing(topology, u)) {
        if (!in_faces[he_face(h)] || diagonal(h)) continue;
        const int w = he_head(topology, h);
        const double nd = d + (point(seg.mesh, w) - point(seg.mesh, u)).norm();
        auto it = dist.find(w);
        if (it == dist.end() || nd < it->second) {
          dist[w] = nd;
          from[w] = u;
          heap.push({nd, w});
        }
      }
    }
    if (end < 0) continue;
    for (int v = end; v != tips[i]; v = from.at(v)) {
      cut_edges.insert(edge_key(v, from.at(v)));
      reached[v] = 1;
    }
    reached[tips[i]] = 1;
    ++joined;
  }
  return joined;
}

// A primitive's chart; in exact mode the cuts inserted into the mesh come in exact_cuts.
Chart parameterize_cut_primitive(const Segmentation& seg, const Topology& topology, int prim,
                                 const ChartOptions& options, const std::vector<std::vector<int>>& exact_cuts);

}  // namespace

const char* to_string(DiskDomain domain) { return domain == DiskDomain::Circle ? "circle" : "square"; }

const char* to_string(ChartLayout layout) {
  switch (layout) {
    case ChartLayout::Primitives: return "primitives";
    case ChartLayout::Components: return "components";
    case ChartLayout::Auto: return "auto";
  }
  return "unknown";
}

const char* to_string(CylinderDomain domain) {
  switch (domain) {
    case CylinderDomain::Square: return "square";
    case CylinderDomain::Rectangle: return "rectangle";
    case CylinderDomain::Annulus: return "annulus";
  }
  return "unknown";
}

Chart parameterize_primitive(const Segmentation& seg, const Topology& topology, int prim,
                             const ChartOptions& options) {
  return parameterize_cut_primitive(seg, topology, prim, options, {});
}

namespace {

Chart parameterize_cut_primitive(const Segmentation& seg, const Topology& topology, int prim,
                                 const ChartOptions& options, const std::vector<std::vector<int>>& exact_cuts) {
  if (prim < 0 || prim >= static_cast<int>(seg.primitives.size()))
    throw InvalidInputError("parameterize_primitive: no primitive " + std::to_string(prim));
  Chart chart;
  chart.primitive = prim;
  chart.type = seg.primitives[prim].type;
  chart.component = seg.primitives[prim].component;
  extract_faces(seg, topology, seg.primitives[prim].faces, {}, chart);
  Topology t = build_topology(chart.mesh);
  std::vector<std::vector<int>> loops = loops_by_length(chart.mesh, t);
  const int k = static_cast<int>(loops.size());
  const int genus = (2 - euler_characteristic(t) - k) / 2;
  if (k == 0 || genus != 0) {
    std::ostringstream msg;
    msg << "primitive " << prim << " is not a disk with holes (genus " << genus << ", " << k
        << " boundary loops): it cannot be parameterized";
    throw TopologyError(msg.str());
  }
  const double circumference = k == 2 ? 0.5 * (loop_length(chart.mesh, loops[0]) + loop_length(chart.mesh, loops[1])) : 0.0;
  if (!exact_cuts.empty()) {
    // Cut open along the inserted cuts (exact mode): every cut vertex falls apart into one
    // chart vertex per side, the first taken as the original, the others as its copies.
    Chart cut;
    cut.primitive = chart.primitive;
    cut.type = chart.type;
    cut.component = chart.component;
    extract_faces(seg, topology, seg.primitives[prim].faces, path_edges(exact_cuts), cut);
    std::unordered_map<int, std::vector<int>> copies;
    for (const auto& path : exact_cuts)
      for (int v : path) copies.emplace(v, std::vector<int>{});
    for (int v = 0; v < cut.mesh.num_vertices(); ++v) {
      auto it = copies.find(cut.vertex_source[v]);
      if (it != copies.end()) it->second.push_back(v);
    }
    for (const auto& path : exact_cuts)
      for (int v : path) {
        std::vector<int>& mine = copies.at(v);
        for (size_t i = 1; i < mine.size(); ++i) cut.cut_copies.emplace_back(mine[0], mine[i]);
        mine.resize(std::min<size_t>(mine.size(), 1));  // a vertex on two cuts pairs once
      }
    cut.cuts = exact_cuts;
    cut.notes.push_back(std::to_string(exact_cuts.size()) + " cut(s) inserted into the mesh (exact mode)");
    chart = std::move(cut);
    t = build_topology(chart.mesh);
  }
  std::vector<int> boundary;
  if (k == 1) {
    boundary = loops[0];
    chart.domain = to_string(options.disk);
    int center = -1;
    if (options.center_critical_point) {
      // The extremum of f inside the cone: the vertex farthest in f from its boundary.
      double boundary_f = 0;
      for (int v : boundary) boundary_f += seg.field[chart.vertex_source[v]];
      boundary_f /= boundary.size();
      std::vector<char> on_boundary(chart.mesh.num_vertices(), 0);
      for (int v : boundary) on_boundary[v] = 1;
      double best = -1;
      for (int v = 0; v < chart.mesh.num_vertices(); ++v) {
        const double d = std::abs(seg.field[chart.vertex_source[v]] - boundary_f);
        if (!on_boundary[v] && d > best) {
          best = d;
          center = v;
        }
      }
    }
    chart.uv = map_disk(chart, t, boundary, options.disk, options, center);
  } else if (k == 2 && options.cylinder == CylinderDomain::Annulus) {
    chart.domain = "annulus";
    boundary = loops[0];
    // The paper's Omega': the outer loop's virtual ring on the unit circle, the inner loop and
    // its virtual rings free inside.
    Extension ext(chart.mesh);
    const std::vector<int> outer = ext.add_layers(chart.mesh, t, loops[0], loops[0], true).back();
    ext.add_layers(chart.mesh, t, loops[1], loops[1], true);
    const TriMesh m = ext.mesh();
    chart.uv = solve(m, build_topology(m), pin_on_circle(m, outer), options, chart.mesh.num_faces())
                   .topRows(ext.real_vertices);
  } else if (k == 2) {
    cut_to_disk(chart, options);
    t = build_topology(chart.mesh);
    boundary = mesh_boundary_loops(t).front();
    const std::vector<int>& cut = chart.cuts.front();
    const int p_src = cut.front(), q_src = cut.back();
    double cut_length = 0;
    for (size_t i = 1; i < cut.size(); ++i)
      cut_length += (point(seg.mesh, cut[i]) - point(seg.mesh, cut[i - 1])).norm();
    std::vector<size_t> corners;
    for (size_t i = 0; i < boundary.size(); ++i) {
      const int src = chart.vertex_source[boundary[i]];
      if (src == p_src || src == q_src) corners.push_back(i);
    }
    if (corners.size() != 4) throw TopologyError("cylinder cut: expected 4 corners, found " + std::to_string(corners.size()));
    // Start at the copy of p whose next corner is the other copy of p: that side is beta_1.
    size_t first = 0;
    for (size_t i = 0; i < 4; ++i) {
      const int a = chart.vertex_source[boundary[corners[i]]], b = chart.vertex_source[boundary[corners[(i + 1) % 4]]];
      if (a == p_src && b == p_src) first = i;
    }
    std::vector<size_t> corner_at;
    for (size_t i = 0; i < 4; ++i) corner_at.push_back(corners[(first + i) % 4]);
    const double width = options.cylinder == CylinderDomain::Rectangle && cut_length > 0 ? circumference / cut_length : 1.0;
    chart.domain = to_string(options.cylinder);
    chart.uv = map_cylinder(chart, t, boundary, corner_at, width, options);
  } else {
    cut_to_disk(chart, options);
    t = build_topology(chart.mesh);
    boundary = mesh_boundary_loops(t).front();
    chart.domain = to_string(options.disk);
    chart.uv = map_disk(chart, t, boundary, options.disk, options, -1);
  }
  chart.distortion = measure_distortion(chart.mesh, chart.uv, false);
  chart.injectivity = check_injective(chart.mesh.triangles, chart.uv, boundary);
  return chart;
}

}  // namespace

const char* chart_kind(const Chart& chart) { return chart.primitive < 0 ? "component" : to_string(chart.type); }

Chart parameterize_component(const Segmentation& seg, const Topology& topology, int component,
                             const ChartOptions& options) {
  Chart chart;
  chart.component = component;
  chart.type = PrimitiveType::Body;
  std::vector<int> faces;
  for (int f = 0; f < seg.mesh.num_faces(); ++f)
    if (seg.primitives[seg.primitive_of_face[f]].component == component) faces.push_back(f);
  if (faces.empty()) throw InvalidInputError("parameterize_component: no component " + std::to_string(component));
  // A spanning tree of the component's shape graph keeps primitives glued; every shared loop
  // off the tree closes a cycle of the graph, a handle, and is cut open.
  std::vector<int> owner;  // union-find over primitives
  owner.resize(seg.primitives.size());
  std::iota(owner.begin(), owner.end(), 0);
  auto find = [&](int x) {
    while (owner[x] != x) x = owner[x] = owner[owner[x]];
    return x;
  };
  std::vector<const BoundaryLoop*> cut_loops, tree_loops;
  int mesh_loops = 0;
  for (const BoundaryLoop& loop : seg.loops) {
    if (seg.primitives[loop.primitive_a].component != component) continue;
    if (loop.primitive_b < 0) {
      ++mesh_loops;
      continue;
    }
    const int a = find(loop.primitive_a), b = find(loop.primitive_b);
    if (a == b) {
      cut_loops.push_back(&loop);
    } else {
      owner[a] = b;
      tree_loops.push_back(&loop);
    }
  }
  std::unordered_set<long long> cut_edges;
  for (const BoundaryLoop* loop : cut_loops) {
    const auto& v = loop->vertices;
    for (size_t i = 0; i < v.size(); ++i) cut_edges.insert(edge_key(v[i], v[(i + 1) % v.size()]));
  }
  const int tip_cuts = add_tip_cuts(seg, topology, faces, component, cut_edges);
  // A closed genus-0 component without tips to join needs a boundary: a slit along half of
  // its longest contour (a whole contour would cut it in two; a short one would map the sphere
  // through a pinhole).
  const bool slit = cut_loops.empty() && mesh_loops == 0 && tip_cuts == 0 && !tree_loops.empty();
  if (slit) {
    const auto longest = std::max_element(tree_loops.begin(), tree_loops.end(), [](const auto* a, const auto* b) {
      return a->vertices.size() < b->vertices.size();
    });
    const auto& v = (*longest)->vertices;
    for (size_t i = 0; i < std::max<size_t>(2, v.size() / 2) && i + 1 < v.size(); ++i)
      cut_edges.insert(edge_key(v[i], v[i + 1]));
  }
  extract_faces(seg, topology, faces, cut_edges, chart);
  Topology t = build_topology(chart.mesh);
  const int k = static_cast<int>(mesh_boundary_loops(t).size());
  const int genus = (2 - euler_characteristic(t) - k) / 2;
  if (k == 0 || genus != 0) {
    std::ostringstream msg;
    msg << "component " << component << " does not open into a disk with holes (genus " << genus << ", " << k
        << " loops after cutting " << cut_loops.size() << " contours)";
    throw TopologyError(msg.str());
  }
  if (k > 1) {
    cut_to_disk(chart, options);
    t = build_topology(chart.mesh);
  }
  const std::vector<int> boundary = mesh_boundary_loops(t).front();
  chart.domain = to_string(options.disk);
  chart.uv = map_disk(chart, t, boundary, options.disk, options, -1);
  chart.distortion = measure_distortion(chart.mesh, chart.uv, false);
  chart.injectivity = check_injective(chart.mesh.triangles, chart.uv, boundary);
  std::ostringstream note;
  note << "one chart for component " << component << ": cut " << cut_loops.size() << " contour(s), "
       << tip_cuts << " path(s) to cone tips" << (slit ? ", a slit along half a contour" : "") << " and "
       << chart.cuts.size() << " path(s) between loops";
  chart.notes.push_back(note.str());
  return chart;
}

namespace {

// count charts made by make(i), computed on both cores. A chart that fails throws, naming what
// failed, unless `errors` is given: it then gets the message (and the chart stays empty).
template <typename Make>
std::vector<Chart> chart_all(size_t count, Make make, std::vector<std::string>* errors = nullptr) {
  std::vector<Chart> charts(count);
  std::vector<std::string> failed(count);
  std::atomic<size_t> next{0};
  auto work = [&]() {
    for (size_t i; (i = next++) < count;) {
      try {
        charts[i] = make(i);
      } catch (const std::exception& e) {
        failed[i] = e.what();
      }
    }
  };
  std::thread helper(work);
  work();
  helper.join();
  if (errors) {
    *errors = std::move(failed);
  } else {
    for (size_t i = 0; i < count; ++i)
      if (!failed[i].empty()) throw TopologyError(failed[i]);
  }
  return charts;
}

// Charts of prims. In exact mode the cuts of cylinders and bodies are first inserted into
// seg.mesh, one primitive after the other (each insertion changes the mesh), and the charts are
// then made in parallel on the refined mesh.
std::vector<Chart> chart_primitives(Segmentation& seg, const std::vector<int>& prims, const ChartOptions& options,
                                    std::vector<std::string>& notes) {
  std::unordered_map<int, std::vector<std::vector<int>>> exact;
  if (seg.boundary == BoundaryMode::Exact)
    for (int prim : prims) {
      const Primitive& p = seg.primitives[prim];
      const bool cut = p.type == PrimitiveType::Body ||
                       (p.type == PrimitiveType::Cylinder && options.cylinder != CylinderDomain::Annulus);
      if (!cut || p.genus != 0) continue;
      try {
        exact[prim] = insert_exact_cuts(seg, prim, options, notes);
      } catch (const std::exception& e) {
        notes.push_back("exact cut of primitive " + std::to_string(prim) + " failed (" + e.what() +
                        "); cut along edges instead");
      }
    }
  const Topology topology = build_topology(seg.mesh);
  const std::vector<std::vector<int>> none;
  return chart_all(prims.size(), [&](size_t i) {
    try {
      auto it = exact.find(prims[i]);
      return parameterize_cut_primitive(seg, topology, prims[i], options, it == exact.end() ? none : it->second);
    } catch (const std::exception& e) {
      throw TopologyError("chart of primitive " + std::to_string(prims[i]) + ": " + e.what());
    }
  });
}

// f at the centre of a chart's high-stretch part: the area-weighted mean of f over its
// triangles whose normalized stretch exceeds the threshold (paper, Section 3.3).
double split_value(const Segmentation& seg, const Chart& chart, double threshold) {
  const double norm = chart.distortion.area_3d > 0 ? std::sqrt(chart.distortion.area_uv / chart.distortion.area_3d) : 1.0;
  double sum = 0, weight = 0, all_sum = 0, all_weight = 0;
  for (int f = 0; f < chart.mesh.num_faces(); ++f) {
    const int a = chart.mesh.triangles(f, 0), b = chart.mesh.triangles(f, 1), c = chart.mesh.triangles(f, 2);
    const TriangleStretch st = triangle_stretch(point(chart.mesh, a), point(chart.mesh, b), point(chart.mesh, c),
                                                chart.uv.row(a).transpose(), chart.uv.row(b).transpose(),
                                                chart.uv.row(c).transpose());
    const double area = 0.5 * (point(chart.mesh, b) - point(chart.mesh, a)).cross(point(chart.mesh, c) - point(chart.mesh, a)).norm();
    const double fv = (seg.field[chart.vertex_source[a]] + seg.field[chart.vertex_source[b]] + seg.field[chart.vertex_source[c]]) / 3;
    all_sum += area * fv;
    all_weight += area;
    if (st.l2 * norm > threshold) {
      sum += area * fv;
      weight += area;
    }
  }
  return weight > 0 ? sum / weight : all_sum / std::max(all_weight, 1e-300);
}

}  // namespace

Atlas build_atlas(Segmentation& seg, const AtlasOptions& options) {
  Atlas atlas;
  auto t0 = Clock::now();
  const Topology topology = build_topology(seg.mesh);
  const int components = static_cast<int>(seg.components.size());
  const bool try_whole = options.layout == ChartLayout::Components ||
                         (options.layout == ChartLayout::Auto && options.stretch_threshold > 0);
  std::vector<char> whole(components, 0);  // components mapped as one chart
  if (try_whole) {
    std::vector<std::string> errors;
    const bool strict = options.layout == ChartLayout::Components;
    std::vector<Chart> charts = chart_all(components, [&](size_t c) {
      return parameterize_component(seg, topology, static_cast<int>(c), options.chart);
    }, strict ? nullptr : &errors);
    for (int c = 0; c < components; ++c) {
      Chart& chart = charts[c];
      std::ostringstream note;
      if (strict) {
        whole[c] = 1;
      } else if (!errors[c].empty()) {
        note << "component " << c << " charted per primitive: no single chart (" << errors[c] << ")";
      } else if (!chart.injectivity.injective() || chart.distortion.l2_normalized > options.stretch_threshold) {
        note << "component " << c << " charted per primitive: one chart would have normalized L2 stretch "
             << chart.distortion.l2_normalized << (chart.injectivity.injective() ? "" : " and not be injective")
             << " (threshold " << options.stretch_threshold << ")";
      } else {
        whole[c] = 1;
        note << "component " << c << " kept as one chart: normalized L2 stretch " << chart.distortion.l2_normalized
             << " <= " << options.stretch_threshold;
      }
      if (!note.str().empty()) atlas.notes.push_back(note.str());
      if (whole[c]) atlas.charts.push_back(std::move(chart));
    }
  }
  std::vector<int> prims;
  for (const auto& p : seg.primitives)
    if (!whole[p.component]) prims.push_back(p.id);
  for (Chart& c : chart_primitives(seg, prims, options.chart, atlas.notes)) atlas.charts.push_back(std::move(c));

  if (options.stretch_threshold > 0 && options.layout != ChartLayout::Components) {
    std::unordered_set<int> refused;
    for (int splits = 0; splits < options.max_splits;) {
      int worst = -1;
      for (size_t i = 0; i < atlas.charts.size(); ++i) {
        const Chart& c = atlas.charts[i];
        if (c.primitive >= 0 && c.distortion.l2_normalized > options.stretch_threshold && !refused.count(c.primitive) &&
            (worst < 0 || c.distortion.l2_normalized > atlas.charts[worst].distortion.l2_normalized))
          worst = static_cast<int>(i);
      }
      if (worst < 0) break;
      const Chart& c = atlas.charts[worst];
      const double value = split_value(seg, c, options.stretch_threshold);
      std::vector<int> pieces;
      try {
        pieces = split_primitive(seg, c.primitive, value);
      } catch (const InvalidInputError&) {
        refused.insert(c.primitive);
        std::ostringstream note;
        note << "chart of primitive " << c.primitive << " has normalized L2 stretch "
             << c.distortion.l2_normalized << " but no contour of f splits it cleanly";
        atlas.notes.push_back(note.str());
        continue;
      }
      ++splits;
      std::ostringstream note;
      note << "split primitive " << c.primitive << " (" << to_string(c.type) << ", normalized L2 stretch "
           << c.distortion.l2_normalized << " > " << options.stretch_threshold << ") along f = " << value
           << " into " << pieces.size() << " primitives";
      atlas.notes.push_back(note.str());
      std::vector<Chart> fresh = chart_primitives(seg, pieces, options.chart, atlas.notes);
      atlas.charts[worst] = std::move(fresh[0]);
      for (size_t i = 1; i < fresh.size(); ++i) atlas.charts.push_back(std::move(fresh[i]));
      // Ids of other primitives do not move in split_primitive, but their types may not
      // change either; refresh the type of every chart from the segmentation.
      for (auto& chart : atlas.charts)
        if (chart.primitive >= 0) chart.type = seg.primitives[chart.primitive].type;
    }
  }
  atlas.param_ms = ms_since(t0);

  t0 = Clock::now();
  std::vector<UVs> chart_uvs;
  std::vector<double> areas, uv_areas;
  for (const Chart& c : atlas.charts) {
    chart_uvs.push_back(c.uv);
    areas.push_back(c.distortion.area_3d);
    uv_areas.push_back(c.distortion.area_uv);
  }
  atlas.placements = pack_charts(chart_uvs, areas, options.pack, uv_areas);
  atlas.corner_uv = UVs::Zero(3 * seg.mesh.num_faces(), 2);
  for (size_t i = 0; i < atlas.charts.size(); ++i) {
    const Chart& c = atlas.charts[i];
    for (int lf = 0; lf < c.mesh.num_faces(); ++lf)
      for (int k = 0; k < 3; ++k)
        atlas.corner_uv.row(3 * c.face_source[lf] + k) =
            atlas.placements[i].apply(c.uv.row(c.mesh.triangles(lf, k)).transpose()).transpose();
  }
  // Exact cuts and adaptive splits may have refined the mesh since the start.
  const Topology final_topology = build_topology(seg.mesh);
  for (int h = 0; h < 3 * seg.mesh.num_faces(); ++h) {
    const int o = final_topology.twin[h];
    if (o < h) continue;  // boundary (o < 0) or seen from the other side
    // Corner h is the tail of h in its face; he_next(o) is the same vertex in the other face.
    if (atlas.corner_uv.row(h) != atlas.corner_uv.row(he_next(o)) ||
        atlas.corner_uv.row(he_next(h)) != atlas.corner_uv.row(o)) {
      const int u = final_topology.tail[h], v = he_head(final_topology, h);
      atlas.seam_edges.emplace_back(std::min(u, v), std::max(u, v));
    }
  }
  std::sort(atlas.seam_edges.begin(), atlas.seam_edges.end());
  atlas.total = measure_distortion(seg.mesh, atlas.corner_uv, true);
  // A chart injective in its own domain can still lose triangles to rounding once scaled and
  // moved into the atlas (a domain far thinner than the atlas's resolution): say which.
  for (size_t i = 0; i < atlas.charts.size(); ++i) {
    Chart& c = atlas.charts[i];
    int collapsed = 0;
    for (int f : c.face_source) {
      const Eigen::Vector2d a = atlas.corner_uv.row(3 * f).transpose(), b = atlas.corner_uv.row(3 * f + 1).transpose(),
                            d = atlas.corner_uv.row(3 * f + 2).transpose();
      collapsed += orient2d(a, b, d) <= 0;
    }
    if (collapsed == 0) continue;
    std::ostringstream note;
    note << "chart " << i << ": " << collapsed << " of its triangles are flipped or of zero area once packed into the atlas"
         << " (injective in its own domain, too thin for the atlas's precision)";
    c.notes.push_back(note.str());
    atlas.notes.push_back(note.str());
  }
  atlas.pack_ms = ms_since(t0);
  return atlas;
}

}  // namespace paragraph::param
