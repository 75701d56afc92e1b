// Coarse charts (param/coarsen.h): coarsening keeps a chart a disk with its whole boundary and
// its orientation; undoing the collapses gives the chart back (a flat chart returns isometric,
// which a vertex put back into the wrong triangles, or at the wrong place, would break).
#include <gtest/gtest.h>

#include <algorithm>
#include <optional>
#include <cmath>
#include <string>
#include <set>
#include <unordered_set>
#include <vector>

#include <Eigen/Geometry>

#include "param/chart_detail.h"
#include "param/coarsen.h"
#include "holed_plate.h"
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

TEST(Coarsen, TheCoarseChartIsAThirdOfTheChartUpToTheThreshold) {
  ChartOptions options;  // coarse_chart_vertices 15,000
  EXPECT_EQ(coarsen_options(options, 30000).target_vertices, 10000);
  EXPECT_EQ(coarsen_options(options, 45000).target_vertices, 15000);
  EXPECT_EQ(coarsen_options(options, 600000).target_vertices, 15000);
  EXPECT_EQ(coarsen_options(options, 200).target_vertices, 100);  // never below 100
  options.coarse_chart_vertices = 3000;
  EXPECT_EQ(coarsen_options(options, 6000).target_vertices, 2000);
  EXPECT_EQ(coarsen_options(options, 60000).target_vertices, 3000);
  // The held vertices may raise it by a third at most (beyond that, to twice their number).
  EXPECT_EQ(coarsen_options(options, 60000).held_limit, 4000);
  EXPECT_EQ(coarsen_options(ChartOptions{}, 600000).held_limit, 20000);
}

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

TEST(Coarsen, RoundsHaveDisjointStarsAndBothCoresGiveTheSameChart) {
  // Each round runs on both cores (the chart split at a median, the vertices near the split
  // after): a round's collapsed vertices must still never be in one another's stars, which is
  // what undoing a round on both cores relies on, and the result must not depend on timing.
  const FlatChart fine = flat_disk(100, 200);  // 20,001 vertices
  CoarsenOptions options;
  options.target_vertices = 2000;
  const CoarseChart coarse = coarsen_chart(fine.mesh, fine.keep, options);
  ASSERT_GT(coarse.rounds.size(), 3u);
  Triangles tris = coarse.triangles;
  for (size_t r = coarse.rounds.size(); r > 1; --r) {
    std::set<int> collapsed;
    for (int i = coarse.rounds[r - 2]; i < coarse.rounds[r - 1]; ++i) {
      const CoarseChart::Collapse& c = coarse.collapses[i];
      collapsed.insert(c.v);
      undo_collapse(coarse, c, tris);
    }
    for (int i = coarse.rounds[r - 2]; i < coarse.rounds[r - 1]; ++i) {
      const CoarseChart::Collapse& c = coarse.collapses[i];
      for (int j = c.begin; j < c.end; ++j)
        for (int k = 0; k < 3; ++k) {
          const int w = tris(coarse.corners[j] / 3, k);
          ASSERT_TRUE(w == c.v || !collapsed.count(w)) << "round " << r - 2 << ": " << w << " and " << c.v << " are neighbours";
        }
    }
  }
  EXPECT_EQ(tris, fine.mesh.triangles);  // every collapse undone gives the chart back

  const UVs coarse_uv = planar_uv(coarse.mesh);
  const std::optional<UVs> uv = prolong_chart(fine.mesh, fine.keep, coarse, coarse_uv, 2);
  ASSERT_TRUE(uv);
  for (int run = 0; run < 3; ++run) {
    const CoarseChart again = coarsen_chart(fine.mesh, fine.keep, options);
    ASSERT_EQ(again.to_fine, coarse.to_fine);
    ASSERT_EQ(again.rounds, coarse.rounds);
    ASSERT_EQ(again.corners, coarse.corners);
    const std::optional<UVs> uv_again = prolong_chart(fine.mesh, fine.keep, again, coarse_uv, 2);
    ASSERT_TRUE(uv_again);
    EXPECT_EQ(*uv_again, *uv) << "run " << run;
  }
}

TEST(Coarsen, BoundaryVerticesAreNeverCollapsedEvenWhenNotKept) {
  // Collapsing a boundary vertex could pinch the chart (an edge across it onto another
  // boundary vertex): interior vertices only.
  const FlatChart fine = flat_disk(30, 40);
  const std::vector<char> nothing(fine.mesh.num_vertices(), 0);
  CoarsenOptions options;
  options.target_vertices = 0;
  const CoarseChart coarse = coarsen_chart(fine.mesh, nothing, options);
  EXPECT_LT(coarse.mesh.num_vertices(), fine.mesh.num_vertices() / 2);
  for (int v : fine.loop) EXPECT_GE(coarse.to_coarse[v], 0) << "boundary vertex " << v;
  const Topology t = build_topology(coarse.mesh);
  EXPECT_EQ(mesh_boundary_loops(t).size(), 1u);
  EXPECT_EQ(euler_characteristic(t), 1);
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

TEST(Coarsen, HeldVerticesRaiseTheCoarseChartOnlyUpToTheLimit) {
  // The boundary and two inner rings of the flat disk kept: 360 kept vertices, which with
  // their neighbours hold 960. Three times that is the coarse chart without a limit; with one,
  // the limit, but never less than twice the held vertices.
  const int rings = 60, segments = 120;
  FlatChart fine = flat_disk(rings, segments);
  for (int ring : {30, 45})
    for (int j = 0; j < segments; ++j) fine.keep[1 + (ring - 1) * segments + j] = 1;
  std::vector<char> held(fine.keep);
  for (int f = 0; f < fine.mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k)
      if (fine.keep[fine.mesh.triangles(f, k)])
        for (int j = 0; j < 3; ++j) held[fine.mesh.triangles(f, j)] = 1;
  const int held_count = static_cast<int>(std::count(held.begin(), held.end(), 1));
  ASSERT_EQ(held_count, 960);
  auto coarse_size = [&](int limit) {
    CoarsenOptions options;
    options.target_vertices = 500;
    options.held_limit = limit;
    const CoarseChart coarse = coarsen_chart(fine.mesh, fine.keep, options);
    for (int v = 0; v < fine.mesh.num_vertices(); ++v)
      if (held[v]) EXPECT_GE(coarse.to_coarse[v], 0) << "held vertex " << v << " collapsed";
    return coarse.mesh.num_vertices();
  };
  EXPECT_EQ(coarse_size(0), 3 * held_count);
  EXPECT_EQ(coarse_size(4000), 3 * held_count);  // the limit is above three times the held
  EXPECT_EQ(coarse_size(2400), 2400);
  EXPECT_EQ(coarse_size(1000), 2 * held_count);
}

}  // namespace
}  // namespace paragraph::param::detail

namespace paragraph::param::detail {
namespace {

// The holed plate as one body chart.
Chart plate_with_holes(int n) {
  Chart chart;
  chart.type = PrimitiveType::Body;
  chart.mesh = holed_plate(n, &chart.vertex_source);
  return chart;
}

// The plate with 160 holes cut to a disk loop by loop, with the options of relaxed charts
// through coarse charts of 8,000 vertices: enough that three times the held vertices (the
// cut chart's 3,080 boundary vertices and their neighbours) size its coarse chart, not
// CoarsenOptions::held_limit (with 3,000, its coarse chart of 6,160 vertices takes a
// conformal start and the tests below lose the circle's way).
struct CutPlate {
  Chart chart;
  ChartOptions options;
  Topology t;
};
CutPlate cut_plate() {
  CutPlate plate{plate_with_holes(160), {}, {}};
  plate.options.relax = true;
  plate.options.coarse_chart_vertices = 8000;
  plate.t = cut_to_disk(plate.chart, build_topology(plate.chart.mesh), plate.options);
  plate.chart.domain = "circle";
  return plate;
}

TEST(Coarsen, ADiskWhoseCutsStartOnEarlierCutsMaps) {
  // Cut one loop at a time, later cuts start on the copies earlier ones made: copies of copies,
  // which the boundary band once handed the relaxation as ties (it threw, and the unwrap
  // failed). The coarse chart's conformal start is refused here (the cut plate's flattened
  // boundary is not simple, nor would the chart's be, and inside the first simple polygon with
  // part of a circle's curvature the interior folds): the coarse chart goes the circle's way.
  CutPlate plate = cut_plate();
  Chart& chart = plate.chart;
  const ChartOptions& options = plate.options;
  const Topology& t = plate.t;
  std::set<int> copies;
  for (const auto& [original, copy] : chart.cut_copies) copies.insert(copy);
  int chained = 0;
  for (const auto& [original, copy] : chart.cut_copies) chained += copies.count(original) > 0;
  ASSERT_GT(chained, 0) << "the plate no longer makes cuts that start on earlier cuts";
  const std::vector<int> loop = mesh_boundary_loops(t).front();
  chart.domain = "circle";
  const UVs uv = map_disk(chart, t, loop, DiskDomain::Circle, options, -1);
  EXPECT_TRUE(check_injective(chart.mesh.triangles, uv, loop).injective());
  EXPECT_TRUE(std::any_of(chart.notes.begin(), chart.notes.end(), [](const std::string& n) {
    return n.rfind("relaxed as a coarse chart", 0) == 0;
  })) << "notes: " << [&] { std::string all; for (const auto& n : chart.notes) all += n + "; "; return all; }();
  // Refused for the polygon (the chart's own start, with the same boundary, is not tried).
  EXPECT_TRUE(std::any_of(chart.notes.begin(), chart.notes.end(), [](const std::string& n) {
    return n.find("the boundary polygon is not simple") != std::string::npos;
  })) << "notes: " << [&] { std::string all; for (const auto& n : chart.notes) all += n + "; "; return all; }();
  EXPECT_LT(measure_distortion(chart.mesh, uv, false).l2_normalized, 1.06);  // 1.10 at full size
}

TEST(Coarsen, ADeferredMapRefinesToTheMapItDeferred) {
  // A slit's trial may stop at its coarse chart (map_disk with `deferred`): refined later, it is
  // the map the trial would have made at once, bit for bit, with the same notes. The plate's
  // trial goes the circle's way (its conformal starts are refused), whose judge a deferred map
  // must not keep.
  CutPlate plate = cut_plate();
  const Chart& chart = plate.chart;
  const ChartOptions& options = plate.options;
  const Topology& t = plate.t;
  const std::vector<int> loop = mesh_boundary_loops(t).front();
  Chart at_once = chart, waiting = chart;
  const UVs uv = map_disk(at_once, t, loop, DiskDomain::Circle, options, -1, true);
  std::optional<DeferredDisk> deferred;
  const UVs none = map_disk(waiting, t, loop, DiskDomain::Circle, options, -1, true, &deferred);
  ASSERT_TRUE(deferred.has_value());
  EXPECT_EQ(none.rows(), 0);
  EXPECT_GT(deferred->l2_normalized, 1.0);
  EXPECT_GE(deferred->most_stretched, 0);
  EXPECT_TRUE(std::any_of(waiting.notes.begin(), waiting.notes.end(), [](const std::string& n) {
    return n.find("the boundary polygon is not simple") != std::string::npos;
  }) || std::any_of(deferred->notes.begin(), deferred->notes.end(), [](const std::string& n) {
    return n.find("relaxed from the circle") != std::string::npos;
  })) << "the test needs the circle's way";
  const std::optional<UVs> refined = deferred->refine(waiting, t);
  ASSERT_TRUE(refined.has_value());
  EXPECT_TRUE(*refined == uv);
  EXPECT_EQ(waiting.notes, at_once.notes);
  EXPECT_EQ(waiting.domain, at_once.domain);
  // The coarse chart's stretch is close to the chart's (here a little above it).
  EXPECT_NEAR(deferred->l2_normalized, measure_distortion(chart.mesh, uv, false).l2_normalized, 0.01);
}

// A cup z = depth * (x^2 + y^2) over the unit disk as a chart of its own: 28,801 vertices.
Chart cup(double depth) {
  Chart chart;
  chart.mesh = disk(120, 240);
  for (int v = 0; v < chart.mesh.num_vertices(); ++v) {
    const double x = chart.mesh.positions(v, 0), y = chart.mesh.positions(v, 1);
    chart.mesh.positions(v, 2) = depth * (x * x + y * y);
    chart.vertex_source.push_back(v);
  }
  chart.domain = "circle";
  return chart;
}

TEST(Coarsen, AWaitingMapIsMeasuredRelaxedLooselyAndRefinesToTheMapItDeferred) {
  // A map that may wait is measured on its coarse chart relaxed loosely (its relaxation stopped
  // at ten times the tolerance). Measured again, or refined, the relaxation goes on where it
  // stopped: either way the refined map is the map made at once, bit for bit, with the same
  // notes and domain, crowded start (relaxed first as a coarser chart) or not. (A relaxation that
  // converges at once has nothing left to do: it is measured at the end.)
  ChartOptions options;
  options.relax = true;
  options.coarse_chart_vertices = 7500;
  int stopped_early = 0;
  for (const double depth : {0.3, 2.0, 4.0}) {  // conformal starts 4.0, 8.3 and 398 per unit area
    SCOPED_TRACE("depth " + std::to_string(depth));
    const Chart chart = cup(depth);
    const Topology t = build_topology(chart.mesh);
    const std::vector<int> loop = mesh_boundary_loops(t).front();
    Chart at_once = chart;
    const UVs uv = map_disk(at_once, t, loop, DiskDomain::Circle, options, -1, true);
    const double l2 = measure_distortion(chart.mesh, uv, false).l2_normalized;
    ASSERT_GT(l2, depth < 1 ? 1.0 : 1.05);
    for (const bool measured_again : {false, true}) {
      SCOPED_TRACE(measured_again ? "measured again" : "refined at once");
      Chart waiting = chart;
      std::optional<DeferredDisk> deferred;
      EXPECT_EQ(map_disk(waiting, t, loop, DiskDomain::Circle, options, -1, true, &deferred).rows(), 0);
      ASSERT_TRUE(deferred.has_value());
      const double loose = deferred->l2_normalized;
      // The coarse chart measures about as the chart (the steep cup's 0.04 low).
      EXPECT_NEAR(loose, l2, depth > 3 ? 0.05 : 0.02);
      stopped_early += deferred->judge_at_coarse_size != nullptr;
      if (measured_again && deferred->judge_at_coarse_size) {
        const auto judge = std::move(deferred->judge_at_coarse_size);
        judge(*deferred);
        EXPECT_NE(deferred->l2_normalized, loose);
        EXPECT_NEAR(deferred->l2_normalized, loose, 0.01);
        EXPECT_GE(deferred->most_stretched, 0);
      }
      const std::optional<UVs> refined = deferred->refine(waiting, t);
      ASSERT_TRUE(refined.has_value());
      EXPECT_TRUE(*refined == uv);
      EXPECT_EQ(waiting.notes, at_once.notes);
      EXPECT_EQ(waiting.domain, at_once.domain);
    }
    EXPECT_EQ(at_once.domain, "conformal+relaxed");
    EXPECT_TRUE(check_injective(chart.mesh.triangles, uv, loop).injective());
  }
  EXPECT_GE(stopped_early, 4) << "the test needs coarse charts that stop relaxing early";
}

TEST(Coarsen, ChainedCutCopiesDoNotStopADiskGoingThroughACoarseChart) {
  // A disk's cut copies move apart freely (as at full size); the boundary band once handed
  // them to the relaxation as ties, and a copy of a copy made the whole unwrap fail.
  Chart chart = cup(0.3);
  const Topology t = build_topology(chart.mesh);
  const std::vector<int> loop = mesh_boundary_loops(t).front();
  chart.cut_copies = {{loop[0], loop[40]}, {loop[40], loop[80]}};  // a chain, as cut_to_disk can leave
  ChartOptions options;
  options.relax = true;
  options.coarse_chart_vertices = 3000;
  const UVs uv = map_disk(chart, t, loop, DiskDomain::Circle, options, -1);
  EXPECT_TRUE(check_injective(chart.mesh.triangles, uv, loop).injective());
  EXPECT_TRUE(std::any_of(chart.notes.begin(), chart.notes.end(), [](const std::string& n) {
    return n.rfind("relaxed as a coarse chart", 0) == 0;
  })) << "notes: " << [&] { std::string all; for (const auto& n : chart.notes) all += n + "; "; return all; }();
  EXPECT_LT(measure_distortion(chart.mesh, uv, false).l2_normalized, 1.02);
}

}  // namespace
}  // namespace paragraph::param::detail

TEST(EdgeLookup, AgreesWithTheSetWithAndWithoutItsVertexFilter) {
  // The filter only skips hashing edges with an end on no edge of the set: every answer must
  // be the set's own, for edges in it, edges sharing one end with it, and edges off it.
  using paragraph::param::detail::edge_key;
  const std::unordered_set<long long> edges = {edge_key(0, 1), edge_key(1, 2), edge_key(7, 3), edge_key(9, 8)};
  const paragraph::param::detail::EdgeLookup filtered(edges, 10), plain(edges, 10, false);
  for (int u = 0; u < 10; ++u)
    for (int v = 0; v < 10; ++v) {
      const bool in_set = edges.count(edge_key(u, v)) > 0;
      EXPECT_EQ(filtered.contains(u, v), in_set) << u << " " << v;
      EXPECT_EQ(plain.contains(u, v), in_set) << u << " " << v;
    }
  EXPECT_EQ(filtered.ends(), (std::vector<int>{0, 1, 2, 3, 7, 8, 9}));
}
