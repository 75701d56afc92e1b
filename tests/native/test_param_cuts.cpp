// Cutting charts open (param/chart_detail.h).
// - Tip cuts (add_tip_cuts): the A* searches from the cone tips run on both cores against what
//   was reached before any tip, and one is run again where an earlier tip's path may have
//   changed it. The result must be exactly that of searching one tip after the other, each
//   joining the nearest vertex reached so far, which this file computes the plain way (Dijkstra,
//   no heuristic): a heuristic that overestimated could give longer paths.
// - Two loops are joined by a path searched from both ends at once on both cores: it must be a
//   shortest path between them, and the same one on every run, whatever the timing. More loops
//   are joined by a tree grown from the longest: each path a shortest one from the tree so far
//   to the nearest loop not yet joined.
// - The topologies that extracting faces and cutting along edges derive from the mesh's own
//   must be those build_topology finds by matching half-edges.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <map>
#include <limits>
#include <queue>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <unordered_set>
#include <vector>

#include "param/chart_detail.h"
#include "holed_plate.h"
#include "mesh_from_lists.h"
#include "paragraph/errors.h"
#include "paragraph/mesh/io.h"
#include "paragraph/mesh/shapes.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/segment/segmentation.h"

using namespace paragraph;
using namespace paragraph::param;
using namespace paragraph::param::detail;

namespace {

struct Reference {
  std::set<long long> cut_edges;
  int joined = 0;
  int joined_earlier_path = 0;  // tips whose path ends on an earlier tip's path
};

// One tip after the other: a Dijkstra search (the same heap order and arithmetic) from the tip
// to the first vertex popped that is on the boundary, on a cut or on an earlier tip's path.
Reference sequential_tip_cuts(const Segmentation& seg, const std::vector<int>& faces, int component,
                              const std::unordered_set<long long>& cut_before) {
  const Topology& t = seg.topology;
  const int nv = seg.mesh.num_vertices();
  std::vector<char> in_faces(seg.mesh.num_faces(), 0);
  for (int f : faces) in_faces[f] = 1;
  std::vector<int> tips;
  for (const Primitive& prim : seg.primitives)
    if (prim.component == component && prim.type == PrimitiveType::Cone && !prim.loops.empty() &&
        seg.loops[prim.loops.front()].primitive_b >= 0) {
      const int tip = detail::cone_tip(seg, prim);
      if (tip >= 0) tips.push_back(tip);
    }
  Reference out;
  out.cut_edges.insert(cut_before.begin(), cut_before.end());
  if (tips.empty()) return out;
  std::vector<char> reached(nv, 0), on_tip_path(nv, 0);
  bool any = false;
  for (int f : faces)
    for (int c = 0; c < 3; ++c) {
      const int h = 3 * f + c, u = t.tail[h], w = he_head(t, h), o = t.twin[h];
      if (o < 0 || !in_faces[he_face(o)] || cut_before.count(edge_key(u, w))) reached[u] = reached[w] = any = true;
    }
  size_t first = 0;
  if (!any) reached[tips[first++]] = on_tip_path[tips[0]] = 1;
  for (size_t i = first; i < tips.size(); ++i) {
    const int tip = tips[i];
    if (reached[tip]) continue;
    std::vector<double> dist(nv, std::numeric_limits<double>::infinity());
    std::vector<int> from(nv, -1);
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
    dist[tip] = 0;
    heap.push({0.0, tip});
    int end = -1;
    while (!heap.empty()) {
      const auto [d, u] = heap.top();
      heap.pop();
      if (d > dist[u]) continue;
      if (reached[u]) {
        end = u;
        break;
      }
      for_each_outgoing(t, u, [&](int h) {
        if (!in_faces[he_face(h)] || detail::is_polygon_diagonal(seg.mesh, t, h)) return;
        const int w = he_head(t, h);
        const double nd = d + (point(seg.mesh, w) - point(seg.mesh, u)).norm();
        if (nd < dist[w]) {
          dist[w] = nd;
          from[w] = u;
          heap.push({nd, w});
        }
      });
    }
    if (end < 0) continue;
    if (on_tip_path[end]) ++out.joined_earlier_path;
    for (int v = end; v != tip; v = from[v]) {
      out.cut_edges.insert(edge_key(v, from[v]));
      reached[v] = on_tip_path[v] = 1;
    }
    reached[tip] = on_tip_path[tip] = 1;
    ++out.joined;
  }
  return out;
}

struct Case {
  std::string file;
  int levels;
};

}  // namespace

TEST(TipCuts, BothCoresGiveTheSequentialPaths) {
  int cases = 0, parallel_cases = 0, joined_earlier = 0;
  for (const Case& c : {Case{"horse_quad.obj", 16}, Case{"decimated-knight.off", 16}, Case{"camelhead.off", 16},
                        Case{"fertility.off", 16}, Case{"fertility.off", 32}, Case{"kitten.nf20k.off", 16},
                        Case{"bob_tri.obj", 24}}) {
    SegmentOptions options;
    options.levels = c.levels;
    const Segmentation seg = segment_mesh(read_mesh(std::string(PARAGRAPH_TEST_DATA) + "/" + c.file), options);
    for (int component = 0; component < static_cast<int>(seg.components.size()); ++component) {
      std::vector<int> faces, prims;
      for (int f = 0; f < seg.mesh.num_faces(); ++f)
        if (seg.primitives[seg.primitive_of_face[f]].component == component) faces.push_back(f);
      for (const Primitive& p : seg.primitives)
        if (p.component == component) prims.push_back(p.id);
      // With no cut yet, and with one contour of the component cut open (as a handle's is).
      std::vector<std::unordered_set<long long>> starts(1);
      for (const BoundaryLoop& loop : seg.loops)
        if (loop.primitive_b >= 0 && seg.primitives[loop.primitive_a].component == component) {
          std::unordered_set<long long> contour;
          for (size_t i = 0; i < loop.vertices.size(); ++i)
            contour.insert(edge_key(loop.vertices[i], loop.vertices[(i + 1) % loop.vertices.size()]));
          starts.push_back(std::move(contour));
          break;
        }
      for (const auto& start : starts) {
        const Reference expected = sequential_tip_cuts(seg, faces, component, start);
        std::unordered_set<long long> cut = start;
        const int joined = detail::add_tip_cuts(seg, seg.topology, faces, prims, cut);
        const std::string what = c.file + " at " + std::to_string(c.levels) + " levels, component " +
                                 std::to_string(component) + (start.empty() ? "" : ", a contour cut");
        EXPECT_EQ(joined, expected.joined) << what;
        EXPECT_EQ(std::set<long long>(cut.begin(), cut.end()), expected.cut_edges) << what;
        ++cases;
        parallel_cases += expected.joined >= 2;
        joined_earlier += expected.joined_earlier_path;
      }
    }
  }
  // The cases must exercise both the searches that stand and those run again.
  EXPECT_GE(cases, 14);
  EXPECT_GE(parallel_cases, 6);
  EXPECT_GE(joined_earlier, 3);
}

namespace {

// Whether they are the same: a chart whose derived topology is wrong is not walked further.
bool expect_same_topology(const Topology& derived, const TriMesh& mesh, const std::string& what) {
  const Topology built = build_topology(mesh);
  EXPECT_EQ(derived.num_vertices, built.num_vertices) << what;
  EXPECT_EQ(derived.num_faces, built.num_faces) << what;
  EXPECT_EQ(derived.tail, built.tail) << what;
  EXPECT_EQ(derived.twin, built.twin) << what;
  EXPECT_EQ(derived.vertex_halfedge, built.vertex_halfedge) << what;
  return derived.num_vertices == built.num_vertices && derived.num_faces == built.num_faces &&
         derived.tail == built.tail && derived.twin == built.twin && derived.vertex_halfedge == built.vertex_halfedge;
}

}  // namespace

TEST(DerivedTopology, ExtractedAndCutChartsHaveTheTopologyOfTheirMesh) {
  std::mt19937 random(7);
  int checked = 0, with_copies = 0, cut_to_disks = 0;
  for (const std::string file : {"fertility.off", "kitten.nf20k.off", "camelhead.off", "horse_quad.obj"}) {
    const Segmentation seg = segment_mesh(read_mesh(std::string(PARAGRAPH_TEST_DATA) + "/" + file));
    const std::vector<std::vector<int>> everything{[&] {
      std::vector<int> all(seg.mesh.num_faces());
      for (int f = 0; f < seg.mesh.num_faces(); ++f) all[f] = f;
      return all;
    }()};
    std::vector<std::vector<int>> face_sets = everything;
    for (const Primitive& prim : seg.primitives) face_sets.push_back(prim.faces);
    for (const std::vector<int>& faces : face_sets) {
      // Cut edges: some random ones (isolated edges whose ends stay whole, and edges that meet),
      // plus a contour of the segmentation, which opens the mesh along a loop.
      std::unordered_set<long long> cut;
      std::uniform_int_distribution<int> pick(0, static_cast<int>(faces.size()) - 1), corner(0, 2);
      for (int i = 0; i < 40; ++i) {
        const int h = 3 * faces[pick(random)] + corner(random);
        cut.insert(edge_key(seg.topology.tail[h], he_head(seg.topology, h)));
      }
      if (!seg.loops.empty()) {
        const auto& v = seg.loops.front().vertices;
        for (size_t i = 0; i < v.size(); ++i) cut.insert(edge_key(v[i], v[(i + 1) % v.size()]));
      }
      Chart chart;
      const Topology t = extract_faces(seg, seg.topology, faces, cut, chart);
      const std::string what = file + ", " + std::to_string(faces.size()) + " faces";
      if (!expect_same_topology(t, chart.mesh, what)) continue;
      with_copies += chart.mesh.num_vertices() > static_cast<int>(std::set<int>(chart.vertex_source.begin(), chart.vertex_source.end()).size());
      ++checked;
      // Joining the chart's loops by a tree of paths cuts it open along those edges at once; a
      // body's cuts, one map per loop, cut it open one path at a time.
      if (mesh_boundary_loops(t).size() > 1 && genus_of(t, static_cast<int>(mesh_boundary_loops(t).size())) == 0) {
        ChartOptions options;
        Chart by_maps = chart;
        const Topology cut_open = cut_to_disk(chart, t, options, true);
        expect_same_topology(cut_open, chart.mesh, what + ", cut to a disk");
        EXPECT_EQ(mesh_boundary_loops(cut_open).size(), 1u) << what;
        const Topology cut_by_maps = cut_to_disk(by_maps, t, options, false);
        expect_same_topology(cut_by_maps, by_maps.mesh, what + ", cut to a disk one loop at a time");
        EXPECT_EQ(mesh_boundary_loops(cut_by_maps).size(), 1u) << what;
        ++cut_to_disks;
      }
    }
  }
  EXPECT_GE(checked, 20);
  EXPECT_GE(with_copies, 10);  // cut vertices fell apart into copies
  EXPECT_GE(cut_to_disks, 5);
}

namespace {

// Dijkstra from every vertex of `from` to the nearest vertex of `to`, over all edges.
double shortest_distance(const TriMesh& m, const Topology& t, const std::vector<int>& from, const std::vector<int>& to) {
  std::vector<double> dist(m.num_vertices(), std::numeric_limits<double>::infinity());
  std::vector<char> target(m.num_vertices(), 0);
  for (int v : to) target[v] = 1;
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> heap;
  for (int v : from) {
    dist[v] = 0;
    heap.emplace(0.0, v);
  }
  while (!heap.empty()) {
    const auto [d, v] = heap.top();
    heap.pop();
    if (d > dist[v]) continue;
    if (target[v]) return d;
    for (int h = 0; h < 3 * m.num_faces(); ++h) {
      if (t.tail[h] != v && he_head(t, h) != v) continue;
      const int w = t.tail[h] == v ? he_head(t, h) : t.tail[h];
      const double nd = d + (point(m, w) - point(m, v)).norm();
      if (nd < dist[w]) {
        dist[w] = nd;
        heap.emplace(nd, w);
      }
    }
  }
  return std::numeric_limits<double>::infinity();
}

}  // namespace

TEST(LoopPaths, TwoLoopsAreJoinedByAShortestPathFromBothEnds) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.02);
  TriMesh tube = open_cylinder(24, 20);
  for (Eigen::Index v = 0; v < tube.positions.rows(); ++v)
    for (int k = 0; k < 3; ++k) tube.positions(v, k) += noise(rng);
  const Topology t = build_topology(tube);
  const std::vector<std::vector<int>> loops = mesh_boundary_loops(t);
  ASSERT_EQ(loops.size(), 2u);
  std::vector<char> on_loop(tube.num_vertices(), 0);
  for (const auto& loop : loops)
    for (int v : loop) on_loop[v] = 1;
  const double shortest = shortest_distance(tube, t, loops[0], loops[1]);
  // The two searches run on two cores: the path must be a shortest one on every run.
  for (int run = 0; run < 20; ++run) {
    const std::vector<std::vector<int>> paths = loop_tree_paths(tube, t, loops, false);
    ASSERT_EQ(paths.size(), 1u);
    const std::vector<int>& path = paths[0];
    ASSERT_GE(path.size(), 2u);
    const auto in = [](const std::vector<int>& loop, int v) { return std::find(loop.begin(), loop.end(), v) != loop.end(); };
    EXPECT_TRUE(in(loops[0], path.front())) << run;
    EXPECT_TRUE(in(loops[1], path.back())) << run;
    double length = 0;
    for (size_t i = 1; i < path.size(); ++i) {
      if (i + 1 < path.size()) EXPECT_FALSE(on_loop[path[i]]) << "run " << run << ": vertex " << path[i] << " on a loop";
      bool edge = false;
      for (int h = 0; h < 3 * tube.num_faces() && !edge; ++h)
        edge = t.tail[h] == path[i - 1] && he_head(t, h) == path[i];
      for (int h = 0; h < 3 * tube.num_faces() && !edge; ++h)
        edge = t.tail[h] == path[i] && he_head(t, h) == path[i - 1];
      EXPECT_TRUE(edge) << "run " << run << ": no edge " << path[i - 1] << " - " << path[i];
      length += (point(tube, path[i]) - point(tube, path[i - 1])).norm();
    }
    EXPECT_NEAR(length, shortest, 1e-12 * shortest) << run;
  }
}

// Each triangle into four at its edges' midpoints.
TriMesh midpoint_subdivision(const TriMesh& m) {
  std::map<std::pair<int, int>, int> midpoint;
  std::vector<Eigen::Vector3d> points;
  for (Eigen::Index v = 0; v < m.positions.rows(); ++v) points.push_back(m.positions.row(v).transpose());
  auto middle = [&](int a, int b) {
    const auto key = std::minmax(a, b);
    const auto [it, added] = midpoint.emplace(key, static_cast<int>(points.size()));
    if (added) points.push_back(0.5 * (points[a] + points[b]));
    return it->second;
  };
  std::vector<Eigen::Vector3i> faces;
  for (Eigen::Index f = 0; f < m.triangles.rows(); ++f) {
    const int a = m.triangles(f, 0), b = m.triangles(f, 1), c = m.triangles(f, 2);
    const int ab = middle(a, b), bc = middle(b, c), ca = middle(c, a);
    for (const Eigen::Vector3i& face : {Eigen::Vector3i(a, ab, ca), Eigen::Vector3i(ab, b, bc),
                                        Eigen::Vector3i(ca, bc, c), Eigen::Vector3i(ab, bc, ca)})
      faces.push_back(face);
  }
  return mesh_from_lists(points, faces);
}

TEST(LoopPaths, TiedShortestPathsGiveTheSamePathEveryRun) {
  // A subdivided exact cylinder: every column is as far from the other loop as the next, and
  // each edge is as long as its two halves, so that many paths tie to the last bits. Two busy
  // threads shake the timing of the two searches: the path must not change with it.
  const TriMesh tube = midpoint_subdivision(open_cylinder(60, 90));
  const Topology t = build_topology(tube);
  const std::vector<std::vector<int>> loops = mesh_boundary_loops(t);
  ASSERT_EQ(loops.size(), 2u);
  const std::vector<std::vector<int>> first = loop_tree_paths(tube, t, loops, false);
  ASSERT_EQ(first.size(), 1u);
  std::atomic<bool> done{false};
  auto busy = [&]() {
    volatile unsigned spin = 0;
    while (!done.load(std::memory_order_relaxed)) spin = spin + 1;
  };
  std::thread noise[2] = {std::thread(busy), std::thread(busy)};
  std::vector<std::vector<int>> other;
  for (int run = 0; run < 40 && other.empty(); ++run)
    if (std::vector<std::vector<int>> paths = loop_tree_paths(tube, t, loops, false); paths != first) other = paths;
  done = true;
  for (std::thread& n : noise) n.join();
  EXPECT_TRUE(other.empty()) << "a different path of " << other.front().size() << " vertices, not " << first.front().size();
}

TEST(LoopPaths, ManyLoopsAreJoinedAsATreeOfShortestPaths) {
  // A bumpy plate with eight holes: its outer loop (the longest) grows a tree, and each path
  // joins the tree so far (joined loops and earlier paths) to the nearest loop not yet joined,
  // as a shortest path along the mesh's edges (the search's steps are precomputed once: a step
  // left out or measured wrong would lengthen a path or join another loop first).
  const TriMesh plate = holed_plate(60);
  const Topology t = build_topology(plate);
  std::vector<std::vector<int>> loops = mesh_boundary_loops(t);
  ASSERT_EQ(loops.size(), 9u);
  std::sort(loops.begin(), loops.end(), [](const auto& x, const auto& y) { return x.size() > y.size(); });
  const std::vector<std::vector<int>> paths = loop_tree_paths(plate, t, loops, false);
  ASSERT_EQ(paths.size(), 8u);
  std::vector<int> loop_of(plate.num_vertices(), -1);
  for (size_t l = 0; l < loops.size(); ++l)
    for (int v : loops[l]) loop_of[v] = static_cast<int>(l);
  std::vector<char> joined(loops.size(), 0);
  joined[0] = 1;
  std::vector<int> tree = loops[0];
  for (const std::vector<int>& path : paths) {
    ASSERT_GE(path.size(), 2u);
    std::vector<int> unjoined;
    for (size_t l = 0; l < loops.size(); ++l)
      if (!joined[l]) unjoined.insert(unjoined.end(), loops[l].begin(), loops[l].end());
    EXPECT_NE(std::find(tree.begin(), tree.end(), path.front()), tree.end()) << "a path that starts off the tree";
    const int reached = loop_of[path.back()];
    ASSERT_GE(reached, 0);
    EXPECT_FALSE(joined[reached]) << "a path to a loop joined already";
    double length = 0;
    for (size_t i = 1; i < path.size(); ++i) {
      if (i + 1 < path.size()) EXPECT_LT(loop_of[path[i]], 0) << "vertex " << path[i] << " inside a path lies on a loop";
      bool edge = false;
      for (int h = 0; h < 3 * plate.num_faces() && !edge; ++h)
        edge = (t.tail[h] == path[i - 1] && he_head(t, h) == path[i]) || (t.tail[h] == path[i] && he_head(t, h) == path[i - 1]);
      EXPECT_TRUE(edge) << "no edge " << path[i - 1] << " - " << path[i];
      length += (point(plate, path[i]) - point(plate, path[i - 1])).norm();
    }
    const double shortest = shortest_distance(plate, t, tree, unjoined);
    EXPECT_NEAR(length, shortest, 1e-12 * shortest);
    joined[reached] = 1;
    tree.insert(tree.end(), path.begin(), path.end());
    tree.insert(tree.end(), loops[reached].begin(), loops[reached].end());
  }
}

TEST(LoopPaths, LoopsThatCannotReachEachOtherAreAnError) {
  // Two separate triangles: two loops, nothing between them.
  TriMesh two;
  two.positions.resize(6, 3);
  two.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 0, 0, 6, 0, 0, 5, 1, 0;
  two.triangles.resize(2, 3);
  two.triangles << 0, 1, 2, 3, 4, 5;
  const Topology t = build_topology(two);
  const std::vector<std::vector<int>> loops = mesh_boundary_loops(t);
  ASSERT_EQ(loops.size(), 2u);
  EXPECT_THROW(loop_tree_paths(two, t, loops, false), TopologyError);
}

// The nearest inner loop may be walled off from the inside by other loops (every neighbour of
// its vertices on them), so that no cut path reaches it until one of those is cut. On CGAL's
// cheese along z, three adaptive splits leave such a body (primitive 158, loops of 179 and 8
// vertices); charting it threw, and the throw failed the whole unwrap. The next nearest loop is
// cut first instead.
TEST(Cuts, AWalledOffLoopWaitsForTheLoopsAroundIt) {
  SegmentOptions options;
  options.field.axis = Eigen::Vector3d(0, 0, 1);
  Segmentation seg = segment_mesh(read_mesh(std::string(PARAGRAPH_TEST_DATA) + "/cheese.off"), options);
  const std::pair<int, double> splits[] = {{120, -0.0023139}, {143, 0.0281788}, {158, 0.00730206}};
  for (const auto& [prim, value] : splits) ASSERT_NO_THROW(split_primitive(seg, prim, value)) << "primitive " << prim;
  const Primitive& body = seg.primitives[158];
  ASSERT_EQ(body.type, PrimitiveType::Body);
  // The ids and values above are those of today's segmentation: check that they still give a
  // body with a walled-off loop, every vertex next to it (across the body's faces) on a loop.
  std::map<int, int> loop_of;
  for (int li : body.loops)
    for (int v : seg.loops[li].vertices) loop_of[v] = li;
  std::map<int, std::set<int>> next_to;
  for (int f : body.faces)
    for (int k = 0; k < 3; ++k) next_to[seg.mesh.triangles(f, k)].insert({seg.mesh.triangles(f, (k + 1) % 3), seg.mesh.triangles(f, (k + 2) % 3)});
  bool walled = false;
  for (int li : body.loops) {
    bool all_on_loops = true;
    for (int v : seg.loops[li].vertices)
      for (int w : next_to[v]) all_on_loops = all_on_loops && loop_of.count(w);
    walled = walled || all_on_loops;
  }
  ASSERT_TRUE(walled) << "primitive 158 has no walled-off loop any more: this test needs another such body";
  const Chart chart = parameterize_primitive(seg, seg.topology, 158);
  EXPECT_TRUE(chart.injectivity.injective());
  EXPECT_EQ(chart.cuts.size() + 1, body.loops.size());
}
