// Disks grown face by face (param/grow_disks.h): the pieces partition the faces, each is a
// topological disk within its curvature budget and area cap, a polygon stays in one piece; a
// piece without inside vertices unfolds isometrically.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "param/chart_detail.h"
#include "param/grow_disks.h"
#include "paragraph/mesh/shapes.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/param/metrics.h"

namespace paragraph::param::detail {
namespace {

// The faces of mesh as a mesh of their own (vertices renumbered).
TriMesh submesh(const TriMesh& mesh, const std::vector<int>& faces) {
  std::vector<int> index(mesh.num_vertices(), -1);
  TriMesh out;
  out.triangles.resize(static_cast<Eigen::Index>(faces.size()), 3);
  std::vector<int> source;
  for (size_t i = 0; i < faces.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      int& v = index[mesh.triangles(faces[i], k)];
      if (v < 0) {
        v = static_cast<int>(source.size());
        source.push_back(mesh.triangles(faces[i], k));
      }
      out.triangles(static_cast<Eigen::Index>(i), k) = v;
    }
  out.positions.resize(static_cast<Eigen::Index>(source.size()), 3);
  for (size_t v = 0; v < source.size(); ++v) out.positions.row(static_cast<Eigen::Index>(v)) = mesh.positions.row(source[v]);
  return out;
}

double angle_deficit(const TriMesh& mesh, int v) {
  double sum = 0;
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k)
      if (mesh.triangles(f, k) == v) {
        const Eigen::Vector3d e1 = point(mesh, mesh.triangles(f, (k + 1) % 3)) - point(mesh, v);
        const Eigen::Vector3d e2 = point(mesh, mesh.triangles(f, (k + 2) % 3)) - point(mesh, v);
        sum += std::atan2(e1.cross(e2).norm(), e1.dot(e2));
      }
  return 2 * M_PI - sum;
}

TEST(GrowDisks, PiecesAreDisksWithinTheBudgetThatPartitionTheFacesAndKeepPolygonsWhole) {
  // A torus of quads cannot be one disk; its curvature, a quarter turn in all at the budget
  // below, makes many.
  TriMesh quads = torus(1, 0.4, 24, 12);
  quads.polygon_ids.resize(quads.num_faces());
  for (int f = 0; f < quads.num_faces(); ++f) quads.polygon_ids[f] = f / 2;  // add_quad's two triangles
  const Topology t = build_topology(quads);
  std::vector<int> all(quads.num_faces());
  std::iota(all.begin(), all.end(), 0);
  DiskGrowthOptions options;
  options.max_curvature = 0.5;
  const std::vector<std::vector<int>> pieces = grow_disks(quads, t, all, options);
  ASSERT_GT(pieces.size(), 4u);
  std::vector<int> piece_of(quads.num_faces(), -1);
  for (size_t p = 0; p < pieces.size(); ++p) {
    ASSERT_FALSE(pieces[p].empty());
    for (int f : pieces[p]) {
      ASSERT_EQ(piece_of[f], -1) << "face " << f << " in two pieces";
      piece_of[f] = static_cast<int>(p);
    }
    const TriMesh piece = submesh(quads, pieces[p]);
    const Topology pt = build_topology(piece);
    EXPECT_EQ(mesh_boundary_loops(pt).size(), 1u) << "piece " << p;
    EXPECT_EQ(euler_characteristic(pt), 1) << "piece " << p;
  }
  for (int f = 0; f < quads.num_faces(); ++f) {
    ASSERT_GE(piece_of[f], 0) << "face " << f << " in no piece";
    EXPECT_EQ(piece_of[f], piece_of[f ^ 1]) << "quad " << f / 2 << " split between pieces";
  }
  // The inside vertices of each piece (all their faces in it) hold at most the budget.
  std::vector<int> star(quads.num_vertices(), 0);
  for (int f = 0; f < quads.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) ++star[quads.triangles(f, k)];
  for (const auto& piece : pieces) {
    std::vector<int> in_piece(quads.num_vertices(), 0);
    for (int f : piece)
      for (int k = 0; k < 3; ++k) ++in_piece[quads.triangles(f, k)];
    double curvature = 0;
    for (int v = 0; v < quads.num_vertices(); ++v)
      if (in_piece[v] == star[v]) curvature += std::abs(angle_deficit(quads, v));
    EXPECT_LE(curvature, options.max_curvature + 1e-12);
  }
}

TEST(GrowDisks, ADevelopableTubeIsOnePiece) {
  // An open cylinder has no curvature: one piece, rolled open along a line of edges, holds all
  // of it but the faces that would close it (a disk cannot wrap all the way round).
  const TriMesh tube = open_cylinder(10, 24);
  const Topology t = build_topology(tube);
  std::vector<int> all(tube.num_faces());
  std::iota(all.begin(), all.end(), 0);
  const std::vector<std::vector<int>> pieces = grow_disks(tube, t, all);
  ASSERT_GE(pieces.size(), 1u);
  EXPECT_GT(pieces.front().size(), static_cast<size_t>(tube.num_faces() * 9 / 10));
}

TEST(GrowDisks, AnAreaCapCutsADevelopableTubeIntoPiecesThatKeepQuadsWhole) {
  // The tube above, as quads: with a tenth of its area as the cap it falls into ten pieces or
  // more (the curvature budget alone cannot split it), each a disk, none above the cap, no
  // quad split between two.
  TriMesh tube = open_cylinder(10, 24);
  tube.polygon_ids.resize(tube.num_faces());
  for (int f = 0; f < tube.num_faces(); ++f) tube.polygon_ids[f] = f / 2;
  const Topology t = build_topology(tube);
  std::vector<int> all(tube.num_faces());
  std::iota(all.begin(), all.end(), 0);
  double area = 0;
  for (int f : all) area += triangle_area(tube, f);
  DiskGrowthOptions options;
  options.max_area = area / 10;
  const std::vector<std::vector<int>> pieces = grow_disks(tube, t, all, options);
  ASSERT_GE(pieces.size(), 10u);
  std::vector<int> piece_of(tube.num_faces(), -1);
  for (size_t p = 0; p < pieces.size(); ++p) {
    double piece_area = 0;
    for (int f : pieces[p]) {
      ASSERT_EQ(piece_of[f], -1) << "face " << f << " in two pieces";
      piece_of[f] = static_cast<int>(p);
      piece_area += triangle_area(tube, f);
    }
    EXPECT_LE(piece_area, options.max_area * (1 + 1e-12)) << "piece " << p;
    const Topology pt = build_topology(submesh(tube, pieces[p]));
    EXPECT_EQ(mesh_boundary_loops(pt).size(), 1u) << "piece " << p;
    EXPECT_EQ(euler_characteristic(pt), 1) << "piece " << p;
  }
  for (int f = 0; f < tube.num_faces(); ++f) {
    ASSERT_GE(piece_of[f], 0) << "face " << f << " in no piece";
    EXPECT_EQ(piece_of[f], piece_of[f ^ 1]) << "quad " << f / 2 << " split between pieces";
  }
  // A cap below one quad's area still takes every quad whole, one per piece.
  options.max_area = triangle_area(tube, 0) / 2;
  const std::vector<std::vector<int>> quads = grow_disks(tube, t, all, options);
  EXPECT_EQ(quads.size(), static_cast<size_t>(tube.num_faces() / 2));
  for (const auto& piece : quads) EXPECT_EQ(piece.size(), 2u);
}

TEST(GrowDisks, ADevelopableDiskUnfoldsIsometrically) {
  // A strip of 40 quads folded in 3D like a paper fan (developable, every vertex on its
  // boundary) lies flat exactly; a disk with a vertex inside is not unfolded.
  TriMesh strip;
  const int n = 40;
  strip.positions.resize(2 * (n + 1), 3);
  for (int i = 0; i <= n; ++i) {
    const double x = i * 0.1, y = (i % 2) * 0.07;
    strip.positions.row(2 * i) << x, y, 0;
    strip.positions.row(2 * i + 1) << x, y, 0.5;
  }
  strip.triangles.resize(2 * n, 3);
  for (int i = 0; i < n; ++i) {
    strip.triangles.row(2 * i) << 2 * i, 2 * i + 2, 2 * i + 3;
    strip.triangles.row(2 * i + 1) << 2 * i, 2 * i + 3, 2 * i + 1;
  }
  const Topology t = build_topology(strip);
  const std::optional<UVs> uv = unfold_developable_disk(strip, t);
  ASSERT_TRUE(uv.has_value());
  const std::vector<int> loop = mesh_boundary_loops(t).front();
  EXPECT_TRUE(check_injective(strip.triangles, *uv, loop).injective());
  const DistortionReport d = measure_distortion(strip, *uv, false);
  EXPECT_NEAR(d.l2_normalized, 1.0, 1e-9);
  EXPECT_NEAR(d.linf_normalized, 1.0, 1e-9);
  EXPECT_NEAR(d.area_uv, d.area_3d, 1e-9 * d.area_3d);  // at scale, not only up to it

  // A flat disk's inside vertex is flat: it unfolds as well; lifted into a cone, it does not.
  TriMesh fan = disk(1, 8);
  const Topology ft = build_topology(fan);
  const std::vector<int> rim = mesh_boundary_loops(ft).front();
  ASSERT_LT(rim.size(), static_cast<size_t>(fan.num_vertices()));
  const std::optional<UVs> flat = unfold_developable_disk(fan, ft);
  ASSERT_TRUE(flat.has_value());
  EXPECT_TRUE(check_injective(fan.triangles, *flat, rim).injective());
  EXPECT_NEAR(measure_distortion(fan, *flat, false).linf_normalized, 1.0, 1e-9);
  for (int v = 0; v < fan.num_vertices(); ++v)
    if (std::find(rim.begin(), rim.end(), v) == rim.end()) fan.positions(v, 2) = 0.3;
  EXPECT_FALSE(unfold_developable_disk(fan, ft).has_value());
}

TEST(GrowDisks, NoPieceWindsMoreThanATurnRoundABoundaryVertex) {
  // A saddle: 12 triangles round a centre whose rim goes up and down three times, so they hold
  // nearly two turns of angle there. The centre is too curved to go inside, and a piece that
  // wound round it on its boundary would have no flat map keeping its angles (one of four
  // thin triangles of a wireframe's joint, at 1.25 turns, stretched 1.31 once relaxed): the
  // fan falls into pieces of less than a turn each, and each lays flat exactly.
  const int n = 12;
  TriMesh saddle;
  saddle.positions.resize(n + 1, 3);
  saddle.positions.row(0) << 0, 0, 0;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    saddle.positions.row(i + 1) << std::cos(a), std::sin(a), std::cos(3 * a);
  }
  saddle.triangles.resize(n, 3);
  for (int i = 0; i < n; ++i) saddle.triangles.row(i) << 0, i + 1, (i + 1) % n + 1;
  ASSERT_LT(angle_deficit(saddle, 0), -2.0);
  const Topology t = build_topology(saddle);
  std::vector<int> all(n);
  std::iota(all.begin(), all.end(), 0);
  const std::vector<std::vector<int>> pieces = grow_disks(saddle, t, all);
  ASSERT_GE(pieces.size(), 2u);
  for (const auto& faces : pieces) {
    const TriMesh piece = submesh(saddle, faces);
    for (int v = 0; v < piece.num_vertices(); ++v) EXPECT_LT(2 * M_PI - angle_deficit(piece, v), 2 * M_PI);
    const Topology pt = build_topology(piece);
    const std::optional<UVs> uv = unfold_developable_disk(piece, pt);
    ASSERT_TRUE(uv.has_value());
    EXPECT_TRUE(check_injective(piece.triangles, *uv, mesh_boundary_loops(pt).front()).injective());
  }
}

}  // namespace
}  // namespace paragraph::param::detail
