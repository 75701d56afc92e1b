// Tests of barycentric maps: weight rows, linear reproduction, injectivity on convex
// boundaries, stretch reduction and solver failures.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "param/multigrid.h"
#include "paragraph/errors.h"
#include "paragraph/mesh/shapes.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/param/barycentric.h"
#include "paragraph/param/metrics.h"

namespace paragraph::param {
namespace {

constexpr double kPi = 3.14159265358979323846;
const WeightKind kAllKinds[] = {WeightKind::Uniform, WeightKind::ShapePreserving, WeightKind::MeanValue};

// --- Meshes built in code -------------------------------------------------------------------

// Unit disk bent onto a sphere cap of polar angle max_angle (normals outward, like the disk).
TriMesh sphere_cap(int rings, int segments, double max_angle) {
  TriMesh m = disk(rings, segments);
  for (int v = 0; v < m.num_vertices(); ++v) {
    const double x = m.positions(v, 0), y = m.positions(v, 1);
    const double rho = std::hypot(x, y), phi = std::atan2(y, x), t = rho * max_angle;
    m.positions.row(v) << std::sin(t) * std::cos(phi), std::sin(t) * std::sin(phi), std::cos(t);
  }
  return m;
}

// An n x n grid of the unit square, interior vertices jittered by up to 0.35 of the spacing,
// each quad split along a random diagonal. Faces counter-clockwise seen from +z.
TriMesh jittered_grid(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.35, 0.35);
  std::bernoulli_distribution flip(0.5);
  const double h = 1.0 / n;
  TriMesh m;
  m.positions.resize((n + 1) * (n + 1), 3);
  auto at = [&](int i, int j) { return j * (n + 1) + i; };
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      double x = i * h, y = j * h;
      if (i > 0 && i < n && j > 0 && j < n) {
        x += jitter(rng) * h;
        y += jitter(rng) * h;
      }
      m.positions.row(at(i, j)) << x, y, 0;
    }
  m.triangles.resize(2 * n * n, 3);
  int f = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = at(i, j), b = at(i + 1, j), c = at(i + 1, j + 1), d = at(i, j + 1);
      if (flip(rng)) {
        m.triangles.row(f++) << a, b, c;
        m.triangles.row(f++) << a, c, d;
      } else {
        m.triangles.row(f++) << a, b, d;
        m.triangles.row(f++) << b, c, d;
      }
    }
  return m;
}

// A single row of n quads (2n triangles), length n, height `height`: every vertex is on the
// boundary.
TriMesh thin_strip(int n, double height) {
  TriMesh m;
  m.positions.resize(2 * (n + 1), 3);
  for (int i = 0; i <= n; ++i) {
    m.positions.row(2 * i) << i, 0, 0;
    m.positions.row(2 * i + 1) << i, height, 0;
  }
  m.triangles.resize(2 * n, 3);
  for (int i = 0; i < n; ++i) {
    m.triangles.row(2 * i) << 2 * i, 2 * i + 2, 2 * i + 3;
    m.triangles.row(2 * i + 1) << 2 * i, 2 * i + 3, 2 * i + 1;
  }
  return m;
}

// A planar disk with needle triangles: some interior vertices pushed to within 1e-7 of a
// neighbour, and one moved almost onto the segment between two neighbours (a cap triangle).
TriMesh needle_disk() {
  TriMesh m = disk(6, 16);
  // Ring i (1-based), segment j: vertex 1 + (i-1)*16 + j.
  auto at = [](int i, int j) { return 1 + (i - 1) * 16 + j; };
  const Eigen::RowVector3d a = m.positions.row(at(3, 2)), b = m.positions.row(at(3, 3));
  m.positions.row(at(3, 2)) = b + 1e-7 * (a - b);  // needle: edge (3,2)-(3,3) of length ~4e-8
  const Eigen::RowVector3d c = m.positions.row(at(2, 8)), d = m.positions.row(at(4, 8));
  m.positions.row(at(3, 8)) = 0.5 * (c + d) + Eigen::RowVector3d(0, 1e-8, 0);  // nearly collinear
  const Eigen::RowVector3d e = m.positions.row(at(4, 12));
  m.positions.row(at(5, 12)) = e + Eigen::RowVector3d(1e-9, -1e-9, 0);
  return m;
}

// --- Helpers --------------------------------------------------------------------------------

std::vector<int> boundary_loop(const Topology& t) {
  const auto loops = mesh_boundary_loops(t);
  EXPECT_EQ(loops.size(), 1u);
  return loops.empty() ? std::vector<int>{} : loops.front();
}

// Boundary on the unit circle by chord length, in the loop's (counter-clockwise) order.
void pin_on_circle(const TriMesh& m, const Topology& t, std::vector<int>& fixed, UVs& fixed_uv) {
  const std::vector<int> loop = boundary_loop(t);
  const int n = static_cast<int>(loop.size());
  std::vector<double> s(n + 1, 0.0);
  for (int k = 0; k < n; ++k)
    s[k + 1] = s[k] + (m.positions.row(loop[(k + 1) % n]) - m.positions.row(loop[k])).norm();
  fixed.assign(m.num_vertices(), -1);
  fixed_uv.resize(n, 2);
  for (int k = 0; k < n; ++k) {
    const double a = 2 * kPi * s[k] / s[n];
    fixed_uv.row(k) << std::cos(a), std::sin(a);
    fixed[loop[k]] = k;
  }
}

// Boundary pinned at its own x, y.
void pin_in_place(const TriMesh& m, const Topology& t, std::vector<int>& fixed, UVs& fixed_uv) {
  const std::vector<int> loop = boundary_loop(t);
  fixed.assign(m.num_vertices(), -1);
  fixed_uv.resize(loop.size(), 2);
  for (size_t k = 0; k < loop.size(); ++k) {
    fixed_uv.row(k) << m.positions(loop[k], 0), m.positions(loop[k], 1);
    fixed[loop[k]] = static_cast<int>(k);
  }
}

// Triangles whose uv orientation is not strictly counter-clockwise.
int count_bad_triangles(const TriMesh& m, const UVs& uv) {
  int bad = 0;
  for (int f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector2d a = uv.row(m.triangles(f, 0)), b = uv.row(m.triangles(f, 1)),
                          c = uv.row(m.triangles(f, 2));
    const Eigen::Vector2d u = b - a, v = c - a;
    bad += !(u.x() * v.y() - u.y() * v.x() > 0);
  }
  return bad;
}

void expect_valid_rows(const WeightMatrix& w, const Topology& t, const char* name, WeightKind kind) {
  ASSERT_EQ(static_cast<int>(w.rows.size()), t.num_vertices);
  for (int i = 0; i < t.num_vertices; ++i) {
    if (t.vertex_halfedge[i] < 0) {
      EXPECT_TRUE(w.rows[i].empty());
      continue;
    }
    ASSERT_GE(w.rows[i].size(), 2u) << name << " " << to_string(kind) << " vertex " << i;
    double sum = 0;
    for (const auto& [j, wij] : w.rows[i]) {
      EXPECT_NE(j, i);
      EXPECT_TRUE(std::isfinite(wij)) << name << " " << to_string(kind) << " vertex " << i;
      EXPECT_GT(wij, 0.0) << name << " " << to_string(kind) << " vertex " << i << " neighbour " << j;
      sum += wij;
    }
    EXPECT_NEAR(sum, 1.0, 1e-12) << name << " " << to_string(kind) << " vertex " << i;
  }
}

// --- Weights --------------------------------------------------------------------------------

TEST(BarycentricWeights, RowsArePositiveAndSumToOneOnEveryMesh) {
  struct Case {
    const char* name;
    TriMesh mesh;
  };
  const Case cases[] = {{"disk", disk(5, 12)},
                        {"cap", sphere_cap(8, 24, 1.3)},
                        {"jittered", jittered_grid(12, 7)},
                        {"strip", thin_strip(10, 0.01)},
                        {"needles", needle_disk()},
                        {"sphere", uv_sphere(10, 16)}};
  for (const Case& c : cases) {
    const Topology t = build_topology(c.mesh);
    for (WeightKind kind : kAllKinds) expect_valid_rows(barycentric_weights(c.mesh, t, kind), t, c.name, kind);
  }
}

TEST(BarycentricWeights, NeighboursAreTheOneRing) {
  const TriMesh m = jittered_grid(6, 3);
  const Topology t = build_topology(m);
  std::vector<std::vector<int>> adjacent(m.num_vertices());
  for (int f = 0; f < m.num_faces(); ++f)
    for (int c = 0; c < 3; ++c) adjacent[m.triangles(f, c)].push_back(m.triangles(f, (c + 1) % 3));
  for (int f = 0; f < m.num_faces(); ++f)
    for (int c = 0; c < 3; ++c) adjacent[m.triangles(f, (c + 1) % 3)].push_back(m.triangles(f, c));
  for (auto& a : adjacent) {
    std::sort(a.begin(), a.end());
    a.erase(std::unique(a.begin(), a.end()), a.end());
  }
  for (WeightKind kind : kAllKinds) {
    const WeightMatrix w = barycentric_weights(m, t, kind);
    for (int i = 0; i < m.num_vertices(); ++i) {
      std::vector<int> got;
      for (const auto& e : w.rows[i]) got.push_back(e.first);
      std::sort(got.begin(), got.end());
      EXPECT_EQ(got, adjacent[i]) << to_string(kind) << " vertex " << i;
    }
  }
}

TEST(BarycentricWeights, UniformIsOneOverDegree) {
  const TriMesh m = sphere_cap(4, 10, 1.0);
  const Topology t = build_topology(m);
  const WeightMatrix w = barycentric_weights(m, t, WeightKind::Uniform);
  for (const auto& row : w.rows)
    for (const auto& e : row) EXPECT_NEAR(e.second, 1.0 / row.size(), 1e-15);
}

TEST(BarycentricWeights, OpenRingsGetLeastSquaresWeights) {
  const TriMesh m = sphere_cap(5, 14, 1.2);
  const Topology t = build_topology(m);
  const std::vector<int> loop = boundary_loop(t);
  for (WeightKind kind : {WeightKind::ShapePreserving, WeightKind::MeanValue}) {
    const WeightMatrix w = barycentric_weights(m, t, kind);
    for (int i : loop) {
      // w_ij * |x_j - x_i| is the same for every neighbour.
      std::vector<double> products;
      for (const auto& [j, wij] : w.rows[i]) products.push_back(wij * (m.positions.row(j) - m.positions.row(i)).norm());
      for (double p : products) EXPECT_NEAR(p, products.front(), 1e-12) << to_string(kind) << " vertex " << i;
    }
  }
}

TEST(BarycentricWeights, SymmetricRingGivesEqualWeights) {
  // The centre of a regular disk: every neighbour is equivalent, so every weight is 1/segments.
  const TriMesh m = disk(2, 9);
  const Topology t = build_topology(m);
  for (WeightKind kind : kAllKinds) {
    const WeightMatrix w = barycentric_weights(m, t, kind);
    ASSERT_EQ(w.rows[0].size(), 9u);
    for (const auto& e : w.rows[0]) EXPECT_NEAR(e.second, 1.0 / 9, 1e-12) << to_string(kind);
  }
}

TEST(BarycentricWeights, UnreferencedVertexHasEmptyRowAndDegenerateEdgesStayFinite) {
  TriMesh m = disk(3, 8);
  const int extra = m.num_vertices();
  m.positions.conservativeResize(extra + 1, 3);
  m.positions.row(extra) << 5, 5, 5;
  // Collapse an interior edge to zero length (two distinct vertices at the same point).
  m.positions.row(9) = m.positions.row(1);
  const Topology t = build_topology(m);
  for (WeightKind kind : kAllKinds) {
    const WeightMatrix w = barycentric_weights(m, t, kind);
    EXPECT_TRUE(w.rows[extra].empty());
    expect_valid_rows(w, t, "collapsed", kind);
  }
}

TEST(BarycentricWeights, NonManifoldVertexIsRejected) {
  const TriMesh m = pinched_cones();
  const Topology t = build_topology(m);
  EXPECT_THROW(barycentric_weights(m, t, WeightKind::MeanValue), InvalidInputError);
}

// --- Solve ----------------------------------------------------------------------------------

TEST(SolveBarycentric, ShapePreservingAndMeanValueReproducePlanarMeshes) {
  // The needle disk has a vertex 1.4e-9 from its neighbour: its system has a condition number
  // near 1e8, so exact weights still reproduce positions only to ~1e-9 there.
  const TriMesh meshes[] = {jittered_grid(15, 11), disk(7, 13), needle_disk()};
  const double tolerance[] = {1e-9, 1e-9, 1e-7};
  for (int c = 0; c < 3; ++c) {
    const TriMesh& m = meshes[c];
    const Topology t = build_topology(m);
    std::vector<int> fixed;
    UVs fixed_uv;
    pin_in_place(m, t, fixed, fixed_uv);
    for (WeightKind kind : {WeightKind::ShapePreserving, WeightKind::MeanValue}) {
      const UVs uv = solve_barycentric(barycentric_weights(m, t, kind), fixed, fixed_uv);
      double err = 0;
      for (int v = 0; v < m.num_vertices(); ++v)
        err = std::max(err, (uv.row(v) - m.positions.row(v).head<2>()).norm());
      EXPECT_LT(err, tolerance[c]) << to_string(kind) << " on mesh " << c;
    }
  }
  // Uniform weights move the interior of the jittered grid (they only reproduce regular grids).
  const TriMesh m = jittered_grid(15, 11);
  const Topology t = build_topology(m);
  std::vector<int> fixed;
  UVs fixed_uv;
  pin_in_place(m, t, fixed, fixed_uv);
  const UVs uv = solve_barycentric(barycentric_weights(m, t, WeightKind::Uniform), fixed, fixed_uv);
  double err = 0;
  for (int v = 0; v < m.num_vertices(); ++v) err = std::max(err, (uv.row(v) - m.positions.row(v).head<2>()).norm());
  EXPECT_GT(err, 1e-3);
}

TEST(SolveBarycentric, CircleBoundaryGivesNoFlippedTriangles) {
  const TriMesh meshes[] = {sphere_cap(12, 30, 1.4), jittered_grid(20, 5), needle_disk(), thin_strip(12, 0.05)};
  for (const TriMesh& m : meshes) {
    const Topology t = build_topology(m);
    std::vector<int> fixed;
    UVs fixed_uv;
    pin_on_circle(m, t, fixed, fixed_uv);
    for (WeightKind kind : kAllKinds) {
      const UVs uv = solve_barycentric(barycentric_weights(m, t, kind), fixed, fixed_uv);
      ASSERT_EQ(uv.rows(), m.num_vertices());
      EXPECT_TRUE(uv.allFinite());
      EXPECT_EQ(count_bad_triangles(m, uv), 0) << to_string(kind) << " on " << m.num_vertices() << " vertices";
      for (int v = 0; v < m.num_vertices(); ++v) {
        if (fixed[v] >= 0) {
          EXPECT_EQ(uv.row(v), fixed_uv.row(fixed[v]));
        }
        EXPECT_LE(uv.row(v).norm(), 1.0 + 1e-12);  // convex combinations stay inside the disk
      }
    }
  }
}

// From detail::kMultigridUnknowns (40,000) free vertices on, the system is solved by
// multigrid-preconditioned BiCGSTAB
// instead of the sparse LU: it must be as exact, and as injective.
TEST(SolveBarycentric, LargeChartsAreSolvedAsExactly) {
  // (A jittered grid this fine has non-convex quads split the wrong way: folded, so not a test.)
  const TriMesh grid = disk(210, 210);
  {
    const Topology t = build_topology(grid);
    std::vector<int> fixed;
    UVs fixed_uv;
    pin_in_place(grid, t, fixed, fixed_uv);
    ASSERT_GT(std::count(fixed.begin(), fixed.end(), -1), detail::kMultigridUnknowns);
    const UVs uv = solve_barycentric(barycentric_weights(grid, t, WeightKind::ShapePreserving), fixed, fixed_uv);
    double err = 0;
    for (int v = 0; v < grid.num_vertices(); ++v)
      err = std::max(err, (uv.row(v) - grid.positions.row(v).head<2>()).norm());
    EXPECT_LT(err, 1e-9);
  }
  const TriMesh cap = sphere_cap(210, 210, 1.4);
  const Topology t = build_topology(cap);
  std::vector<int> fixed;
  UVs fixed_uv;
  pin_on_circle(cap, t, fixed, fixed_uv);
  ASSERT_GT(std::count(fixed.begin(), fixed.end(), -1), detail::kMultigridUnknowns);
  for (WeightKind kind : kAllKinds) {
    const UVs uv = solve_barycentric(barycentric_weights(cap, t, kind), fixed, fixed_uv);
    EXPECT_EQ(count_bad_triangles(cap, uv), 0) << to_string(kind);
  }
}

TEST(SolveBarycentric, FreeVertexIsTheWeightedAverageOfItsNeighbours) {
  const TriMesh m = sphere_cap(6, 16, 1.1);
  const Topology t = build_topology(m);
  std::vector<int> fixed;
  UVs fixed_uv;
  pin_on_circle(m, t, fixed, fixed_uv);
  const WeightMatrix w = barycentric_weights(m, t, WeightKind::MeanValue);
  const UVs uv = solve_barycentric(w, fixed, fixed_uv);
  for (int i = 0; i < m.num_vertices(); ++i) {
    if (fixed[i] >= 0) continue;
    Eigen::RowVector2d avg = Eigen::RowVector2d::Zero();
    for (const auto& [j, wij] : w.rows[i]) avg += wij * uv.row(j);
    EXPECT_LT((avg - uv.row(i)).norm(), 1e-12);
  }
}

TEST(SolveBarycentric, NoFixedVertexIsSingular) {
  const TriMesh m = disk(3, 8);
  const Topology t = build_topology(m);
  const WeightMatrix w = barycentric_weights(m, t, WeightKind::ShapePreserving);
  EXPECT_THROW(solve_barycentric(w, std::vector<int>(m.num_vertices(), -1), UVs(0, 2)), SolverError);
}

TEST(SolveBarycentric, ComponentWithoutFixedVertexIsSingular) {
  const TriMesh m = two_spheres();
  const Topology t = build_topology(m);
  const WeightMatrix w = barycentric_weights(m, t, WeightKind::MeanValue);
  std::vector<int> fixed(m.num_vertices(), -1);
  UVs fixed_uv(3, 2);
  fixed_uv << 0, 0, 1, 0, 0, 1;
  fixed[0] = 0, fixed[1] = 1, fixed[2] = 2;  // all three on the first sphere
  EXPECT_THROW(solve_barycentric(w, fixed, fixed_uv), SolverError);
}

TEST(SolveBarycentric, IsolatedFreeVertexIsSingular) {
  TriMesh m = disk(2, 6);
  m.positions.conservativeResize(m.num_vertices() + 1, 3);
  m.positions.row(m.num_vertices() - 1) << 3, 3, 3;
  const Topology t = build_topology(m);
  std::vector<int> fixed;
  UVs fixed_uv;
  pin_on_circle(m, t, fixed, fixed_uv);
  const WeightMatrix w = barycentric_weights(m, t, WeightKind::Uniform);
  EXPECT_THROW(solve_barycentric(w, fixed, fixed_uv), SolverError);
  fixed.back() = 0;  // pinning it makes the system well posed
  EXPECT_NO_THROW(solve_barycentric(w, fixed, fixed_uv));
}

TEST(SolveBarycentric, BadInputIsRejected) {
  const TriMesh m = disk(3, 8);
  const Topology t = build_topology(m);
  const WeightMatrix w = barycentric_weights(m, t, WeightKind::Uniform);
  std::vector<int> fixed;
  UVs fixed_uv;
  pin_on_circle(m, t, fixed, fixed_uv);
  std::vector<int> short_fixed(fixed.begin(), fixed.end() - 1);
  EXPECT_THROW(solve_barycentric(w, short_fixed, fixed_uv), InvalidInputError);
  std::vector<int> out_of_range = fixed;
  out_of_range[m.num_vertices() - 1] = static_cast<int>(fixed_uv.rows());
  EXPECT_THROW(solve_barycentric(w, out_of_range, fixed_uv), InvalidInputError);
  UVs nan_uv = fixed_uv;
  nan_uv(0, 0) = std::nan("");
  EXPECT_THROW(solve_barycentric(w, fixed, nan_uv), InvalidInputError);
  WeightMatrix negative = w;
  negative.rows[0][0].second = -0.5;
  EXPECT_THROW(solve_barycentric(negative, fixed, fixed_uv), InvalidInputError);
}

// --- Stretch reduction ----------------------------------------------------------------------

TEST(ReduceStretch, LowersL2AndKeepsTheMapInjectiveOnASphereCap) {
  const TriMesh m = sphere_cap(12, 32, 1.45);
  const Topology t = build_topology(m);
  std::vector<int> fixed;
  UVs fixed_uv;
  pin_on_circle(m, t, fixed, fixed_uv);
  for (WeightKind kind : kAllKinds) {
    const WeightMatrix w = barycentric_weights(m, t, kind);
    const UVs start = solve_barycentric(w, fixed, fixed_uv);
    const DistortionReport before = measure_distortion(m, start, false);
    const StretchReductionResult r = reduce_stretch(m, w, fixed, fixed_uv);
    const DistortionReport after = measure_distortion(m, r.uv, false);
    ASSERT_FALSE(r.l2_per_iteration.empty());
    EXPECT_NEAR(r.l2_per_iteration.front(), before.l2, 1e-12 * before.l2);
    EXPECT_NEAR(r.l2_per_iteration.back(), after.l2, 1e-12 * after.l2);
    for (size_t k = 1; k < r.l2_per_iteration.size(); ++k)
      EXPECT_LT(r.l2_per_iteration[k], r.l2_per_iteration[k - 1]);
    EXPECT_LE(after.l2, before.l2) << to_string(kind);
    // A strongly curved cap has stretch to remove: at least one round is accepted.
    EXPECT_LT(after.l2, before.l2) << to_string(kind);
    EXPECT_EQ(after.flipped, 0);
    EXPECT_EQ(after.degenerate, 0);
    EXPECT_EQ(count_bad_triangles(m, r.uv), 0);
    for (int v = 0; v < m.num_vertices(); ++v)
      if (fixed[v] >= 0) {
        EXPECT_EQ(r.uv.row(v), fixed_uv.row(fixed[v]));
      }
  }
}

TEST(ReduceStretch, ZeroIterationsReturnsTheStartingMap) {
  const TriMesh m = sphere_cap(6, 16, 1.2);
  const Topology t = build_topology(m);
  std::vector<int> fixed;
  UVs fixed_uv;
  pin_on_circle(m, t, fixed, fixed_uv);
  const WeightMatrix w = barycentric_weights(m, t, WeightKind::ShapePreserving);
  StretchReductionOptions options;
  options.iterations = 0;
  const StretchReductionResult r = reduce_stretch(m, w, fixed, fixed_uv, options);
  EXPECT_EQ(r.l2_per_iteration.size(), 1u);
  EXPECT_LT((r.uv - solve_barycentric(w, fixed, fixed_uv)).cwiseAbs().maxCoeff(), 1e-14);
  options.iterations = -1;
  EXPECT_THROW(reduce_stretch(m, w, fixed, fixed_uv, options), InvalidInputError);
  EXPECT_THROW(reduce_stretch(m, WeightMatrix{}, fixed, fixed_uv), InvalidInputError);
}

}  // namespace
}  // namespace paragraph::param
