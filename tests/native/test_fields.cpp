// Tests of the mapping functions (native/include/paragraph/fields/fields.h) on shapes built here
// and on a real mesh from tests/data.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <numeric>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "paragraph/errors.h"
#include "paragraph/fields/fields.h"
#include "paragraph/mesh/io.h"
#include "paragraph/mesh/shapes.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/mesh/validate.h"

namespace paragraph::fields {
namespace {

// --- shapes -----------------------------------------------------------------------------------

// Unit icosphere: icosahedron subdivided `level` times, vertices projected on the sphere.
TriMesh icosphere(int level) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> p = {{-1, t, 0}, {1, t, 0},  {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t},  {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& v : p) v.normalize();
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      p.push_back((p[a] + p[b]).normalized());
      return mid[key] = static_cast<int>(p.size()) - 1;
    };
    std::vector<Eigen::Vector3i> g;
    for (const auto& tri : f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                c = midpoint(tri[2], tri[0]);
      g.push_back({tri[0], a, c});
      g.push_back({tri[1], b, a});
      g.push_back({tri[2], c, b});
      g.push_back({a, b, c});
    }
    f.swap(g);
  }
  TriMesh m;
  m.positions.resize(static_cast<int>(p.size()), 3);
  for (size_t i = 0; i < p.size(); ++i) m.positions.row(i) = p[i].transpose();
  m.triangles.resize(static_cast<int>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) m.triangles.row(i) = f[i].transpose();
  return m;
}

TriMesh scaled(TriMesh m, const Eigen::Vector3d& s, const Eigen::Vector3d& shift = {0, 0, 0}) {
  for (int v = 0; v < m.num_vertices(); ++v)
    m.positions.row(v) = (m.positions.row(v).transpose().cwiseProduct(s) + shift).transpose();
  return m;
}

// n x n vertex grid over [-1, 1]^2 in the z = 0 plane, normals +z.
TriMesh grid(int n) {
  TriMesh m;
  m.positions.resize(n * n, 3);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      m.positions.row(j * n + i) << -1.0 + 2.0 * i / (n - 1), -1.0 + 2.0 * j / (n - 1), 0.0;
  m.triangles.resize(2 * (n - 1) * (n - 1), 3);
  int f = 0;
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const int a = j * n + i, b = a + 1, c = a + n, d = c + 1;
      m.triangles.row(f++) << a, b, d;
      m.triangles.row(f++) << a, d, c;
    }
  return m;
}

TriMesh concatenated(const TriMesh& a, const TriMesh& b) {
  TriMesh m;
  m.positions.resize(a.num_vertices() + b.num_vertices(), 3);
  m.positions << a.positions, b.positions;
  m.triangles.resize(a.num_faces() + b.num_faces(), 3);
  m.triangles << a.triangles, (b.triangles.array() + a.num_vertices()).matrix();
  return m;
}

// Appends a vertex that no face references.
TriMesh with_unreferenced_vertex(TriMesh m, const Eigen::Vector3d& p) {
  m.positions.conservativeResize(m.num_vertices() + 1, 3);
  m.positions.row(m.num_vertices() - 1) = p.transpose();
  return m;
}

int argmax_coordinate(const TriMesh& m, int axis, double sign = 1.0) {
  int best = 0;
  for (int v = 1; v < m.num_vertices(); ++v)
    if (sign * m.positions(v, axis) > sign * m.positions(best, axis)) best = v;
  return best;
}

// --- height and distance ----------------------------------------------------------------------

TEST(HeightField, DefaultIsLongestAxisAndMatchesCoordinates) {
  const TriMesh m = with_unreferenced_vertex(scaled(icosphere(2), {1, 3, 2}), {50, 50, 50});
  const Eigen::VectorXd f = height_field(m);
  for (int v = 0; v + 1 < m.num_vertices(); ++v) EXPECT_DOUBLE_EQ(f[v], m.positions(v, 1));
  EXPECT_EQ(f[m.num_vertices() - 1], 0.0);  // unreferenced: 0, and not part of the bbox
}

TEST(HeightField, DirectionIsNormalized) {
  const TriMesh m = icosphere(1);
  HeightOptions o;
  o.direction = Eigen::Vector3d(2, 2, 0);
  const Eigen::VectorXd f = height_field(m, o);
  for (int v = 0; v < m.num_vertices(); ++v)
    EXPECT_NEAR(f[v], (m.positions(v, 0) + m.positions(v, 1)) / std::sqrt(2.0), 1e-12);
  o.direction = Eigen::Vector3d::Zero();
  EXPECT_THROW(height_field(m, o), InvalidInputError);
  o.direction = Eigen::Vector3d(std::nan(""), 0, 0);
  EXPECT_THROW(height_field(m, o), InvalidInputError);
}

TEST(DistanceField, DefaultCenterIsAreaBarycenter) {
  // A sphere of radius 2 around (1, 2, 3): the barycenter is its centre, so f is about 2.
  const TriMesh m = scaled(icosphere(3), {2, 2, 2}, {1, 2, 3});
  const Eigen::VectorXd f = distance_field(m);
  for (int v = 0; v < m.num_vertices(); ++v) EXPECT_NEAR(f[v], 2.0, 1e-6);
  DistanceOptions o;
  o.center = Eigen::Vector3d(1, 2, 5);  // the north pole of the sphere
  const Eigen::VectorXd g = distance_field(m, o);
  const int top = argmax_coordinate(m, 2);
  EXPECT_NEAR(g[top], 0.0, 1e-12);
  for (int v = 0; v < m.num_vertices(); ++v)
    EXPECT_NEAR(g[v], (m.positions.row(v) - o.center->transpose()).norm(), 1e-12);
}

TEST(DistanceField, AreaWeightingMatters) {
  // A fine grid on [-1, 1]^2 joined to nothing but with its vertices densely packed on the left:
  // a vertex average would move left, the area barycenter stays at the centre.
  TriMesh m = grid(21);
  for (int v = 0; v < m.num_vertices(); ++v) {
    const double x = m.positions(v, 0);
    m.positions(v, 0) = x < 0 ? -std::pow(-x, 0.3) : x;  // same square, vertices crowd the left
  }
  DistanceOptions o;
  const Eigen::VectorXd f = distance_field(m);
  o.center = Eigen::Vector3d::Zero();
  const Eigen::VectorXd g = distance_field(m, o);
  EXPECT_LT((f - g).cwiseAbs().maxCoeff(), 1e-9);
}

// --- heat geodesics ---------------------------------------------------------------------------

TEST(HeatGeodesic, SphereMatchesGreatCircleDistance) {
  const TriMesh m = icosphere(5);  // 10242 vertices
  const Topology t = build_topology(m);
  const int pole = argmax_coordinate(m, 2);
  const Eigen::Vector3d n = m.positions.row(pole).transpose();
  const Eigen::VectorXd d = geodesic_field(m, t, {pole});
  EXPECT_EQ(d[pole], 0.0);
  double err = 0.0, worst = 0.0;
  int count = 0;
  for (int v = 0; v < m.num_vertices(); ++v) {
    const double g = std::acos(std::clamp(n.dot(m.positions.row(v).transpose()), -1.0, 1.0));
    EXPECT_GE(d[v], 0.0);
    worst = std::max(worst, std::abs(d[v] - g));
    if (g > 0.1) {
      err += std::abs(d[v] - g) / g;
      ++count;
    }
  }
  err /= count;
  std::printf("sphere: mean relative error %.4f, max abs error %.4f\n", err, worst);
  EXPECT_LT(err, 0.05);
  EXPECT_LT(worst, 0.15);
  // Monotone away from the source: the mean distance over latitude bands increases.
  std::vector<double> band_sum(10, 0.0);
  std::vector<int> band_count(10, 0);
  for (int v = 0; v < m.num_vertices(); ++v) {
    const double g = std::acos(std::clamp(n.dot(m.positions.row(v).transpose()), -1.0, 1.0));
    const int b = std::min(9, static_cast<int>(g / M_PI * 10));
    band_sum[b] += d[v];
    ++band_count[b];
  }
  for (int b = 1; b < 10; ++b)
    EXPECT_GT(band_sum[b] / band_count[b], band_sum[b - 1] / band_count[b - 1]);
}

TEST(HeatGeodesic, FlatGridMatchesEuclideanDistance) {
  const TriMesh m = grid(61);
  const Topology t = build_topology(m);
  const int center = 30 * 61 + 30;
  const Eigen::VectorXd d = geodesic_field(m, t, {center});
  EXPECT_EQ(d[center], 0.0);
  double err = 0.0;
  int count = 0;
  for (int v = 0; v < m.num_vertices(); ++v) {
    const double e = m.positions.row(v).norm();
    if (e > 0.2) {
      err += std::abs(d[v] - e) / e;
      ++count;
    }
  }
  std::printf("grid: mean relative error %.4f\n", err / count);
  EXPECT_LT(err / count, 0.05);
  // Monotone along the row through the source.
  for (int i = 31; i < 61; ++i) EXPECT_GT(d[30 * 61 + i], d[30 * 61 + i - 1]);
  for (int i = 29; i >= 0; --i) EXPECT_GT(d[30 * 61 + i], d[30 * 61 + i + 1]);
}

TEST(HeatGeodesic, ComponentWithoutSourceIsInfinite) {
  const TriMesh a = icosphere(3);
  const TriMesh m = concatenated(a, scaled(a, {1, 1, 1}, {3, 0, 0}));
  const Topology t = build_topology(m);
  const HeatGeodesicSolver solver(m, t);
  const Eigen::VectorXd d = solver.distance({0});
  for (int v = 0; v < a.num_vertices(); ++v) {
    EXPECT_TRUE(std::isfinite(d[v]));
    EXPECT_LE(d[v], M_PI * 1.1);
  }
  for (int v = a.num_vertices(); v < m.num_vertices(); ++v) EXPECT_EQ(d[v], HUGE_VAL);
  // A source in each component: both finite, each zero at its own source, and the same field on
  // the first sphere as before.
  const Eigen::VectorXd e = solver.distance({0, a.num_vertices() + 5});
  EXPECT_TRUE(e.allFinite());
  EXPECT_EQ(e[a.num_vertices() + 5], 0.0);
  EXPECT_LT((e.head(a.num_vertices()) - d.head(a.num_vertices())).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(HeatGeodesic, UnreferencedVertexIsZeroAndHarmless) {
  const TriMesh a = icosphere(3);
  const TriMesh m = with_unreferenced_vertex(a, {7, 7, 7});
  const Eigen::VectorXd da = geodesic_field(a, build_topology(a), {3});
  const Eigen::VectorXd dm = geodesic_field(m, build_topology(m), {3});
  EXPECT_EQ(dm[m.num_vertices() - 1], 0.0);
  EXPECT_LT((dm.head(a.num_vertices()) - da).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_THROW(geodesic_field(m, build_topology(m), {m.num_vertices() - 1}), InvalidInputError);
}

TEST(HeatGeodesic, SeveralSourcesGiveTheNearest) {
  const TriMesh m = icosphere(4);
  const Topology t = build_topology(m);
  const HeatGeodesicSolver solver(m, t);
  const int north = argmax_coordinate(m, 2), south = argmax_coordinate(m, 2, -1.0);
  const Eigen::VectorXd dn = solver.distance({north}), ds = solver.distance({south});
  const Eigen::VectorXd both = solver.distance({north, south});
  EXPECT_EQ(both[north], 0.0);
  EXPECT_EQ(both[south], 0.0);
  EXPECT_LT((both - dn.cwiseMin(ds)).cwiseAbs().maxCoeff(), 0.1);
  // The equator is at about pi/2 from both poles.
  for (int v = 0; v < m.num_vertices(); ++v) {
    if (std::abs(m.positions(v, 2)) < 1e-9) {
      EXPECT_NEAR(both[v], M_PI / 2, 0.08);
    }
  }
}

TEST(HeatGeodesic, RejectsBadSources) {
  const TriMesh m = icosphere(1);
  const HeatGeodesicSolver solver(m, build_topology(m));
  EXPECT_THROW(solver.distance({}), InvalidInputError);
  EXPECT_THROW(solver.distance({-1}), InvalidInputError);
  EXPECT_THROW(solver.distance({m.num_vertices()}), InvalidInputError);
  HeatOptions bad;
  bad.time_scale = 0.0;
  EXPECT_THROW(HeatGeodesicSolver(m, build_topology(m), bad), InvalidInputError);
}

TEST(HeatGeodesic, MovedSolverKeepsWorking) {
  const TriMesh m = icosphere(2);
  HeatGeodesicSolver a(m, build_topology(m));
  const Eigen::VectorXd d0 = a.distance({0});
  HeatGeodesicSolver b(std::move(a));
  EXPECT_EQ((b.distance({0}) - d0).cwiseAbs().maxCoeff(), 0.0);
}

TEST(HeatGeodesic, FineSphereReachesTheAntipode) {
  const TriMesh m = icosphere(6);  // 81,920 faces
  const HeatGeodesicSolver solver(m, build_topology(m));
  const Eigen::VectorXd d = solver.distance({0});
  EXPECT_TRUE(d.allFinite());
  EXPECT_NEAR(d.maxCoeff(), M_PI, 0.05);
}

// --- sampling and integral geodesic -------------------------------------------------------------

TEST(FarthestPointSamples, SecondSampleIsAntipodal) {
  const TriMesh m = icosphere(4);
  const HeatGeodesicSolver solver(m, build_topology(m));
  const std::vector<int> s = farthest_point_samples(m, solver, 6, 0);
  ASSERT_EQ(s.size(), 6u);
  EXPECT_EQ(s[0], 0);
  EXPECT_LT(m.positions.row(s[0]).dot(m.positions.row(s[1])), -0.98);
  std::vector<int> sorted = s;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end());
  // Well spread: greedy sampling of six points on a sphere ends near an octahedron (pairwise
  // angles >= 90 degrees); the distance maximum is flat there, so allow 60 degrees.
  for (size_t i = 0; i < s.size(); ++i)
    for (size_t j = i + 1; j < s.size(); ++j)
      EXPECT_LT(m.positions.row(s[i]).dot(m.positions.row(s[j])), 0.5);
  EXPECT_EQ(farthest_point_samples(m, solver, 6, 0), s);  // deterministic
  EXPECT_THROW(farthest_point_samples(m, solver, 2, m.num_vertices()), InvalidInputError);
  EXPECT_TRUE(farthest_point_samples(m, solver, 0).empty());
}

TEST(FarthestPointSamples, DefaultStartIsFarthestFromBarycenter) {
  const TriMesh m = scaled(icosphere(3), {3, 1, 1});
  const HeatGeodesicSolver solver(m, build_topology(m));
  const std::vector<int> s = farthest_point_samples(m, solver, 2);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_NEAR(std::abs(m.positions(s[0], 0)), 3.0, 1e-9);
  EXPECT_NEAR(m.positions(s[1], 0), -m.positions(s[0], 0), 1e-9);  // then the other tip
}

TEST(IntegralGeodesic, ProtrusionsAreLarger) {
  const TriMesh m = scaled(icosphere(4), {3, 1, 1});
  const Topology t = build_topology(m);
  const Eigen::VectorXd f = integral_geodesic_field(m, t);
  ASSERT_TRUE(f.allFinite());
  EXPECT_NEAR(f.minCoeff(), 0.0, 1e-12);
  EXPECT_NEAR(f.maxCoeff(), 1.0, 1e-12);
  const int tip_a = argmax_coordinate(m, 0), tip_b = argmax_coordinate(m, 0, -1.0);
  double waist_max = 0.0;
  for (int v = 0; v < m.num_vertices(); ++v)
    if (std::abs(m.positions(v, 0)) < 0.2) waist_max = std::max(waist_max, f[v]);
  EXPECT_GT(f[tip_a], 0.9);
  EXPECT_GT(f[tip_b], 0.9);
  EXPECT_LT(waist_max, 0.2);
  // Increases from the waist to the tips along the long axis, on average.
  double near_sum = 0.0, far_sum = 0.0;
  int near_n = 0, far_n = 0;
  for (int v = 0; v < m.num_vertices(); ++v) {
    const double x = std::abs(m.positions(v, 0));
    if (x < 1.0) near_sum += f[v], ++near_n;
    if (x > 2.0) far_sum += f[v], ++far_n;
  }
  EXPECT_GT(far_sum / far_n, near_sum / near_n + 0.3);
}

TEST(IntegralGeodesic, NormalizedPerComponent) {
  const TriMesh a = scaled(icosphere(3), {2, 1, 1});
  const TriMesh m = with_unreferenced_vertex(
      concatenated(a, scaled(icosphere(3), {0.5, 0.5, 1.5}, {6, 0, 0})), {9, 9, 9});
  const Eigen::VectorXd f = integral_geodesic_field(m, build_topology(m));
  ASSERT_TRUE(f.allFinite());
  const int na = a.num_vertices(), nb = icosphere(3).num_vertices();
  EXPECT_NEAR(f.head(na).minCoeff(), 0.0, 1e-12);
  EXPECT_NEAR(f.head(na).maxCoeff(), 1.0, 1e-12);
  EXPECT_NEAR(f.segment(na, nb).minCoeff(), 0.0, 1e-12);
  EXPECT_NEAR(f.segment(na, nb).maxCoeff(), 1.0, 1e-12);
  EXPECT_EQ(f[m.num_vertices() - 1], 0.0);
  IntegralGeodesicOptions o;
  o.base_points = 0;
  EXPECT_THROW(integral_geodesic_field(m, build_topology(m), o), InvalidInputError);
}

// --- curvature extrema --------------------------------------------------------------------------

TEST(CurvatureExtrema, FoundAtTheTipsOfAnEllipsoid) {
  const TriMesh m = scaled(icosphere(4), {3, 1, 1});
  const Topology t = build_topology(m);
  std::vector<int> ext;
  const Eigen::VectorXd f = curvature_extrema_field(m, t, {}, &ext);
  ASSERT_GE(ext.size(), 2u);
  EXPECT_LE(ext.size(), 16u);
  // The two strongest are the two tips (Gaussian curvature 9 there, 1/9 at the waist).
  EXPECT_GT(std::abs(m.positions(ext[0], 0)), 2.9);
  EXPECT_GT(std::abs(m.positions(ext[1], 0)), 2.9);
  EXPECT_LT(m.positions(ext[0], 0) * m.positions(ext[1], 0), 0.0);
  for (int e : ext) EXPECT_EQ(f[e], 0.0);
  ASSERT_TRUE(f.allFinite());
  // Every extremum is in a high-curvature end: none at the waist, and the field peaks there.
  for (int e : ext) EXPECT_GT(std::abs(m.positions(e, 0)), 1.5);
  int top = 0;
  f.maxCoeff(&top);
  EXPECT_LT(std::abs(m.positions(top, 0)), 0.5);
}

TEST(CurvatureExtrema, SpikeTipAndOnePerComponent) {
  // A sphere with one vertex pulled out into a spike, next to a plain sphere.
  TriMesh s = icosphere(3);
  const int tip = argmax_coordinate(s, 2);
  s.positions.row(tip) *= 2.0;
  const TriMesh m = concatenated(s, scaled(icosphere(3), {1, 1, 1}, {5, 0, 0}));
  CurvatureExtremaOptions o;
  o.max_extrema = 1;
  std::vector<int> ext;
  const Eigen::VectorXd f = curvature_extrema_field(m, build_topology(m), o, &ext);
  ASSERT_EQ(ext.size(), 2u);  // one per component even with max_extrema = 1
  EXPECT_EQ(ext[0], tip);
  EXPECT_GE(ext[1], s.num_vertices());
  EXPECT_TRUE(f.allFinite());
  o.smoothing_rings = 0;
  EXPECT_THROW(curvature_extrema_field(m, build_topology(m), o), InvalidInputError);
}

// --- break_ties ---------------------------------------------------------------------------------

TEST(BreakTies, StrictOrderConsistentWithValueThenIndex) {
  Eigen::VectorXd f(8);
  f << 1.0, 1.0, 0.0, 1.0, 2.0, 0.0, -0.0, 1.0;
  const Eigen::VectorXd g = break_ties(f);
  std::vector<int> order(8);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return f[a] < f[b] || (f[a] == f[b] && a < b); });
  for (int k = 1; k < 8; ++k) EXPECT_LT(g[order[k - 1]], g[order[k]]);
  // Moved by at most a few ulps (a run of k ties moves by k - 1 steps).
  for (int v = 0; v < 8; ++v) {
    const double ulp = std::nextafter(std::abs(f[v]), 10.0) - std::abs(f[v]);
    EXPECT_LE(std::abs(g[v] - f[v]), 8 * ulp);
  }
  EXPECT_EQ(g[0], 1.0);  // the first of a run keeps its value
  EXPECT_EQ(g[4], 2.0);  // distinct values are untouched
}

TEST(BreakTies, DistinctValuesUnchangedAndFieldsStayClose) {
  const TriMesh m = icosphere(3);
  const Eigen::VectorXd h = height_field(m);  // many exact ties by symmetry
  const Eigen::VectorXd g = break_ties(h);
  EXPECT_LT((g - h).cwiseAbs().maxCoeff(), 1e-12);
  std::vector<int> order(m.num_vertices());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return h[a] < h[b] || (h[a] == h[b] && a < b); });
  for (size_t k = 1; k < order.size(); ++k) ASSERT_LT(g[order[k - 1]], g[order[k]]);
  Eigen::VectorXd d(3);
  d << 3.0, 1.0, 2.0;
  EXPECT_EQ(break_ties(d), d);
}

TEST(BreakTies, RejectsNaN) {
  Eigen::VectorXd f(3);
  f << 0.0, std::nan(""), 1.0;
  EXPECT_THROW(break_ties(f), InvalidInputError);
  f[1] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(break_ties(f), InvalidInputError);
}

// --- shapes with boundary and several components (paragraph/mesh/shapes.h) ----------------------

TEST(HeatGeodesic, DiskFromCentreIsTheRadius) {
  const TriMesh m = disk(30, 96);  // vertex 0 is the centre
  const Eigen::VectorXd d = geodesic_field(m, build_topology(m), {0});
  double err = 0.0;
  int count = 0;
  for (int v = 1; v < m.num_vertices(); ++v) {
    const double r = m.positions.row(v).norm();
    if (r > 0.2) {
      err += std::abs(d[v] - r) / r;
      ++count;
    }
  }
  std::printf("disk: mean relative error %.4f\n", err / count);
  EXPECT_LT(err / count, 0.05);
}

TEST(HeatGeodesic, OpenCylinderMatchesUnrolledDistance) {
  const int rings = 40, segments = 64;
  const TriMesh m = open_cylinder(rings, segments);  // vertex 0 at (1, 0, 0) on the z = 0 loop
  const Eigen::VectorXd d = geodesic_field(m, build_topology(m), {0});
  double err = 0.0;
  int count = 0;
  for (int v = 1; v < m.num_vertices(); ++v) {
    const double theta = std::abs(std::atan2(m.positions(v, 1), m.positions(v, 0)));
    const double g = std::hypot(theta, m.positions(v, 2));  // straight line on the unrolled strip
    if (g > 0.3) {
      err += std::abs(d[v] - g) / g;
      ++count;
    }
  }
  std::printf("open cylinder: mean relative error %.4f\n", err / count);
  EXPECT_LT(err / count, 0.05);
  // The vertex straight above on the far loop is at height 2.
  EXPECT_NEAR(d[rings * segments], 2.0, 0.1);
}

TEST(Fields, TwoSpheresFromShapes) {
  const TriMesh m = two_spheres();
  const Topology t = build_topology(m);
  const int half = m.num_vertices() / 2;
  const Eigen::VectorXd d = geodesic_field(m, t, {0});
  for (int v = 0; v < half; ++v) EXPECT_TRUE(std::isfinite(d[v]));
  for (int v = half; v < m.num_vertices(); ++v) EXPECT_EQ(d[v], HUGE_VAL);
  std::vector<int> ext;
  const Eigen::VectorXd c = curvature_extrema_field(m, t, {}, &ext);
  EXPECT_TRUE(c.allFinite());
  bool left = false, right = false;
  for (int e : ext) (e < half ? left : right) = true;
  EXPECT_TRUE(left && right);
  const Eigen::VectorXd ig = integral_geodesic_field(m, t);
  EXPECT_NEAR(ig.head(half).maxCoeff(), 1.0, 1e-12);
  EXPECT_NEAR(ig.tail(half).maxCoeff(), 1.0, 1e-12);
}

// --- a real mesh --------------------------------------------------------------------------------

#ifdef PARAGRAPH_TEST_DATA
TEST(RealMesh, EightAllFields) {
  const std::string path = std::string(PARAGRAPH_TEST_DATA) + "/eight.off";
  if (!std::ifstream(path)) GTEST_SKIP() << "no " << path;
  const ValidMesh valid = validate_mesh(read_mesh(path));
  const TriMesh& m = valid.mesh;
  const Topology& t = valid.topology;
  EXPECT_EQ(euler_characteristic(t), -2);  // genus 2
  const HeatGeodesicSolver solver(m, t);
  const Eigen::VectorXd d = solver.distance({0});
  ASSERT_TRUE(d.allFinite());
  EXPECT_EQ(d[0], 0.0);
  EXPECT_GE(d.minCoeff(), 0.0);
  // Geodesic distance is at least the straight-line distance (up to discretization error).
  const double diag = (m.positions.colwise().maxCoeff() - m.positions.colwise().minCoeff()).norm();
  for (int v = 0; v < m.num_vertices(); ++v)
    EXPECT_GE(d[v], (m.positions.row(v) - m.positions.row(0)).norm() - 0.03 * diag);
  const Eigen::VectorXd ig = integral_geodesic_field(m, t);
  ASSERT_TRUE(ig.allFinite());
  EXPECT_NEAR(ig.minCoeff(), 0.0, 1e-12);
  EXPECT_NEAR(ig.maxCoeff(), 1.0, 1e-12);
  std::vector<int> ext;
  const Eigen::VectorXd c = curvature_extrema_field(m, t, {}, &ext);
  ASSERT_FALSE(ext.empty());
  ASSERT_TRUE(c.allFinite());
  const Eigen::VectorXd b = break_ties(ig);
  EXPECT_LT((b - ig).cwiseAbs().maxCoeff(), 1e-12);
}
#endif

}  // namespace
}  // namespace paragraph::fields
