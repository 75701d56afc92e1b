#pragma once
// The pieces build_atlas assembles charts from (internal to the param stage): chart_cuts.cpp
// extracts primitives as meshes of their own and cuts them open (Sections 3.1.1-3.1.2, the
// exact cuts of Figure 5, the tip cuts of one-chart components); chart_maps.cpp maps them onto
// their domains (disk, square strip, annulus) and relaxes them.
#include <algorithm>
#include <functional>
#include <optional>
#include <string>
#include <unordered_set>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "paragraph/mesh/geometry.h"
#include "paragraph/mesh/mesh.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/param/charts.h"
#include "paragraph/segment/segmentation.h"

namespace paragraph::param::detail {

inline long long edge_key(int u, int v) {
  return (static_cast<long long>(std::min(u, v)) << 32) | static_cast<long long>(std::max(u, v));
}

inline Eigen::Vector3d point(const TriMesh& m, int v) { return m.positions.row(v).transpose(); }

// Angle between two non-zero vectors, in [0, pi], robust near 0 and pi.
inline double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// The angle of face f of m at its corner k.
inline double corner_angle(const TriMesh& m, int f, int k) {
  const Eigen::Vector3d o = point(m, m.triangles(f, k));
  return angle_between(point(m, m.triangles(f, (k + 1) % 3)) - o, point(m, m.triangles(f, (k + 2) % 3)) - o);
}

// Membership in a set of edges (edge_key) of vertices [0, num_vertices). With `filter`, an
// edge is hashed only when both its ends are on some edge of the set: most of the millions of
// half-edges a large chart asks about then cost no hash (the filter costs num_vertices bytes,
// so it is for searches over much of the mesh).
class EdgeLookup {
 public:
  EdgeLookup(const std::unordered_set<long long>& edges, int num_vertices, bool filter = true) : edges_(edges) {
    if (!filter) return;
    on_edge_.assign(num_vertices, 0);
    for (long long key : edges)
      for (int v : {static_cast<int>(key >> 32), static_cast<int>(key & 0xffffffffLL)})
        if (!on_edge_[v]) {
          on_edge_[v] = 1;
          ends_.push_back(v);
        }
    std::sort(ends_.begin(), ends_.end());
  }
  bool contains(int u, int v) const {
    return (on_edge_.empty() || (on_edge_[u] && on_edge_[v])) && edges_.count(edge_key(u, v));
  }
  // Whether v is an end of some edge of the set, and those ends in increasing order (only with
  // the filter).
  bool touches(int v) const { return on_edge_[v] != 0; }
  const std::vector<int>& ends() const { return ends_; }

 private:
  const std::unordered_set<long long>& edges_;
  std::vector<char> on_edge_;
  std::vector<int> ends_;
};

// True when half-edge h runs inside a polygon (two triangles of one input face): cuts keep
// off such edges so that no polygon is split between two sides of a seam.
inline bool is_polygon_diagonal(const TriMesh& m, const Topology& t, int h) {
  const int o = t.twin[h];
  return m.polygon_ids.size() && o >= 0 && m.polygon_ids[he_face(h)] == m.polygon_ids[he_face(o)];
}

// Genus of an orientable surface with the given number of boundary loops.
inline int genus_of(const Topology& t, int boundary_loops) {
  return (2 - euler_characteristic(t) - boundary_loops) / 2;
}

// 1 for the vertices on any of the loops, of a mesh of n vertices.
inline std::vector<char> on_loops(int n, const std::vector<std::vector<int>>& loops) {
  std::vector<char> mask(n, 0);
  for (const auto& loop : loops)
    for (int v : loop) mask[v] = 1;
  return mask;
}

// A chart large enough to be mapped, or to have its cut maps computed, through a coarse chart
// (coarsen.h, ChartOptions::coarse_chart_vertices).
inline bool has_coarse_chart(const TriMesh& m, const ChartOptions& options) {
  return options.coarse_chart_vertices > 0 && m.num_vertices() >= options.coarse_chart_vertices;
}

// --- chart_cuts.cpp ---------------------------------------------------------------------------

// `faces` of seg.mesh as chart.mesh, glued across every edge between two of them except the
// cut edges (edge_key); fills chart.mesh, vertex_source and face_source and returns the
// topology of chart.mesh (t is seg.mesh's).
Topology extract_faces(const Segmentation& seg, const Topology& t, const std::vector<int>& faces,
                       const std::unordered_set<long long>& cut_edges, Chart& chart);
// visit(h) for each half-edge out of v, around v's star clockwise.
template <typename Visit>
void for_each_outgoing(const Topology& t, int v, Visit&& visit) {
  const int start = t.vertex_halfedge[v];
  if (start < 0) return;  // an isolated vertex
  int h = start;
  do {
    visit(h);
    h = he_rotate_cw(t, h);
  } while (h >= 0 && h != start);
}
// Edge paths joining every loop to loops[0] as a tree of shortest paths over 3D edge lengths,
// each through interior vertices only (two loops: one path, searched from both ends on both
// cores); polygon diagonals only if allowed. TopologyError if a loop cannot be reached.
std::vector<std::vector<int>> loop_tree_paths(const TriMesh& m, const Topology& t,
                                              const std::vector<std::vector<int>>& loops, bool allow_diagonals);
// Boundary loops of a chart mesh, longest (3D) first.
std::vector<std::vector<int>> loops_by_length(const TriMesh& m, const Topology& t);
// Cuts a cylinder or body open along edge paths until one boundary loop remains; t is the
// chart's topology, and the cut chart's is returned. With tree_for_components, a chart with
// more than one loop is cut along one tree of shortest paths at once, as one with many loops
// always is.
Topology cut_to_disk(Chart& chart, Topology t, const ChartOptions& options, bool tree_for_components = false);
// The edges of vertex paths, as edge keys.
std::unordered_set<long long> path_edges(const std::vector<std::vector<int>>& paths);
// Exact mode: the cuts of primitive prim inserted into seg.mesh, as vertex paths of it.
std::vector<std::vector<int>> insert_exact_cuts(Segmentation& seg, int prim, const ChartOptions& options,
                                                std::vector<std::string>& notes);
// The vertex of prim farthest in f from the mean of its first loop: a cone's tip (the
// extremum of f); -1 if it has no loop or no vertex off it.
int cone_tip(const Segmentation& seg, const Primitive& prim);
// Adds the edges of paths from the tips of the cones among `prims` (the primitives of the
// component whose faces are `faces`) to cut_edges; returns how many tips were joined.
int add_tip_cuts(const Segmentation& seg, const Topology& topology, const std::vector<int>& faces,
                 const std::vector<int>& prims,
                 std::unordered_set<long long>& cut_edges);
// The shortest edge path over `faces` from vertex target to their boundary or to a cut already
// in cut_edges, added to them: the vertex path (seg.mesh vertices, target last), empty if target
// is on the boundary or a cut already, or nothing can be reached.
std::vector<int> slit_cut(const Segmentation& seg, const Topology& topology, const std::vector<int>& faces, int target,
                          std::unordered_set<long long>& cut_edges);

// A non-separating cycle of a chart mesh of genus > 0, as its vertices in order (the last joins
// the first), found by tree-cotree with every boundary loop collapsed to a point, kept off the
// boundary and polygon diagonals where the handle allows; cut open it leaves the chart in one
// piece of genus one less. `attempt` picks a later candidate (they come cheapest first); empty
// if there is none.
std::vector<int> handle_cycle(const TriMesh& m, const Topology& t, int attempt = 0);

// --- chart_maps.cpp ---------------------------------------------------------------------------

double loop_length(const TriMesh& m, const std::vector<int>& loop);

// Pinned vertices of a barycentric map: fixed[v] is v's row in uv, or -1.
struct Pinned {
  std::vector<int> fixed;
  UVs uv;
  void pin(int v, const Eigen::Vector2d& p) {
    fixed[v] = static_cast<int>(uv.rows());
    uv.conservativeResize(uv.rows() + 1, 2);
    uv.row(uv.rows() - 1) = p.transpose();
  }
};
// loop pinned on the unit circle by chord length.
Pinned pin_on_circle(const TriMesh& m, const std::vector<int>& loop);
// The barycentric map with the chart's weights (stretch reduction on the first real_faces).
UVs solve(const TriMesh& m, const Topology& t, const Pinned& pinned, const ChartOptions& options,
          int real_faces = -1);
// The Segmentation::mesh vertex of the chart's most stretched vertex off on_boundary under uv
// (vertex_stretch), or -1: where a slit starts.
int most_stretched_inner(const Chart& chart, const UVs& uv, const std::vector<char>& on_boundary);
// A disk chart mapped as far as its coarse chart. Putting the vertices back and relaxing the
// band along the boundary take a fifth to a third of a large chart's map, wasted on a chart
// whose stretch is already known to be above a threshold (a slit's chart that another slit
// replaces, a component that Auto charts per primitive). The coarse chart's stretch is close
// to the chart's: normalized L2 0.1-1.7% lower on the subdivided cow, horse, kitten and bob,
// 0.25% higher on a plate with holes (the band along the boundary relaxes at full size).
struct DeferredDisk {
  double l2_normalized = 0;  // the coarse chart's
  int most_stretched = -1;   // Segmentation::mesh vertex of the coarse chart's most stretched inner vertex
  std::vector<std::string> notes;  // what the coarse chart's map said, as refine() adds it
  // The chart's uv (notes added as map_disk would), or nullopt if refused (a note says why):
  // map the chart again without `deferred`.
  std::function<std::optional<UVs>(Chart& chart, const Topology& t)> refine;
  // Set where the stretch above was measured on a coarse chart relaxed only loosely: relaxes it
  // to the end, as refine would first, and measures it again (the fields above updated). Once.
  std::function<void(DeferredDisk&)> judge_at_coarse_size;
};
// A coarse chart's stretch that leaves no doubt the chart is above `threshold`: its excess over
// isometry 5% above the threshold's (1.105 for 1.1). Between the two the chart is refined and
// judged at full size.
inline bool clearly_above(double coarse_l2, double threshold) { return coarse_l2 - 1 > 1.05 * (threshold - 1); }
// The same on a coarse chart relaxed only loosely, whose stretch is a little higher: 20% above
// (1.12 for 1.1).
inline bool clearly_above_loosely(double loose_l2, double threshold) { return loose_l2 - 1 > 1.2 * (threshold - 1); }
// Disk chart of the boundary loop (circle or square), relaxed if asked; center: a vertex to
// move to the centre, or -1. Relaxed on the circle it starts from a conformal map where there
// is one (chart.domain then "conformal", or "conformal+relaxed" if the relaxation moved it);
// otherwise "+relaxed" is appended to the domain if the relaxation moved the map. A trial (a
// slit's chart, kept only if it beats the chart it would replace) keeps a large chart's coarse
// circle route whatever its worst triangle instead of relaxing it at full size.
//
// With `deferred`, a large chart may be mapped no further than its coarse chart: map_disk then
// returns no rows and fills *deferred, whose refine() puts the chart's vertices back when the
// chart is wanted after all (its stretch, measured on the coarse chart, decides that).
UVs map_disk(Chart& chart, const Topology& t, const std::vector<int>& loop, DiskDomain domain,
             const ChartOptions& options, int center, bool trial = false,
             std::optional<DeferredDisk>* deferred = nullptr);
// Cylinder chart on [0, width] x [0, 1] of the cut-open boundary loop, its four corners at
// corner_at (bottom first), relaxed if asked.
UVs map_cylinder(Chart& chart, const Topology& t, const std::vector<int>& loop, const std::vector<size_t>& corner_at,
                 double width, const ChartOptions& options);
// The paper's Omega' of an uncut cylinder: loops[0] on the unit circle, loops[1] free.
UVs map_annulus(const Chart& chart, const Topology& t, const std::vector<std::vector<int>>& loops,
                const ChartOptions& options);

}  // namespace paragraph::param::detail
