#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <deque>
#include <limits>
#include <optional>
#include <queue>
#include <sstream>
#include <tuple>
#include <unordered_map>
#include <unordered_set>

#include "chart_detail.h"
#include "coarsen.h"
#include "paragraph/errors.h"
#include "paragraph/parallel.h"
#include "paragraph/union_find.h"

namespace paragraph::param::detail {

// Per-face or per-vertex work arrays over seg.mesh for a chart of `faces`: mesh-sized arrays
// when the chart is a good part of the mesh, hash maps for a small one (a mesh-sized array
// per small primitive, or per slit of one, adds up).
bool dense_search(const Segmentation& seg, const std::vector<int>& faces) {
  return 16 * faces.size() >= static_cast<size_t>(seg.mesh.num_faces());
}

// A set of faces as a mesh of its own, glued across every edge between two of its faces except
// the cut edges. A vertex where the set touches itself (two fans of its faces meeting at one
// point) becomes one chart vertex per fan, so the chart is a manifold surface with simple
// boundary loops.
Topology extract_faces(const Segmentation& seg, const Topology& t, const std::vector<int>& faces,
                       const std::unordered_set<long long>& cut_edges, Chart& chart) {
  // Face -> index in `faces` (-1 if not one of them).
  const bool dense = dense_search(seg, faces);
  std::vector<int> dense_index(dense ? seg.mesh.num_faces() : 0, -1);
  std::unordered_map<int, int> sparse_index;
  for (size_t i = 0; i < faces.size(); ++i) {
    if (dense) dense_index[faces[i]] = static_cast<int>(i);
    else sparse_index[faces[i]] = static_cast<int>(i);
  }
  auto local_face = [&](int face) {
    if (dense) return dense_index[face];
    const auto it = sparse_index.find(face);
    return it == sparse_index.end() ? -1 : it->second;
  };
  // Union-find over corners (3 * local face + c): corners of one vertex in faces glued along
  // an edge belong to the same fan.
  const int nc = 3 * static_cast<int>(faces.size());
  const EdgeLookup cut(cut_edges, seg.mesh.num_vertices(), dense);
  // A vertex whose every edge joins two of the faces uncut has its whole star among them (the
  // mesh is vertex-manifold): its corners are one chart vertex. Only the others, at a cut, at
  // the mesh boundary or at the edge of `faces`, are sorted into fans.
  std::vector<char> splits(dense ? seg.mesh.num_vertices() : 0, 0);
  std::unordered_set<int> sparse_splits;
  std::vector<int> split_list;
  auto mark_split = [&](int v) {
    if (dense ? splits[v] == 0 : sparse_splits.insert(v).second) split_list.push_back(v);
    if (dense) splits[v] = 1;
  };
  auto may_split = [&](int v) { return dense ? splits[v] != 0 : sparse_splits.count(v) > 0; };
  for (size_t i = 0; i < faces.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const int h = 3 * faces[i] + c, o = t.twin[h];
      const int u = t.tail[h], v = he_head(t, h);
      if (o < 0 || local_face(he_face(o)) < 0 || cut.contains(u, v)) {
        mark_split(u);
        mark_split(v);
      }
    }
  // Around each vertex that may split (few: on the 590k-face torus a pass over every edge took
  // 24 ms), its corners on either side of an uncut edge between two of the faces are one fan.
  UnionFind fans(nc);
  for (int u : split_list)
    for_each_outgoing(t, u, [&](int h) {
      const int o = t.twin[h];
      if (o < 0) return;
      const int lf = local_face(he_face(h)), lg = local_face(he_face(o));
      if (lf < 0 || lg < 0 || cut.contains(u, he_head(t, h))) return;
      // h runs u -> v from u's corner of its face; its twin v -> u ends at u's corner there.
      fans.unite(3 * lf + h % 3, 3 * lg + (o % 3 + 1) % 3);
    });
  std::vector<int> vertex_of_class(nc, -1);
  // The chart vertex of a mesh vertex that does not split.
  std::vector<int> dense_vertex(dense ? seg.mesh.num_vertices() : 0, -1);
  std::unordered_map<int, int> sparse_vertex;
  chart.mesh.triangles.resize(static_cast<Eigen::Index>(faces.size()), 3);
  chart.face_source = faces;
  for (size_t i = 0; i < faces.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const int source = seg.mesh.triangles(faces[i], c);
      int& vertex = may_split(source) ? vertex_of_class[fans.find(3 * static_cast<int>(i) + c)]
                    : dense           ? dense_vertex[source]
                                      : sparse_vertex.emplace(source, -1).first->second;
      if (vertex < 0) {
        vertex = static_cast<int>(chart.vertex_source.size());
        chart.vertex_source.push_back(seg.mesh.triangles(faces[i], c));
      }
      chart.mesh.triangles(i, c) = vertex;
    }
  chart.mesh.positions.resize(static_cast<Eigen::Index>(chart.vertex_source.size()), 3);
  for (size_t v = 0; v < chart.vertex_source.size(); ++v)
    chart.mesh.positions.row(v) = seg.mesh.positions.row(chart.vertex_source[v]);
  if (seg.mesh.polygon_ids.size()) {
    chart.mesh.polygon_ids.resize(static_cast<Eigen::Index>(faces.size()));
    for (size_t i = 0; i < faces.size(); ++i) chart.mesh.polygon_ids[i] = seg.mesh.polygon_ids[faces[i]];
  }
  return derived_topology(chart.mesh, [&](int h) {
    const int o = t.twin[3 * faces[h / 3] + h % 3];
    const int lf = o < 0 ? -1 : local_face(he_face(o));
    return lf < 0 ? -1 : 3 * lf + o % 3;
  });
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
  // The two-edges-on-a-triangle rule depends on the edge a vertex was reached by, so the
  // search runs over half-edges (arrival at the head of h along h), not vertices: a vertex
  // reached first the wrong way may still be passed through the right way.
  const int nh = 3 * m.num_faces();
  auto third = [&](int h) {  // the vertex of h's face off h, or -1 for no face
    if (h < 0) return -1;
    const int f = he_face(h);
    return m.triangles(f, 0) + m.triangles(f, 1) + m.triangles(f, 2) - t.tail[h] - he_head(t, h);
  };
  for (int allow_diagonals = 0; allow_diagonals < 2; ++allow_diagonals) {
    std::vector<double> dist(nh, std::numeric_limits<double>::infinity());
    std::vector<int> prev(nh, -1);  // the half-edge before, -1 from a vertex of A
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
    // Steps along h from the end of `before` (-1: from a vertex of A, costing `start`).
    auto step = [&](int before, int h, double start) {
      const int u = t.tail[h], v = he_head(t, h);
      if (on_boundary[v] && !in_b[v]) return;
      if (!allow_diagonals && is_polygon_diagonal(m, t, h)) return;
      if (before >= 0) {
        // Two consecutive path edges on one triangle would leave that triangle flat on a
        // straight side of the domain.
        const int w = t.tail[before];
        if (v == w || third(h) == w || third(t.twin[h]) == w) return;
      }
      const Eigen::Vector2d x = uv.row(u).transpose(), y = uv.row(v).transpose();
      const double off = point_segment_distance(0.5 * (x + y), a, b) / scale;
      const double d = (before >= 0 ? dist[before] : start) + (y - x).norm() * (1 + kOffPenalty * off) + 1e-12 * scale;
      if (d < dist[h]) {
        dist[h] = d;
        prev[h] = before;
        heap.push({d, h});
      }
    };
    for (int s : loop_a)
      for_each_outgoing(t, s, [&](int h) { step(-1, h, kOffPenalty * (uv.row(s).transpose() - a).norm()); });
    int best_end = -1;
    double best_total = std::numeric_limits<double>::infinity();
    while (!heap.empty()) {
      const auto [d, h] = heap.top();
      heap.pop();
      if (d > dist[h]) continue;
      if (d >= best_total) break;
      const int u = he_head(t, h);
      if (in_b[u]) {
        const double total = d + kOffPenalty * (uv.row(u).transpose() - b).norm();
        if (total < best_total) {
          best_total = total;
          best_end = h;
        }
        continue;
      }
      if (on_boundary[u]) continue;  // inner path vertices stay off boundaries
      for_each_outgoing(t, u, [&](int next) { step(h, next, 0.0); });
    }
    if (best_end < 0) continue;
    std::vector<int> walk{he_head(t, best_end)};
    for (int h = best_end; h >= 0; h = prev[h]) walk.push_back(t.tail[h]);
    std::reverse(walk.begin(), walk.end());
    // Over half-edges the walk may pass a vertex twice (a detour to arrive the right way); a
    // cut must be a simple path, so such a loop is cut short, at the cost of the rule above.
    std::vector<int> path;
    std::unordered_map<int, size_t> at;
    for (int v : walk) {
      const auto it = at.find(v);
      if (it != at.end()) {
        for (size_t i = it->second + 1; i < path.size(); ++i) at.erase(path[i]);
        path.resize(it->second + 1);
        continue;
      }
      at[v] = path.size();
      path.push_back(v);
    }
    // No chords: an edge between two path vertices that are not neighbours on it would lie
    // beside one copy of the cut, both ends on the same straight side of the domain, so its
    // triangles (and a vertex whose neighbours are all on the path) would map flat. Jumping
    // from each vertex to the farthest one it is joined to leaves none, but for polygon
    // diagonals where those are avoided: a cut along one would split its polygon. Relaxation
    // undoes the flat triangle such a chord leaves; the fixed rectangle does not.
    std::vector<int> taut{path.front()};
    for (size_t i = 0; i + 1 < path.size();) {
      size_t next = i + 1;
      for_each_outgoing(t, path[i], [&](int h) {
        if (!allow_diagonals && is_polygon_diagonal(m, t, h)) return;
        const auto it = at.find(he_head(t, h));
        if (it != at.end() && it->second > next) next = it->second;
      });
      taut.push_back(path[next]);
      i = next;
    }
    if (allow_diagonals) notes.push_back("a cut had to cross a polygon diagonal");
    return taut;
  }
  std::ostringstream msg;
  msg << "chart: no edge path joins two boundary loops (" << loop_a.size() << " and " << loop_b.size()
      << " vertices) through the inside of the primitive";
  throw TopologyError(msg.str());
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

// cut_map of a large chart computed on its coarse chart (coarsen.h), whose loops are the
// chart's: the closest points of the loops' images are then those of a map of the coarse
// chart, and the chart's other vertices, put back between, only guide the cut's search.
UVs coarse_cut_map(const TriMesh& m, const std::vector<std::vector<int>>& loops, const ChartOptions& options) {
  const std::vector<char> keep = on_loops(m.num_vertices(), loops);
  const CoarseChart coarse = coarsen_chart(m, keep, coarsen_options(options, m.num_vertices()));
  return interpolate_chart(m, coarse,
                           cut_map(coarse.mesh, build_topology(coarse.mesh), coarse.coarse_vertices(loops[0]), options));
}

// The shortest segment from the outer loop (loops[0]) to each inner one, shortest first: its
// ends (p, q) and the index of the inner loop.
struct CutSegment {
  std::pair<int, int> ends;
  size_t loop = 0;
  double length = 0;
};
std::vector<CutSegment> cut_segments(const UVs& uv, const std::vector<std::vector<int>>& loops) {
  std::vector<CutSegment> out;
  for (size_t l = 1; l < loops.size(); ++l) {
    const auto pq = closest_pair(uv, loops[0], loops[l]);
    out.push_back({pq, l, (uv.row(pq.first) - uv.row(pq.second)).norm()});
  }
  std::stable_sort(out.begin(), out.end(), [](const CutSegment& x, const CutSegment& y) { return x.length < y.length; });
  return out;
}

// visit(w) for every neighbour w of v that a cut path may step to: along each outgoing
// half-edge, and the face's previous edge into v where no outgoing half-edge runs back along it
// (at a boundary vertex, the last face's); no polygon diagonal unless allowed (as in cut_path;
// its rule against two path edges on one triangle is for the straight sides of a square, and a
// tree-cut body maps to a disk). PathSteps lists the same steps for every vertex at once.
template <typename Visit>
void for_each_path_step(const TriMesh& m, const Topology& t, int v, bool allow_diagonals, Visit&& visit) {
  for_each_outgoing(t, v, [&](int h) {
    for (int e : {h, he_prev(h)}) {
      if (e != h && t.twin[e] >= 0) continue;  // its twin is one of v's outgoing half-edges
      const int w = e == h ? he_head(t, h) : t.tail[e];
      if (!allow_diagonals && is_polygon_diagonal(m, t, e)) continue;
      visit(w);
    }
  });
}

// The length of a step, only where a search needs it: most steps of a search lead to vertices it
// has settled.
double step_length(const TriMesh& m, int v, int w) { return (point(m, w) - point(m, v)).norm(); }

// Every vertex's steps (for_each_path_step's, which a change there must follow) with their
// lengths, in one array: for a search that settles most of a chart and many vertices more than
// once (the loop tree over a subdivided fertility's eight loops, 576k faces, settles 1.6 times
// as many vertices as the chart has), walking the half-edges and measuring at each visit was
// most of its time.
struct PathSteps {
  std::vector<int> offset, to;
  std::vector<double> length;

  PathSteps(const TriMesh& m, const Topology& t, bool allow_diagonals) {
    const int nv = m.num_vertices(), nh = static_cast<int>(t.tail.size());
    // Half-edge h gives the step from its tail to its head; a border half-edge also the step
    // back (for_each_path_step's way along the border into a vertex). These are the steps
    // for_each_path_step takes where every vertex has one fan of faces, as in every chart
    // (validate_mesh refuses pinched vertices; extraction and cuts split fans apart). Their
    // order is not its order, which no search depends on: a popped vertex offers each
    // neighbour its own length once.
    auto counts = [&](int h) { return allow_diagonals || !is_polygon_diagonal(m, t, h); };
    offset.assign(nv + 1, 0);
    for (int h = 0; h < nh; ++h) {
      if (!counts(h)) continue;
      ++offset[t.tail[h] + 1];
      if (t.twin[h] < 0) ++offset[he_head(t, h) + 1];
    }
    for (int v = 0; v < nv; ++v) offset[v + 1] += offset[v];
    to.resize(offset[nv]);
    length.resize(offset[nv]);
    std::vector<int> fill(offset.begin(), offset.end() - 1);
    for (int h = 0; h < nh; ++h) {
      if (!counts(h)) continue;
      // (w - u and u - w differ only in sign, bit for bit: one length serves both ways.)
      const int u = t.tail[h], w = he_head(t, h);
      const double l = step_length(m, u, w);
      to[fill[u]] = w;
      length[fill[u]++] = l;
      if (t.twin[h] >= 0) continue;
      to[fill[w]] = u;
      length[fill[w]++] = l;
    }
  }
};

// A shortest edge path from loop a to loop b, searched from both ends at once, one on each core.
// The searches grow in phases of as many settled vertices each, alone, and the meetings are
// looked for between phases: once each side has settled every vertex nearer than its reach (the
// least distance it has not settled), a meeting no longer than the two reaches together is the
// shortest path, which crosses from one settled set into the other somewhere. Each search pops its
// vertices in its own fixed order and the phases end by count, not by time, so the settled sets,
// the meetings and the path chosen among equally short ones (by vertex indices) are the same on
// every run. (Searches racing to meet, each stopping when the other's frontier allowed, gave
// different paths from run to run where several were about equally short, as on subdivided
// meshes.) Empty if b cannot be reached.
std::vector<int> two_loop_path(const TriMesh& m, const Topology& t, const std::vector<int>& a, const std::vector<int>& b,
                               bool allow_diagonals) {
  const int nv = m.num_vertices();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  using Entry = std::pair<double, int>;
  struct Side {
    std::vector<double> dist;
    std::vector<int> pred;
    std::vector<char> settled;
    std::priority_queue<Entry, std::vector<Entry>, std::greater<>> heap;
    std::vector<int> fresh;  // settled in the last phase
    double reach = 0;        // every vertex nearer than this is settled
    Side(int n, const std::vector<int>& sources)
        : dist(n, std::numeric_limits<double>::infinity()), pred(n, -1), settled(n, 0) {
      for (int v : sources) {
        dist[v] = 0;
        heap.emplace(0.0, v);
      }
    }
  };
  Side sides[2] = {Side(nv, a), Side(nv, b)};
  // About 32 phases for a search over the whole chart: few enough that starting threads costs
  // little, many enough that the last overshoots little.
  const size_t phase = static_cast<size_t>(std::max(4096, nv / 32));
  auto advance = [&](Side& side) {
    side.fresh.clear();
    auto stale = [&]() {
      const auto [d, v] = side.heap.top();
      return side.settled[v] || d > side.dist[v];
    };
    // The first phase settles every source, whatever their number, so that each side's reach is
    // positive from then on.
    while (!side.heap.empty() && (side.fresh.size() < phase || side.heap.top().first == 0)) {
      if (stale()) {
        side.heap.pop();
        continue;
      }
      const auto [d, v] = side.heap.top();
      side.heap.pop();
      side.settled[v] = 1;
      side.fresh.push_back(v);
      for_each_path_step(m, t, v, allow_diagonals, [&](int w) {
        if (side.settled[w]) return;
        const double nd = d + step_length(m, v, w);
        if (nd < side.dist[w]) {
          side.dist[w] = nd;
          side.pred[w] = v;
          side.heap.emplace(nd, w);
        }
      });
    }
    while (!side.heap.empty() && stale()) side.heap.pop();
    side.reach = side.heap.empty() ? kInf : side.heap.top().first;
  };
  // The best meeting: its length (summed from a's end, always in the same order), the vertex on
  // a's side and the one on b's (the same vertex, or the two ends of the edge that joins them).
  struct Meeting {
    double length = std::numeric_limits<double>::infinity();
    int from_a = -1, from_b = -1;
    bool operator<(const Meeting& o) const {
      return std::tie(length, from_a, from_b) < std::tie(o.length, o.from_a, o.from_b);
    }
  };
  // The meetings of the vertices one side settled in the last phase with those the other has. A
  // vertex the other side has not even reached has no settled neighbour there: most are skipped.
  auto meetings = [&](int me) {
    const Side& other = sides[1 - me];
    Meeting best;
    for (int v : sides[me].fresh) {
      if (other.dist[v] == kInf) continue;
      if (other.settled[v]) best = std::min(best, Meeting{sides[0].dist[v] + sides[1].dist[v], v, v});
      for_each_path_step(m, t, v, allow_diagonals, [&](int w) {
        if (!other.settled[w]) return;
        const int at_a = me == 0 ? v : w, at_b = me == 0 ? w : v;
        const double length = sides[0].dist[at_a] + step_length(m, at_a, at_b) + sides[1].dist[at_b];
        best = std::min(best, Meeting{length, at_a, at_b});
      });
    }
    return best;
  };
  // A side that runs dry has settled all it can reach, the other's loop too where it can be
  // reached, so its reach is infinite and the meeting found so far (if any) stands.
  Meeting best;
  do {
    run_both([&]() { advance(sides[0]); }, [&]() { advance(sides[1]); });
    Meeting found[2];
    run_both([&]() { found[0] = meetings(0); }, [&]() { found[1] = meetings(1); });
    best = std::min({best, found[0], found[1]});
  } while (!(best.length <= sides[0].reach + sides[1].reach));
  if (best.from_a < 0) return {};
  std::vector<int> path{best.from_a};
  for (int u = best.from_a; sides[0].pred[u] >= 0;) path.push_back(u = sides[0].pred[u]);
  std::reverse(path.begin(), path.end());
  if (best.from_b != best.from_a) path.push_back(best.from_b);
  for (int u = best.from_b; sides[1].pred[u] >= 0;) path.push_back(u = sides[1].pred[u]);
  return path;
}

// Paths along mesh edges that join every loop to loops[0] (the longest) as a tree, by one
// Dijkstra over 3D edge lengths that grows from loops[0]: the first unjoined loop the search
// reaches is joined along the path it came by, and that path and loop become sources too (two
// loops are joined by two_loop_path, the same shortest path found from both ends at once).
// A path runs through interior vertices only, and along polygon diagonals only if allowed.
// Each path goes from the tree to a new loop; TopologyError if a loop cannot be reached.
std::vector<std::vector<int>> loop_tree_paths(const TriMesh& m, const Topology& t,
                                              const std::vector<std::vector<int>>& loops, bool allow_diagonals) {
  if (loops.size() == 2) {
    std::vector<int> path = two_loop_path(m, t, loops[0], loops[1], allow_diagonals);
    if (path.empty()) throw TopologyError("a chart's 1 of 2 boundary loops cannot be reached from its longest loop");
    return {std::move(path)};
  }
  const int nv = m.num_vertices();
  const PathSteps steps(m, t, allow_diagonals);
  std::vector<int> loop_of(nv, -1);
  for (size_t l = 0; l < loops.size(); ++l)
    for (int v : loops[l]) loop_of[v] = static_cast<int>(l);
  std::vector<char> joined(loops.size(), 0);
  std::vector<double> dist(nv, std::numeric_limits<double>::infinity());
  std::vector<int> pred(nv, -1);
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> heap;
  auto seed = [&](int v) {
    dist[v] = 0;
    pred[v] = -1;
    heap.emplace(0.0, v);
  };
  joined[0] = 1;
  for (int v : loops[0]) seed(v);
  std::vector<std::vector<int>> paths;
  size_t remaining = loops.size() - 1;
  while (!heap.empty() && remaining > 0) {
    const auto [d, v] = heap.top();
    heap.pop();
    if (d > dist[v]) continue;
    const int l = loop_of[v];
    if (l >= 0 && !joined[l]) {
      std::vector<int> path{v};
      for (int u = v; pred[u] >= 0;) path.push_back(u = pred[u]);
      std::reverse(path.begin(), path.end());
      joined[l] = 1;
      --remaining;
      for (int w : path) seed(w);
      for (int w : loops[l]) seed(w);
      paths.push_back(std::move(path));
      continue;
    }
    for (int k = steps.offset[v]; k < steps.offset[v + 1]; ++k) {
      const int w = steps.to[k];
      const double nd = d + steps.length[k];
      if (nd < dist[w]) {
        dist[w] = nd;
        pred[w] = v;
        heap.emplace(nd, w);
      }
    }
  }
  if (remaining > 0)
    throw TopologyError("a chart's " + std::to_string(remaining) + " of " + std::to_string(loops.size()) +
                        " boundary loops cannot be reached from its longest loop");
  return paths;
}

// Cuts the chart mesh open along a set of its edges at once (which may branch): corners of a
// vertex stay together across uncut edges; every further group of corners gets a copy. t is the
// chart's topology, updated around the cut vertices only: the rest of the chart keeps its
// half-edges (a derived topology of the whole chart took 13-14 ms on 684k faces; the result is
// the same, derived_topology's rules applied where a corner changed).
Topology cut_open_edges(Chart& chart, Topology t, const std::unordered_set<long long>& cut_edges) {
  const int nv = chart.mesh.num_vertices();
  // Only a vertex on a cut edge can fall apart (the chart is a manifold already): the corners
  // of the others stay as they are. Around each such vertex its corners on either side of an
  // uncut edge are one fan; a corner k = 3f + c is the tail of half-edge k, and the union-find
  // runs over the corners around the cut, by their place in increasing order.
  const EdgeLookup cut(cut_edges, nv);
  std::vector<int> corners;                // of the vertices on a cut
  std::vector<std::pair<int, int>> glued;  // two such corners across an uncut edge
  for (int u : cut.ends())
    for_each_outgoing(t, u, [&](int h) {
      corners.push_back(h);
      const int o = t.twin[h];
      // o runs v -> u: u's corner in o's face is the one after o.
      if (o >= 0 && !cut.contains(u, he_head(t, h))) glued.emplace_back(h, he_next(o));
    });
  std::sort(corners.begin(), corners.end());
  auto place = [&](int k) {
    return static_cast<int>(std::lower_bound(corners.begin(), corners.end(), k) - corners.begin());
  };
  UnionFind fans(static_cast<int>(corners.size()));
  for (const auto& [a, b] : glued) fans.unite(place(a), place(b));
  // New vertices in the order of their corners, as a pass over the faces meets them.
  std::vector<int> first_class(nv, -1);
  std::unordered_map<int, int> copy_of_class;
  std::vector<int> copies;  // source vertex of each new vertex
  std::vector<int> moved;   // corners given to a copy
  for (size_t i = 0; i < corners.size(); ++i) {
    const int k = corners[i], f = k / 3, c = k % 3, v = chart.mesh.triangles(f, c);
    const int cls = fans.find(static_cast<int>(i));
    if (first_class[v] < 0) first_class[v] = cls;
    if (cls == first_class[v]) continue;
    auto [it, added] = copy_of_class.emplace(cls, nv + static_cast<int>(copies.size()));
    if (added) copies.push_back(v);
    chart.mesh.triangles(f, c) = it->second;
    moved.push_back(k);
  }
  chart.mesh.positions.conservativeResize(nv + static_cast<Eigen::Index>(copies.size()), 3);
  for (size_t i = 0; i < copies.size(); ++i) {
    const int v = copies[i], copy = nv + static_cast<int>(i);
    chart.mesh.positions.row(copy) = chart.mesh.positions.row(v);
    chart.vertex_source.push_back(chart.vertex_source[v]);
    chart.cut_copies.emplace_back(v, copy);
  }
  // A half-edge keeps its twin where the two still join the same two vertices. Only a pair with
  // a moved corner at either end can come apart: the moved half-edges, those ending at a moved
  // corner (the previous in its face), and their twins. All are judged on the old twins first.
  for (int k : moved) t.tail[k] = chart.mesh.triangles(k / 3, k % 3);
  std::vector<std::pair<int, int>> twins;
  for (int k : moved)
    for (int h : {k, he_prev(k)})
      for (int e : {h, t.twin[h]}) {
        if (e < 0) continue;
        const int o = t.twin[e];
        const bool joined = o >= 0 && t.tail[o] == t.tail[he_next(e)] && t.tail[he_next(o)] == t.tail[e];
        twins.emplace_back(e, joined ? o : -1);
      }
  for (const auto& [h, o] : twins) t.twin[h] = o;
  // Each vertex's half-edge by build_topology's choice (the last that starts a border, else the
  // first), for the vertices around the cut: their half-edges are the corners, in order.
  t.num_vertices = chart.mesh.num_vertices();
  t.vertex_halfedge.resize(t.num_vertices, -1);
  for (int k : corners) t.vertex_halfedge[t.tail[k]] = -1;
  for (int k : corners) {
    int& chosen = t.vertex_halfedge[t.tail[k]];
    if (chosen < 0 || t.twin[he_prev(k)] < 0) chosen = k;
  }
  return t;
}

// Cuts a cylinder or body open until one boundary loop remains (Sections 3.1.1 and 3.1.2):
// map with the longest loop on the unit circle and the others free, cut along the pre-image
// of the shortest segment from the outer loop to the nearest inner one, repeat. That is one
// map per loop: a body with more than kMappedCutLoops loops (noise under a field whose
// extrema it follows: hundreds of tiny cones around one body) is instead joined by one tree
// of shortest 3D paths, cut at once.
constexpr size_t kMappedCutLoops = 16;

Topology cut_to_disk(Chart& chart, Topology t, const ChartOptions& options, bool tree_for_components) {
  for (;;) {
    const std::vector<std::vector<int>> loops = loops_by_length(chart.mesh, t);
    if (loops.size() <= 1) return t;
    if (loops.size() > kMappedCutLoops || (tree_for_components && loops.size() > 1)) {
      std::vector<std::vector<int>> paths;
      try {
        paths = loop_tree_paths(chart.mesh, t, loops, false);
      } catch (const TopologyError&) {
        paths = loop_tree_paths(chart.mesh, t, loops, true);
        chart.notes.push_back("a cut had to cross a polygon diagonal");
      }
      std::unordered_set<long long> edges;
      for (const std::vector<int>& path : paths) {
        std::vector<int> cut;
        for (size_t i = 0; i < path.size(); ++i) {
          if (i > 0) edges.insert(edge_key(path[i - 1], path[i]));
          cut.push_back(chart.vertex_source[path[i]]);
        }
        chart.cuts.push_back(std::move(cut));
      }
      t = cut_open_edges(chart, std::move(t), edges);
      chart.notes.push_back(std::to_string(loops.size()) + " boundary loops joined by a tree of shortest paths (" +
                            (loops.size() > kMappedCutLoops ? "one map per cut from " + std::to_string(kMappedCutLoops) + " loops down"
                                                            : std::string("as for every one-chart component")) +
                            ")");
      continue;
    }
    const UVs uv = has_coarse_chart(chart.mesh, options) ? coarse_cut_map(chart.mesh, loops, options) : cut_map(chart.mesh, t, loops[0], options);
    const std::vector<char> on_boundary = on_loops(chart.mesh.num_vertices(), loops);
    // The nearest inner loop first. A loop that other loops wall off from the inside (its
    // neighbours all on them) is reached once one of those is cut: the next nearest is tried
    // (on CGAL's cheese along z a split left such a body).
    std::vector<int> path;
    std::optional<TopologyError> unreachable;
    for (const CutSegment& segment : cut_segments(uv, loops)) {
      try {
        path = cut_path(chart.mesh, t, uv, loops[0], loops[segment.loop], segment.ends.first, segment.ends.second,
                        on_boundary, chart.notes);
        break;
      } catch (const TopologyError& e) {
        if (!unreachable) unreachable = e;
      }
    }
    if (path.empty()) throw *unreachable;
    std::vector<int> cut;
    for (int v : path) cut.push_back(chart.vertex_source[v]);
    chart.cuts.push_back(std::move(cut));
    t = cut_open_edges(chart, std::move(t), path_edges({path}));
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
    int id;                    // the new vertex of seg.mesh
    double t;                  // from the edge's lower chart vertex
    Eigen::Vector3d position;  // of the new vertex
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
    const double t_lo = lo == u ? t : 1 - t;
    crossing.emplace(edge_key(lo, hi), Crossing{id, t_lo, (1 - t_lo) * point(chart.mesh, lo) + t_lo * point(chart.mesh, hi)});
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
      const Crossing &cxy = *cut_at(x, y), &czx = *cut_at(z, x);
      const int pxy = kNew + cxy.id, pzx = kNew + czx.id;
      split.triangles.push_back({x, pxy, pzx});
      if ((cxy.position - point(chart.mesh, z)).squaredNorm() <= (point(chart.mesh, y) - czx.position).squaredNorm()) {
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
  if (!came_from.count(qs) || ps == qs) return {};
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
    seg.mesh.positions.row(cr.id) = cr.position.transpose();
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
  seg.topology = build_topology(seg.mesh);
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
  size_t previous_loops = std::numeric_limits<size_t>::max();
  for (;;) {
    Chart chart;
    const Topology t = extract_faces(seg, seg.topology, seg.primitives[prim].faces, path_edges(cuts), chart);
    const std::vector<std::vector<int>> loops = loops_by_length(chart.mesh, t);
    if (loops.size() <= 1) break;
    if (loops.size() >= previous_loops) {
      // The last cut did not join two loops: undo nothing, but go on along edges.
      cuts.pop_back();
      notes.push_back("exact cut: a cut of primitive " + std::to_string(prim) +
                      " did not join two loops; cut along edges instead");
      break;
    }
    previous_loops = loops.size();
    const UVs uv = cut_map(chart.mesh, t, loops[0], options);
    const std::pair<int, int> best = cut_segments(uv, loops).front().ends;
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

// Cut edges from the tip of every cone of a component (its extremum of f) to the nearest
// vertex already cut or on the mesh boundary, along shortest edge paths; on a component with
// neither, a tree joining the tips. A single chart then opens its protrusions like the fingers
// of a glove instead of squeezing them through its boundary. Polygon diagonals are avoided.
// Returns the number of tips joined.
int cone_tip(const Segmentation& seg, const Primitive& prim) {
  if (prim.loops.empty()) return -1;
  const BoundaryLoop& loop = seg.loops[prim.loops.front()];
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
      if (d > farthest && !on_loop.count(v)) {  // the hash lookup only for a new farthest
        farthest = d;
        tip = v;
      }
    }
  return tip;
}

namespace {

// Marks the vertices of edges of `in_faces` that are on their boundary or on a cut; false if
// there are none.
bool mark_boundary(const Topology& topology, const std::vector<int>& faces, const std::vector<char>& in_faces,
                   const std::unordered_set<long long>& cut_edges, std::vector<char>& reached) {
  bool any = false;
  const EdgeLookup cut(cut_edges, static_cast<int>(reached.size()));
  for (int f : faces)
    for (int c = 0; c < 3; ++c) {
      const int h = 3 * f + c, u = topology.tail[h], w = he_head(topology, h);
      const int o = topology.twin[h];
      if (o < 0 || !in_faces[he_face(o)] || cut.contains(u, w)) reached[u] = reached[w] = any = 1;
    }
  return any;
}

// Euclidean distance from a point to the nearest of a set of points: a k-d tree (median splits
// on the widest axis), searched nearest box first and pruned by box distance.
class NearestPoint {
 public:
  explicit NearestPoint(std::vector<Eigen::Vector3d> points) : points_(std::move(points)) {
    if (!points_.empty()) build(0, static_cast<int>(points_.size()), 0);
  }
  double distance(const Eigen::Vector3d& p) const {
    double best = std::numeric_limits<double>::infinity();
    if (nodes_.empty()) return best;
    int stack[2 * kMaxDepth + 2];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& node = nodes_[stack[--top]];
      if (node.box.squaredExteriorDistance(p) >= best) continue;
      if (node.left < 0) {
        for (int i = node.begin; i < node.end; ++i) best = std::min(best, (points_[i] - p).squaredNorm());
        continue;
      }
      const double to_left = nodes_[node.left].box.squaredExteriorDistance(p);
      const double to_right = nodes_[node.right].box.squaredExteriorDistance(p);
      const bool left_first = to_left <= to_right;  // pushed last, popped first
      stack[top++] = left_first ? node.right : node.left;
      stack[top++] = left_first ? node.left : node.right;
    }
    return std::sqrt(best);
  }

 private:
  static constexpr int kLeaf = 8;
  static constexpr int kMaxDepth = 48;  // median splits: depth log2(n / kLeaf), far below
  struct Node {
    Eigen::AlignedBox3d box;
    int begin, end, left = -1, right = -1;
  };
  int build(int begin, int end, int depth) {
    const int id = static_cast<int>(nodes_.size());
    nodes_.push_back({Eigen::AlignedBox3d(), begin, end});
    for (int i = begin; i < end; ++i) nodes_[id].box.extend(points_[i]);
    if (end - begin <= kLeaf || depth >= kMaxDepth) return id;
    int axis = 0;
    nodes_[id].box.sizes().maxCoeff(&axis);
    const int mid = begin + (end - begin) / 2;
    std::nth_element(points_.begin() + begin, points_.begin() + mid, points_.begin() + end,
                     [axis](const Eigen::Vector3d& x, const Eigen::Vector3d& y) { return x[axis] < y[axis]; });
    const int left = build(begin, mid, depth + 1);
    const int right = build(mid, end, depth + 1);
    nodes_[id].left = left;
    nodes_[id].right = right;
    return id;
  }
  std::vector<Eigen::Vector3d> points_;
  std::vector<Node> nodes_;
};

// The reached vertices among those of `faces`, in increasing order (a pass over the chart, not
// the mesh: a small primitive's search costs what it explores).
std::vector<int> reached_vertices(const Segmentation& seg, const std::vector<int>& faces, const std::vector<char>& reached) {
  std::vector<int> vertices;
  for (int f : faces)
    for (int c = 0; c < 3; ++c)
      if (reached[seg.mesh.triangles(f, c)]) vertices.push_back(seg.mesh.triangles(f, c));
  std::sort(vertices.begin(), vertices.end());
  vertices.erase(std::unique(vertices.begin(), vertices.end()), vertices.end());
  return vertices;
}

// The nearest of the vertices in `vertices` and in `more`.
NearestPoint nearest_of(const Segmentation& seg, const std::vector<int>& vertices, const std::vector<int>& more = {}) {
  std::vector<Eigen::Vector3d> points;
  points.reserve(vertices.size() + more.size());
  for (const std::vector<int>* list : {&vertices, &more})
    for (int v : *list) points.push_back(point(seg.mesh, v));
  return NearestPoint(std::move(points));
}

// Distances, predecessors and heuristic values of an A* search over seg.mesh, dense or hashed
// as dense_search says (dense ones are reset only where a search went, so that many short
// searches cost what they explore; a vertex's three side by side, one cache line).
class PathSearch {
 public:
  PathSearch(int num_vertices, bool dense) : dense_(dense) {
    if (dense) dense_entries_.assign(num_vertices, Entry());
  }
  double dist(int v) const {
    if (dense_) return dense_entries_[v].dist;
    const auto it = sparse_.find(v);
    return it == sparse_.end() ? std::numeric_limits<double>::infinity() : it->second.dist;
  }
  int from(int v) const { return dense_ ? dense_entries_[v].from : sparse_.at(v).from; }
  // The heuristic at v, computed by `compute` the first time v is asked about.
  template <typename Compute>
  double bound(int v, Compute&& compute) {
    double& b = entry(v).bound;
    if (b < 0) b = compute();
    return b;
  }
  void set(int v, double d, int from) {
    Entry& e = entry(v);
    if (dense_ && e.dist == std::numeric_limits<double>::infinity() && e.bound < 0) touched_.push_back(v);
    e.dist = d;
    e.from = from;
  }
  void reset() {
    sparse_.clear();
    for (int v : touched_) dense_entries_[v] = Entry();
    touched_.clear();
  }

 private:
  struct Entry {
    double dist = std::numeric_limits<double>::infinity();
    double bound = -1;
    int from = -1;
  };
  Entry& entry(int v) { return dense_ ? dense_entries_[v] : sparse_[v]; }
  bool dense_;
  std::vector<Entry> dense_entries_;
  std::vector<int> touched_;
  std::unordered_map<int, Entry> sparse_;
};

// A shortest edge path from a tip to a reached vertex, as found (not yet cut).
struct TipPath {
  std::vector<int> path;  // from the reached end to the tip; empty if none can be reached
  double length = std::numeric_limits<double>::infinity();
};

// Shortest edge path (3D length) from tip to a reached vertex, over edges of in_faces that are
// not polygon diagonals. An A* search: the straight distance to the nearest reached vertex
// (toward) never overestimates what is left and drops by at most an edge's length along an
// edge, so the first reached vertex popped is a nearest one, as with Dijkstra's search, after
// exploring far less (on the 590k-face torus a tip's search popped 192k vertices in Dijkstra's
// order).
TipPath path_from_tip(const Segmentation& seg, const Topology& topology, const std::vector<char>& in_faces, int tip,
                      const std::vector<char>& reached, const NearestPoint& toward, PathSearch& search) {
  search.reset();
  search.set(tip, 0.0, -1);
  struct Item {
    double key, dist;
    int v;
    bool operator>(const Item& o) const { return key > o.key || (key == o.key && v > o.v); }
  };
  auto key_of = [&](int v, double d) { return d + search.bound(v, [&]() { return toward.distance(point(seg.mesh, v)); }); };
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
  heap.push({key_of(tip, 0.0), 0.0, tip});
  int end = -1;
  while (!heap.empty()) {
    const Item item = heap.top();
    const int u = item.v;
    const double d = item.dist;
    heap.pop();
    if (d > search.dist(u)) continue;
    if (reached[u]) {
      end = u;
      break;
    }
    for_each_outgoing(topology, u, [&](int h) {
      if (!in_faces[he_face(h)] || is_polygon_diagonal(seg.mesh, topology, h)) return;
      const int w = he_head(topology, h);
      const double nd = d + (point(seg.mesh, w) - point(seg.mesh, u)).norm();
      if (nd < search.dist(w)) {
        search.set(w, nd, u);
        heap.push({key_of(w, nd), nd, w});
      }
    });
  }
  TipPath out;
  if (end < 0) return out;
  out.length = search.dist(end);
  for (int v = end; v != tip; v = search.from(v)) out.path.push_back(v);
  out.path.push_back(tip);
  return out;
}

// Cuts a tip's path: its edges go into cut_edges, its vertices become reached (and those not
// reached before join newly_reached).
void cut_tip_path(const std::vector<int>& path, std::vector<char>& reached, std::unordered_set<long long>& cut_edges,
                  std::vector<int>* newly_reached = nullptr) {
  for (size_t i = 0; i < path.size(); ++i) {
    if (i > 0) cut_edges.insert(edge_key(path[i - 1], path[i]));
    if (!reached[path[i]] && newly_reached) newly_reached->push_back(path[i]);
    reached[path[i]] = 1;
  }
}

}  // namespace

int add_tip_cuts(const Segmentation& seg, const Topology& topology, const std::vector<int>& faces,
                 const std::vector<int>& prims, std::unordered_set<long long>& cut_edges) {
  std::vector<int> tips;
  for (int p : prims) {
    const Primitive& prim = seg.primitives[p];
    if (prim.type != PrimitiveType::Cone || prim.loops.empty()) continue;
    // A cone bounded by the mesh boundary is already open there (a flat disk needs no cut).
    if (seg.loops[prim.loops.front()].primitive_b < 0) continue;
    const int tip = cone_tip(seg, prim);
    if (tip >= 0) tips.push_back(tip);
  }
  if (tips.empty()) return 0;
  std::vector<char> in_faces(seg.mesh.num_faces(), 0);
  for (int f : faces) in_faces[f] = 1;
  std::vector<char> reached(seg.mesh.num_vertices(), 0);  // on a cut, the boundary or a tip path
  size_t first = 0;
  if (!mark_boundary(topology, faces, in_faces, cut_edges, reached)) reached[tips[first++]] = 1;  // closed genus-0: grow the tree from one tip
  const bool dense = dense_search(seg, faces);
  // Each tip joins the nearest vertex reached so far, earlier tips' paths included. The
  // searches run on both cores against what was reached before any tip; a tip's path stands
  // unless a vertex an earlier tip's path reached since lies within the path's length of the
  // tip as the crow flies (the path might then end there; a relative 1e-9 more covers the
  // rounding of the two lengths), and is searched again where one does. So the paths are as
  // long as those of searching one tip after the other (among equally short paths A* may pick
  // another than Dijkstra's search would).
  const std::vector<char> reached_before = reached;
  const std::vector<int> reached_first = reached_vertices(seg, faces, reached);
  std::vector<TipPath> found(tips.size());
  if (tips.size() - first >= 2) {
    const NearestPoint toward = nearest_of(seg, reached_first);
    std::atomic<size_t> next{first};
    auto work = [&]() {
      PathSearch search(seg.mesh.num_vertices(), dense);
      for (size_t i; (i = next++) < tips.size();)
        if (!reached_before[tips[i]]) found[i] = path_from_tip(seg, topology, in_faces, tips[i], reached_before, toward, search);
    };
    run_both(work, work);
  }
  int joined = 0;
  std::vector<int> newly_reached;
  PathSearch search(seg.mesh.num_vertices(), dense);
  for (size_t i = first; i < tips.size(); ++i) {
    if (reached[tips[i]]) continue;
    bool stands = tips.size() - first >= 2;
    const Eigen::Vector3d at = point(seg.mesh, tips[i]);
    for (size_t k = 0; stands && k < newly_reached.size(); ++k)
      stands = (point(seg.mesh, newly_reached[k]) - at).norm() > found[i].length * (1 + 1e-9);
    const std::vector<int> path =
        stands ? std::move(found[i].path)
               : path_from_tip(seg, topology, in_faces, tips[i], reached, nearest_of(seg, reached_first, newly_reached),
                               search)
                     .path;
    if (path.empty()) continue;
    cut_tip_path(path, reached, cut_edges, &newly_reached);
    ++joined;
  }
  return joined;
}

std::vector<int> slit_cut(const Segmentation& seg, const Topology& topology, const std::vector<int>& faces, int target,
                          std::unordered_set<long long>& cut_edges) {
  std::vector<char> in_faces(seg.mesh.num_faces(), 0);
  for (int f : faces) in_faces[f] = 1;
  std::vector<char> reached(seg.mesh.num_vertices(), 0);
  mark_boundary(topology, faces, in_faces, cut_edges, reached);
  if (target < 0 || reached[target]) return {};
  PathSearch search(seg.mesh.num_vertices(), dense_search(seg, faces));
  const std::vector<int> path =
      path_from_tip(seg, topology, in_faces, target, reached, nearest_of(seg, reached_vertices(seg, faces, reached)), search)
          .path;
  cut_tip_path(path, reached, cut_edges);
  return path;
}

namespace {

// A tree-cotree decomposition of a chart with every boundary loop collapsed to one node, which
// makes it a closed surface of the same genus. A cycle through a loop's node is, on the chart,
// a path from that loop to itself; cut open it leaves the chart in one piece whenever the cycle
// is non-separating on the closed surface, wherever it meets the boundary. (Capping every loop
// with a face instead does not: a cycle through one boundary vertex can have its two sides
// joined only across the cap, and CGAL's cheese.off fell apart into 43 pieces so.)
struct TreeCotree {
  std::vector<std::vector<int>> loops;  // the chart's boundary loops; loop l is node num_vertices + l
  std::vector<int> node_of;    // chart vertex -> node: itself inside, num_vertices + loop on a loop
  std::vector<int> parent_he;  // per node: the half-edge from its parent into it; -1 at the root
  std::vector<double> dist;    // per node, along the primal tree
  std::vector<std::pair<double, int>> leftover;  // (cost, half-edge) of edges in neither tree
};

// The primal tree is a shortest-path tree in which edges at the boundary are dear, so that
// cycles keep inside where the handle allows, and polygon diagonals dearer still; the dual
// tree, over faces, crosses edges at the boundary first (so that the edges left over are inner
// ones where they can be), and a face brings the rest of its polygon into it across the
// diagonals, so that no diagonal is left over to close a cycle (which would split a polygon
// between two uvs).
TreeCotree tree_cotree(const TriMesh& m, const Topology& t) {
  const int nv = m.num_vertices(), nf = m.num_faces();
  TreeCotree out;
  out.loops = mesh_boundary_loops(t);
  const std::vector<std::vector<int>>& loops = out.loops;
  const int nodes = nv + static_cast<int>(loops.size());
  out.node_of.resize(static_cast<size_t>(nv));
  for (int v = 0; v < nv; ++v) out.node_of[v] = v;
  for (size_t l = 0; l < loops.size(); ++l)
    for (int v : loops[l]) out.node_of[v] = nv + static_cast<int>(l);
  auto on_boundary = [&](int v) { return out.node_of[v] >= nv; };
  out.parent_he.assign(static_cast<size_t>(nodes), -1);
  out.dist.assign(static_cast<size_t>(nodes), std::numeric_limits<double>::infinity());
  int root = -1;
  for (int v = 0; v < nv && root < 0; ++v)
    if (!on_boundary(v) && t.vertex_halfedge[v] >= 0) root = v;
  if (root < 0 && !loops.empty()) root = nv;
  if (root < 0) return out;
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
  out.dist[root] = 0;
  heap.push({0.0, root});
  while (!heap.empty()) {
    const auto [d, x] = heap.top();
    heap.pop();
    if (d > out.dist[x]) continue;
    auto relax_from = [&](int u) {
      for_each_outgoing(t, u, [&](int h) {
        const int y = out.node_of[he_head(t, h)];
        if (y == x) return;  // along the loop, or a chord of it
        const double nd = d + 1 + 1000.0 * ((x >= nv) + (y >= nv)) + 1e6 * is_polygon_diagonal(m, t, h);
        if (nd < out.dist[y]) {
          out.dist[y] = nd;
          out.parent_he[y] = h;
          heap.push({nd, y});
        }
      });
    };
    if (x < nv) relax_from(x);
    else
      for (int u : loops[static_cast<size_t>(x - nv)]) relax_from(u);
  }
  std::unordered_set<long long> tree;
  for (int h : out.parent_he)
    if (h >= 0) tree.insert(edge_key(t.tail[h], he_head(t, h)));
  std::vector<char> seen(static_cast<size_t>(nf), 0);
  std::unordered_set<long long> crossed;
  std::deque<std::pair<int, long long>> frontier;  // (face, edge key crossed to reach it)
  std::vector<int> polygon;
  auto reach = [&](int face, long long key) {
    if (seen[face]) return false;
    seen[face] = 1;
    if (key >= 0) crossed.insert(key);
    polygon.assign(1, face);
    for (size_t i = 0; i < polygon.size(); ++i)
      for (int k = 0; k < 3; ++k) {
        const int h = 3 * polygon[i] + k;
        const long long diagonal = edge_key(t.tail[h], he_head(t, h));
        if (!is_polygon_diagonal(m, t, h) || tree.count(diagonal) || seen[he_face(t.twin[h])]) continue;
        seen[he_face(t.twin[h])] = 1;
        crossed.insert(diagonal);
        polygon.push_back(he_face(t.twin[h]));
      }
    return true;
  };
  auto expand = [&] {
    for (const int face : polygon)
      for (int k = 0; k < 3; ++k) {
        const int h = 3 * face + k;
        if (t.twin[h] < 0) continue;
        const int u = t.tail[h], w = he_head(t, h);
        const long long key = edge_key(u, w);
        if (tree.count(key) || seen[he_face(t.twin[h])]) continue;
        if (on_boundary(u) || on_boundary(w)) frontier.push_front({he_face(t.twin[h]), key});
        else frontier.push_back({he_face(t.twin[h]), key});
      }
  };
  if (nf > 0) {
    reach(0, -1);
    expand();
  }
  while (!frontier.empty()) {
    const auto [face, key] = frontier.front();
    frontier.pop_front();
    if (reach(face, key)) expand();
  }
  for (int h = 0; h < 3 * nf; ++h) {
    if (t.twin[h] < h) continue;  // each interior edge once; boundary edges are collapsed
    const int x = out.node_of[t.tail[h]], y = out.node_of[he_head(t, h)];
    const long long key = edge_key(t.tail[h], he_head(t, h));
    if (tree.count(key) || crossed.count(key) || !std::isfinite(out.dist[x]) || !std::isfinite(out.dist[y])) continue;
    out.leftover.emplace_back(out.dist[x] + out.dist[y], h);
  }
  std::sort(out.leftover.begin(), out.leftover.end());
  return out;
}

// The chart vertices of the cycle that left-over half-edge h closes through the primal tree, in
// order (the last joins the first): from tail(h) up to the common ancestor, down to head(h).
// Where it passes a loop's node, the walk along the loop between the edges it came and went by
// is part of it (cutting those boundary edges changes nothing; the cut stays one closed path).
std::vector<int> cycle_through(const TriMesh& m, const Topology& t, const TreeCotree& tc, int h) {
  const int nv = m.num_vertices();
  std::vector<std::pair<int, int>> steps;  // directed edges (a, b) of the cycle, in order
  std::vector<int> up{tc.node_of[t.tail[h]]}, down{tc.node_of[he_head(t, h)]};
  std::unordered_map<int, size_t> at;
  for (int x = up.back(); tc.parent_he[x] >= 0;) up.push_back(x = tc.node_of[t.tail[tc.parent_he[x]]]);
  for (size_t i = 0; i < up.size(); ++i) at[up[i]] = i;
  while (!at.count(down.back())) down.push_back(tc.node_of[t.tail[tc.parent_he[down.back()]]]);
  const size_t lca = at.at(down.back());
  for (size_t i = 0; i < lca; ++i) steps.emplace_back(he_head(t, tc.parent_he[up[i]]), t.tail[tc.parent_he[up[i]]]);
  for (size_t i = down.size() - 1; i-- > 0;) steps.emplace_back(t.tail[tc.parent_he[down[i]]], he_head(t, tc.parent_he[down[i]]));
  steps.emplace_back(he_head(t, h), t.tail[h]);
  // Along a loop from a to b, the shorter way round.
  auto walk = [&](int a, int b, std::vector<int>& out) {
    const std::vector<int>& loop = tc.loops[static_cast<size_t>(tc.node_of[a] - nv)];
    const long n = static_cast<long>(loop.size());
    const long ia = std::find(loop.begin(), loop.end(), a) - loop.begin();
    const long ib = std::find(loop.begin(), loop.end(), b) - loop.begin();
    const long forward = ((ib - ia) % n + n) % n;
    const long dir = forward <= n - forward ? 1 : -1;
    for (long i = ia; i != ib;) {
      i = ((i + dir) % n + n) % n;
      out.push_back(loop[static_cast<size_t>(i)]);
    }
  };
  std::vector<int> cycle{t.tail[h]};
  for (const auto& [a, b] : steps) {
    if (cycle.back() != a) walk(cycle.back(), a, cycle);
    cycle.push_back(b);
  }
  cycle.pop_back();  // back at tail(h)
  return cycle;
}

}  // namespace

std::vector<int> handle_cycle(const TriMesh& m, const Topology& t, int attempt) {
  const TreeCotree tc = tree_cotree(m, t);
  if (attempt < 0 || attempt >= static_cast<int>(tc.leftover.size())) return {};
  return cycle_through(m, t, tc, tc.leftover[static_cast<size_t>(attempt)].second);
}

}  // namespace paragraph::param::detail
