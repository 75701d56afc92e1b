// Free-boundary relaxation: the boundary barrier keeps a chart injective whose isometric
// flattening overlaps itself, and a developable tube relaxes to an isometry once the translation
// between its cut copies is free. A relaxation set up ahead on another thread is the same, and a
// start crowded beyond reach is kept as it is.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <thread>

#include "paragraph/errors.h"
#include "paragraph/mesh/shapes.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/param/barycentric.h"
#include "paragraph/param/charts.h"
#include "paragraph/param/metrics.h"
#include "paragraph/param/relax.h"
#include "paragraph/segment/segmentation.h"
#include "param/boundary_barrier.h"

using namespace paragraph;
using namespace paragraph::param;

namespace {

// One and a half turns of a ramp: the annulus 0.1 <= r <= 1 wound round a helix,
// z = 0.05 theta, theta in [0, 3 pi]. Nearly flat and too wide to bend, so its isometric
// flattening is nearly a planar annulus sector of one and a half turns, which overlaps itself:
// free of a barrier, the relaxation runs the ramp's two ends into each other (checked: with the
// barrier switched off this test fails).
TriMesh ramp(int nr, int nt) {
  TriMesh m;
  const double sweep = 3 * M_PI;
  m.positions.resize((nr + 1) * (nt + 1), 3);
  for (int i = 0; i <= nr; ++i)
    for (int j = 0; j <= nt; ++j) {
      const double r = 0.1 + 0.9 * i / nr, t = sweep * j / nt;
      m.positions.row(i * (nt + 1) + j) << r * std::cos(t), r * std::sin(t), 0.05 * t;
    }
  m.triangles.resize(2 * nr * nt, 3);
  int f = 0;
  for (int i = 0; i < nr; ++i)
    for (int j = 0; j < nt; ++j) {
      const int a = i * (nt + 1) + j, b = a + 1, c = a + nt + 2, d = a + nt + 1;
      m.triangles.row(f++) << a, b, c;
      m.triangles.row(f++) << a, c, d;
    }
  return m;
}

// Barycentric map with the boundary pinned on the unit circle by chord length.
UVs tutte_on_circle(const TriMesh& m, const std::vector<int>& loop) {
  const Topology t = build_topology(m);
  std::vector<double> s(loop.size() + 1, 0.0);
  for (size_t i = 0; i < loop.size(); ++i)
    s[i + 1] = s[i] + (m.positions.row(loop[(i + 1) % loop.size()]) - m.positions.row(loop[i])).norm();
  std::vector<int> fixed(m.num_vertices(), -1);
  UVs fixed_uv(static_cast<Eigen::Index>(loop.size()), 2);
  for (size_t i = 0; i < loop.size(); ++i) {
    const double a = 2 * M_PI * s[i] / s.back();
    fixed[loop[i]] = static_cast<int>(i);
    fixed_uv.row(i) << std::cos(a), std::sin(a);
  }
  return solve_barycentric(barycentric_weights(m, t, WeightKind::ShapePreserving), fixed, fixed_uv);
}

}  // namespace

TEST(Relax, BarrierKeepsAnOverlappingFlatteningInjective) {
  const TriMesh m = ramp(24, 120);
  const std::vector<int> loop = mesh_boundary_loops(build_topology(m)).front();
  const UVs start = tutte_on_circle(m, loop);
  ASSERT_TRUE(check_injective(m.triangles, start, loop).injective());
  const RelaxResult r = relax_chart(m, start, loop);
  EXPECT_FALSE(r.kept_initial);
  EXPECT_FALSE(r.stopped_by_overlap) << "the barrier let the boundary run into itself";
  const InjectivityReport report = check_injective(m.triangles, r.uv, loop);
  EXPECT_TRUE(report.injective()) << "flipped " << report.flipped << " degenerate " << report.degenerate
                                  << " simple " << report.boundary_simple;
  EXPECT_LT(r.energy_after, r.energy_before);
  const double before = measure_distortion(m, start, false).l2_normalized;
  const double after = measure_distortion(m, r.uv, false).l2_normalized;
  EXPECT_LT(after, 0.8 * before);
}

// A start more crowded than max_start_energy is handed back as it is, flagged, without a step;
// the same start below the limit is relaxed. Non-positive limits are refused.
TEST(Relax, AStartBeyondReachIsKeptAsItIs) {
  const TriMesh m = ramp(24, 120);
  const std::vector<int> loop = mesh_boundary_loops(build_topology(m)).front();
  const UVs start = tutte_on_circle(m, loop);
  const RelaxResult relaxed = relax_chart(m, start, loop);
  ASSERT_FALSE(relaxed.kept_initial);
  EXPECT_FALSE(relaxed.out_of_reach);
  ASSERT_GT(relaxed.energy_before, 4);
  RelaxOptions options;
  options.max_start_energy = 0.5 * relaxed.energy_before;
  const RelaxResult kept = relax_chart(m, start, loop, {}, options);
  EXPECT_TRUE(kept.out_of_reach);
  EXPECT_TRUE(kept.kept_initial);
  EXPECT_EQ(kept.iterations, 0);
  EXPECT_DOUBLE_EQ(kept.energy_before, relaxed.energy_before);
  EXPECT_TRUE(kept.uv == start);
  options.max_start_energy = 2 * relaxed.energy_before;
  const RelaxResult below = relax_chart(m, start, loop, {}, options);
  EXPECT_FALSE(below.out_of_reach);
  EXPECT_TRUE(below.uv == relaxed.uv);
  options.max_start_energy = 0;
  EXPECT_THROW(relax_chart(m, start, loop, {}, options), InvalidInputError);
}

// relax_energy is the relaxation's own measure of a start: the same as energy_before, 4 for a
// flat mesh's own (isometric) map at any scale, infinity once a triangle is flipped.
TEST(Relax, EnergyOfAStartIsTheRelaxationsOwn) {
  const TriMesh m = ramp(24, 120);
  const std::vector<int> loop = mesh_boundary_loops(build_topology(m)).front();
  const UVs start = tutte_on_circle(m, loop);
  const RelaxResult relaxed = relax_chart(m, start, loop);
  EXPECT_NEAR(relax_energy(m, start), relaxed.energy_before, 1e-9 * relaxed.energy_before);
  EXPECT_GT(relax_energy(m, start), 4.0);
  TriMesh flat = m;  // the start's own surface: its map is isometric
  flat.positions.leftCols(2) = start;
  flat.positions.col(2).setZero();
  const UVs own = start;
  EXPECT_NEAR(relax_energy(flat, own), 4.0, 1e-9);
  EXPECT_NEAR(relax_energy(flat, 0.01 * own), 4.0, 1e-9);
  UVs flipped = own;
  flipped.col(0) *= -1;
  EXPECT_EQ(relax_energy(flat, flipped), std::numeric_limits<double>::infinity());
  EXPECT_THROW(relax_energy(flat, own.topRows(3)), InvalidInputError);
}

// A setup prepared ahead (on another thread, as the coarse chart's is) gives the relaxation
// relax_chart makes on its own, bit for bit; one used before, one prepared for another mesh, or
// one with periodic pairs, is refused.
TEST(Relax, APreparedSetupGivesTheSameRelaxation) {
  const TriMesh m = ramp(24, 120);
  const std::vector<int> loop = mesh_boundary_loops(build_topology(m)).front();
  const UVs start = tutte_on_circle(m, loop);
  std::shared_ptr<RelaxSetup> setup;
  std::thread prepare([&]() { setup = prepare_relax(m); });
  prepare.join();
  const RelaxResult own = relax_chart(m, start, loop);
  const RelaxResult prepared = relax_chart(m, start, loop, {}, {}, {}, false, setup);
  ASSERT_FALSE(own.kept_initial);
  EXPECT_EQ(prepared.iterations, own.iterations);
  EXPECT_TRUE(prepared.uv == own.uv) << "max difference " << (prepared.uv - own.uv).cwiseAbs().maxCoeff();
  EXPECT_THROW(relax_chart(m, start, loop, {}, {}, {}, false, setup), InvalidInputError);  // used up
  const TriMesh other = ramp(20, 100);
  EXPECT_THROW(relax_chart(m, start, loop, {}, {}, {}, false, prepare_relax(other)), InvalidInputError);
  const std::vector<PeriodicPair> tie{{loop[0], loop[1], Eigen::Vector2d(0.1, 0)}};
  EXPECT_THROW(relax_chart(m, start, loop, tie, {}, {}, false, prepare_relax(m)), InvalidInputError);
}

TEST(Relax, ARelaxationStoppedLooselyGoesOnAsIfItHadNotStopped) {
  // Relaxation::run at ten times the tolerance stops in the slow tail with an injective map
  // between the start and the end; run again, it ends where relax_chart does, bit for bit. Also
  // from a prepared setup, which it holds until it is finished.
  const TriMesh m = ramp(24, 120);
  const std::vector<int> loop = mesh_boundary_loops(build_topology(m)).front();
  const UVs start = tutte_on_circle(m, loop);
  const RelaxOptions options;
  const RelaxResult whole = relax_chart(m, start, loop);
  ASSERT_FALSE(whole.kept_initial);
  for (const bool prepared : {false, true}) {
    SCOPED_TRACE(prepared ? "prepared setup" : "own setup");
    Relaxation relaxation(m, start, loop, {}, options, {}, false, prepared ? prepare_relax(m) : nullptr);
    const RelaxResult loose = relaxation.run(10 * options.tolerance);
    ASSERT_FALSE(relaxation.finished());
    ASSERT_FALSE(loose.kept_initial);
    EXPECT_FALSE(loose.stopped_by_overlap);
    EXPECT_LT(loose.iterations, whole.iterations);
    EXPECT_GT(loose.energy_after, whole.energy_after);
    EXPECT_LT(loose.energy_after, loose.energy_before);
    EXPECT_TRUE(check_injective(m.triangles, loose.uv, loop).injective());
    const RelaxResult rest = relaxation.run(0);  // at least the options' tolerance
    EXPECT_TRUE(relaxation.finished());
    EXPECT_EQ(rest.iterations, whole.iterations);
    EXPECT_EQ(rest.energy_after, whole.energy_after);
    EXPECT_TRUE(rest.uv == whole.uv) << "max difference " << (rest.uv - whole.uv).cwiseAbs().maxCoeff();
    const RelaxResult again = relaxation.run(0);  // finished: nothing moves
    EXPECT_TRUE(again.uv == rest.uv);
    EXPECT_EQ(again.iterations, rest.iterations);
  }
}

// At 40 x 24 the proxy is factorized; at 400 x 110 (44,110 vertices) it is solved by
// multigrid-preconditioned conjugate gradients, stopped early: both must reach the isometry.
class LongTube : public ::testing::TestWithParam<std::pair<int, int>> {};

TEST_P(LongTube, RelaxesToAnIsometry) {
  // Radius 1, length 10: the square's unit aspect is far from the tube's 2 pi : 10.
  const auto [rings, segments] = GetParam();
  TriMesh tube = open_cylinder(rings, segments);
  tube.positions.col(2) *= 5.0;
  SegmentOptions o;
  o.field.axis = Eigen::Vector3d(0, 0, 1);
  Segmentation seg = segment_mesh(tube, o);
  ASSERT_EQ(seg.primitives.size(), 1u);
  ASSERT_EQ(seg.primitives[0].type, PrimitiveType::Cylinder);
  const Topology topology = build_topology(seg.mesh);
  ChartOptions relaxed;
  relaxed.relax = true;
  const Chart fixed = parameterize_primitive(seg, topology, 0);
  const Chart free = parameterize_primitive(seg, topology, 0, relaxed);
  EXPECT_TRUE(free.injectivity.injective());
  EXPECT_GT(fixed.distortion.l2_normalized, 1.1);
  EXPECT_LT(free.distortion.l2_normalized, 1.01);
  // The strip still closes: every cut copy sits one and the same translation from its vertex.
  ASSERT_FALSE(free.cut_copies.empty());
  const Eigen::Vector2d shift = (free.uv.row(free.cut_copies[0].second) - free.uv.row(free.cut_copies[0].first)).transpose();
  for (const auto& [a, b] : free.cut_copies) {
    const Eigen::Vector2d d = (free.uv.row(b) - free.uv.row(a)).transpose();
    EXPECT_LT(std::min((d - shift).norm(), (d + shift).norm()), 1e-9 * shift.norm());
  }
  // A relaxed chart is in isometric units: the translation is the tube's circumference, the
  // perimeter of the 24-gon, which the fixed square's unit width is far from.
  const double perimeter = segments * 2 * std::sin(M_PI / segments);
  EXPECT_NEAR(shift.norm(), perimeter, 0.01 * perimeter);
}

INSTANTIATE_TEST_SUITE_P(Relax, LongTube, ::testing::Values(std::pair{40, 24}, std::pair{400, 110}));

TEST(Relax, ContactTestFindsEveryCrossing) {
  // Random moving quadrilaterals: the first time a vertex crosses a non-incident edge, found by
  // sampling the motion finely, is never before the contact test's answer. A turning edge
  // can sweep its line past a vertex outside the segment first and across it later; the
  // test must not stop at the first root.
  auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); };
  auto sampled_contact = [&](const UVs& uv, const UVs& du) {
    const int steps = 2000;
    std::vector<double> before(16, 0.0);
    for (int k = 0; k <= steps; ++k) {
      const double t = static_cast<double>(k) / steps;
      const UVs x = uv + t * du;
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
          if (i == j || (j + 1) % 4 == i) continue;
          const Eigen::Vector2d p = x.row(i).transpose(), a = x.row(j).transpose(), b = x.row((j + 1) % 4).transpose();
          const double o = cross(b - a, p - a);
          if (k > 0 && (before[4 * i + j] > 0) != (o > 0)) {
            const double s = (p - a).dot(b - a) / (b - a).squaredNorm();
            if (s >= 0 && s <= 1) return t;
          }
          before[4 * i + j] = o;
        }
    }
    return 2.0;
  };
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  const paragraph::param::detail::BoundaryBarrier barrier({0, 1, 2, 3}, std::vector<double>(4, 1e-3), 1.0);
  int checked = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    UVs uv(4, 2), du(4, 2);
    for (int i = 0; i < 4; ++i) {
      uv(i, 0) = u(rng);
      uv(i, 1) = u(rng);
      du(i, 0) = u(rng);
      du(i, 1) = u(rng);
    }
    double area = 0;
    for (int i = 0; i < 4; ++i) area += cross(uv.row(i).transpose(), uv.row((i + 1) % 4).transpose());
    if (area < 0.5) continue;  // a simple, positively turning start
    const double sampled = sampled_contact(uv, du);
    if (sampled > 1) continue;
    ++checked;
    EXPECT_LE(barrier.first_contact(uv, du, 1.0), sampled + 1e-3) << "trial " << trial;
  }
  EXPECT_GT(checked, 100);
}
