// Coarse charts (param/coarsen.h): coarsening keeps a chart a disk with its whole boundary and
// its orientation; undoing the collapses gives the chart back (a flat chart returns isometric,
// which a vertex put back into the wrong triangles, or at the wrong place, would break).
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <vector>

#include <Eigen/Geometry>

#include "param/coarsen.h"
#include "paragraph/mesh/shapes.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/param/metrics.h"

namespace paragraph::param::detail {
namespace {

struct FlatChart {
  TriMesh mesh;
  std::vector<int> loop;
  std::vector<char> keep;
};

// A flat unit disk of rings x segments (polar, so its triangles range from slivers at the
// centre to near-squares outside), with its boundary kept.
FlatChart flat_disk(int rings, int segments) {
  FlatChart c;
  c.mesh = disk(rings, segments);
  const auto loops = mesh_boundary_loops(build_topology(c.mesh));
  EXPECT_EQ(loops.size(), 1u);
  c.loop = loops.front();
  c.keep.assign(c.mesh.num_vertices(), 0);
  for (int v : c.loop) c.keep[v] = 1;
  return c;
}

UVs planar_uv(const TriMesh& m) { return m.positions.leftCols(2); }

TEST(Coarsen, KeepsTheDiskItsWholeBoundaryAndItsOrientation) {
  const FlatChart fine = flat_disk(60, 120);  // 7,201 vertices
  CoarsenOptions options;
  options.target_vertices = 1500;
  const CoarseChart coarse = coarsen_chart(fine.mesh, fine.keep, options);
  EXPECT_LT(coarse.mesh.num_vertices(), 2000);
  EXPECT_EQ(coarse.collapses.size(), static_cast<size_t>(fine.mesh.num_vertices() - coarse.mesh.num_vertices()));
  for (size_t i = 0; i < coarse.to_fine.size(); ++i) ASSERT_EQ(coarse.to_coarse[coarse.to_fine[i]], static_cast<int>(i));
  for (int v : fine.loop) ASSERT_GE(coarse.to_coarse[v], 0) << "boundary vertex " << v << " collapsed";

  // Still a disk, bounded by the same loop in the same order.
  const Topology t = build_topology(coarse.mesh);
  EXPECT_EQ(euler_characteristic(t), 1);
  const auto loops = mesh_boundary_loops(t);
  ASSERT_EQ(loops.size(), 1u);
  std::vector<int> expected;
  for (int v : fine.loop) expected.push_back(coarse.to_coarse[v]);
  const std::vector<int>& got = loops.front();
  ASSERT_EQ(got.size(), expected.size());
  const auto start = std::find(got.begin(), got.end(), expected.front());
  ASSERT_NE(start, got.end());
  std::vector<int> rotated(start, got.end());
  rotated.insert(rotated.end(), got.begin(), start);
  EXPECT_EQ(rotated, expected);

  // Every triangle still faces up, and no new edge runs across the disk between two boundary
  // vertices.
  std::set<std::pair<int, int>> fine_edges;
  for (int f = 0; f < fine.mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = fine.mesh.triangles(f, k), b = fine.mesh.triangles(f, (k + 1) % 3);
      fine_edges.emplace(std::min(a, b), std::max(a, b));
    }
  for (int f = 0; f < coarse.mesh.num_faces(); ++f) {
    const Eigen::Vector3d p0 = coarse.mesh.positions.row(coarse.mesh.triangles(f, 0));
    const Eigen::Vector3d p1 = coarse.mesh.positions.row(coarse.mesh.triangles(f, 1));
    const Eigen::Vector3d p2 = coarse.mesh.positions.row(coarse.mesh.triangles(f, 2));
    EXPECT_GT((p1 - p0).cross(p2 - p0).z(), 0) << "coarse face " << f;
    for (int k = 0; k < 3; ++k) {
      const int a = coarse.to_fine[coarse.mesh.triangles(f, k)], b = coarse.to_fine[coarse.mesh.triangles(f, (k + 1) % 3)];
      if (fine.keep[a] && fine.keep[b])
        EXPECT_TRUE(fine_edges.count({std::min(a, b), std::max(a, b)})) << "edge " << a << "-" << b << " across the disk";
    }
  }
}

TEST(Coarsen, UndoingTheCollapsesGivesAFlatChartBackIsometric) {
  const FlatChart fine = flat_disk(60, 120);
  CoarsenOptions options;
  options.target_vertices = 1500;
  const CoarseChart coarse = coarsen_chart(fine.mesh, fine.keep, options);
  const UVs coarse_uv = planar_uv(coarse.mesh);  // the coarse chart's own isometric map
  ASSERT_EQ(measure_distortion(coarse.mesh, coarse_uv, false).flipped, 0);

  const std::optional<UVs> uv = prolong_chart(fine.mesh, fine.keep, coarse, coarse_uv, 2);
  ASSERT_TRUE(uv);
  EXPECT_TRUE(check_injective(fine.mesh.triangles, *uv, fine.loop).injective());
  for (int v : fine.loop) EXPECT_EQ(uv->row(v), coarse_uv.row(coarse.to_coarse[v])) << "kept vertex " << v << " moved";
  const DistortionReport d = measure_distortion(fine.mesh, *uv, false);
  EXPECT_EQ(d.flipped, 0);
  EXPECT_LT(d.l2_normalized, 1.001);
  EXPECT_LT(d.linf_normalized, 1.1);
  // Without the local moves the vertices stay where they were put back: still injective.
  const std::optional<UVs> placed = prolong_chart(fine.mesh, fine.keep, coarse, coarse_uv, 0);
  ASSERT_TRUE(placed);
  EXPECT_EQ(measure_distortion(fine.mesh, *placed, false).flipped, 0);

  // Interpolation alone keeps the kept vertices and puts the others inside their hull.
  const UVs guide = interpolate_chart(fine.mesh, coarse, coarse_uv);
  for (int v = 0; v < fine.mesh.num_vertices(); ++v) {
    if (fine.keep[v]) EXPECT_EQ(guide.row(v), coarse_uv.row(coarse.to_coarse[v]));
    EXPECT_LE(guide.row(v).norm(), 1 + 1e-12) << "vertex " << v;
  }
}

TEST(Coarsen, KeptVerticesAreNeverCollapsedAndNothingElseStaysBehind) {
  // With nothing kept but the boundary and an unreachable target, the rounds stop when the
  // shape checks hold the rest: the chart stays valid however far it went.
  const FlatChart fine = flat_disk(30, 40);
  CoarsenOptions options;
  options.target_vertices = 0;
  const CoarseChart coarse = coarsen_chart(fine.mesh, fine.keep, options);
  EXPECT_LT(coarse.mesh.num_vertices(), fine.mesh.num_vertices() / 2);
  EXPECT_EQ(euler_characteristic(build_topology(coarse.mesh)), 1);
  for (int v : fine.loop) EXPECT_GE(coarse.to_coarse[v], 0);
  const std::optional<UVs> uv = prolong_chart(fine.mesh, fine.keep, coarse, planar_uv(coarse.mesh), 1);
  ASSERT_TRUE(uv);
  EXPECT_TRUE(check_injective(fine.mesh.triangles, *uv, fine.loop).injective());
}

}  // namespace
}  // namespace paragraph::param::detail
