// Tests of the parameterization metrics and of chart packing: exact orientation, Sander's
// stretch, distortion reports, injectivity, atlas overlap and packing into the unit square.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include "paragraph/errors.h"
#include "paragraph/param/metrics.h"
#include "paragraph/param/pack.h"

namespace paragraph::param {
namespace {

using V2 = Eigen::Vector2d;
using V3 = Eigen::Vector3d;

// ------------------------------------------------------------------------------------------
// Exact reference: coordinates are integers times 2^ex (x) and 2^ey (y). The sign of the
// determinant does not change under positive scaling of x or y alone, so it is the sign of the
// integer determinant, computed exactly in 128 bits (|integers| < 2^60).
int64_t to_int(double v, int e) {
  const double s = std::ldexp(v, -e);
  EXPECT_EQ(s, std::floor(s)) << "reference needs integer coordinates";
  EXPECT_LT(std::abs(s), 0x1p60);
  return static_cast<int64_t>(s);
}
int reference_orient(const V2& a, const V2& b, const V2& c, int ex, int ey) {
  const __int128 ax = to_int(a.x(), ex), ay = to_int(a.y(), ey), bx = to_int(b.x(), ex),
                 by = to_int(b.y(), ey), cx = to_int(c.x(), ex), cy = to_int(c.y(), ey);
  const __int128 d = (ax - cx) * (by - cy) - (ay - cy) * (bx - cx);
  return d > 0 ? 1 : (d < 0 ? -1 : 0);
}
int naive_orient(const V2& a, const V2& b, const V2& c) {
  const double d = (a.x() - c.x()) * (b.y() - c.y()) - (a.y() - c.y()) * (b.x() - c.x());
  return d > 0 ? 1 : (d < 0 ? -1 : 0);
}

TEST(Orient2d, ClassicHalfGridAgainstExactReference) {
  // Shewchuk's example: points 0.5 + i*2^-53 against the line through (12,12) and (24,24).
  const V2 b(12, 12), c(24, 24);
  int naive_wrong = 0, positive = 0, negative = 0;
  for (int i = 0; i < 256; ++i) {
    for (int j = 0; j < 256; ++j) {
      const V2 a(0.5 + i * 0x1p-53, 0.5 + j * 0x1p-53);
      const int ref = reference_orient(a, b, c, -53, -53);
      ASSERT_EQ(orient2d(a, b, c), ref) << i << " " << j;
      EXPECT_EQ(orient2d(b, c, a), ref);
      EXPECT_EQ(orient2d(b, a, c), -ref);
      naive_wrong += naive_orient(a, b, c) != ref;
      positive += ref > 0;
      negative += ref < 0;
    }
  }
  EXPECT_GT(naive_wrong, 100);  // the data set really defeats plain floating point
  EXPECT_GT(positive, 0);
  EXPECT_GT(negative, 0);
}

TEST(Orient2d, LineOneThirdPerturbedByOneUlp) {
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int64_t> mant(0, (int64_t(1) << 52) - 1);
  int naive_wrong = 0, zeros = 0;
  for (int k = 0; k < 20000; ++k) {
    V2 p[3];
    for (auto& q : p) {
      const double x = 1.0 + mant(rng) * 0x1p-52;
      q = V2(x, x * (1.0 / 3.0));
    }
    const int which = k % 3, step = (k / 3) % 3 - 1;  // perturb one point by -1, 0 or +1 ulp
    if (step) p[which].y() = std::nextafter(p[which].y(), step > 0 ? 1.0 : 0.0);
    const int ref = reference_orient(p[0], p[1], p[2], -52, -54);
    ASSERT_EQ(orient2d(p[0], p[1], p[2]), ref) << k;
    naive_wrong += naive_orient(p[0], p[1], p[2]) != ref;
    zeros += ref == 0;
  }
  EXPECT_GT(naive_wrong, 0);
  EXPECT_LT(zeros, 20000);
}

TEST(Orient2d, NearlyCollinearIntegersAtEveryExponent) {
  // Exactly collinear integer points nudged by at most one unit, scaled by 2^ex in x and 2^ey in
  // y with exponents from the subnormal range to the overflow threshold: exercises the filter,
  // the expansion stage and the big-integer stage.
  std::mt19937_64 rng(11);
  std::uniform_int_distribution<int64_t> base(-(int64_t(1) << 40), int64_t(1) << 40), dir(-(1 << 20), 1 << 20),
      t(-(1 << 10), 1 << 10), nudge(-1, 1);
  std::uniform_int_distribution<int> ex(-1074, 970);
  int counts[3] = {0, 0, 0};
  for (int k = 0; k < 30000; ++k) {
    const int64_t Ax = base(rng), Ay = base(rng), Dx = dir(rng), Dy = dir(rng), t1 = t(rng), t2 = t(rng);
    const int64_t pts[3][2] = {{Ax, Ay}, {Ax + t1 * Dx, Ay + t1 * Dy}, {Ax + t2 * Dx + nudge(rng), Ay + t2 * Dy + nudge(rng)}};
    const int e1 = k % 4 == 0 ? ex(rng) : -1074 + int(rng() % 60), e2 = k % 4 == 1 ? ex(rng) : 970 - int(rng() % 60);
    const int ex_ = k % 2 ? e1 : e2, ey_ = k % 3 ? e2 : e1;  // mixes tiny and huge scales
    V2 p[3];
    for (int i = 0; i < 3; ++i) p[i] = V2(std::ldexp(double(pts[i][0]), ex_), std::ldexp(double(pts[i][1]), ey_));
    const int ref = reference_orient(p[0], p[1], p[2], ex_, ey_);
    ASSERT_EQ(orient2d(p[0], p[1], p[2]), ref) << k << " ex " << ex_ << " ey " << ey_;
    ASSERT_EQ(orient2d(p[2], p[0], p[1]), ref);
    ASSERT_EQ(orient2d(p[1], p[0], p[2]), -ref);
    ++counts[ref + 1];
  }
  EXPECT_GT(counts[0], 1000);
  EXPECT_GT(counts[1], 1000);
  EXPECT_GT(counts[2], 1000);
}

TEST(Orient2d, ExtremeMagnitudes) {
  const double M = std::numeric_limits<double>::max(), tiny = std::numeric_limits<double>::denorm_min();
  // Differences overflow to infinity.
  EXPECT_EQ(orient2d(V2(-M, -M), V2(M, -M), V2(M, M)), 1);
  EXPECT_EQ(orient2d(V2(-M, -M), V2(M, M), V2(M, -M)), -1);
  EXPECT_EQ(orient2d(V2(-M, -M), V2(0, 0), V2(M, M)), 0);
  // Products underflow to zero.
  EXPECT_EQ(naive_orient(V2(0, 0), V2(tiny, 0), V2(0, tiny)), 0);
  EXPECT_EQ(orient2d(V2(0, 0), V2(tiny, 0), V2(0, tiny)), 1);
  EXPECT_EQ(orient2d(V2(0, 0), V2(0, tiny), V2(tiny, 0)), -1);
  // Huge x against tiny y with cancellation: det = 3 * 2^-52 * 2^1022 * 2^-1074 * (...) > 0.
  const V2 a(3 * 0x1p1022, 0x1p-1074 * double(int64_t(1) << 52)), b(0x1p1023, 0x1p-1074 * double((int64_t(1) << 52) + 1));
  EXPECT_EQ(orient2d(a, b, V2(0, 0)), reference_orient(a, b, V2(0, 0), 1022, -1074));
  EXPECT_THROW(orient2d(V2(std::nan(""), 0), V2(1, 0), V2(0, 1)), InvalidInputError);
  // A shared corner is an exact zero without the expansion; an infinite coordinate shared by
  // two corners still is no coordinate at all.
  EXPECT_EQ(orient2d(V2(0.1, 0.7), V2(-3e300, 2e-300), V2(0.1, 0.7)), 0);
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(orient2d(V2(inf, 0), V2(1, 0), V2(inf, 1)), InvalidInputError);
}

// ------------------------------------------------------------------------------------------
// Shapes built in code.

// Flat (z = 0) grid over [x0, x0 + w] x [y0, y0 + h] with jittered interior vertices.
TriMesh flat_grid(int n, double x0 = 0, double y0 = 0, double w = 1, double h = 1, double jitter = 0.2) {
  TriMesh m;
  m.positions.resize((n + 1) * (n + 1), 3);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-jitter, jitter);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      double x = i, y = j;
      if (i > 0 && i < n && j > 0 && j < n) x += u(rng), y += u(rng);
      m.positions.row(j * (n + 1) + i) << x0 + w * x / n, y0 + h * y / n, 0;
    }
  m.triangles.resize(2 * n * n, 3);
  int f = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      m.triangles.row(f++) << a, b, d;
      m.triangles.row(f++) << a, d, c;
    }
  return m;
}

std::vector<int> grid_boundary(int n) {
  std::vector<int> loop;
  for (int i = 0; i < n; ++i) loop.push_back(i);
  for (int j = 0; j < n; ++j) loop.push_back(j * (n + 1) + n);
  for (int i = n; i > 0; --i) loop.push_back(n * (n + 1) + i);
  for (int j = n; j > 0; --j) loop.push_back(j * (n + 1));
  return loop;
}

template <class F>
UVs map_xy(const TriMesh& m, F&& f) {
  UVs uv(m.num_vertices(), 2);
  for (int v = 0; v < m.num_vertices(); ++v) uv.row(v) = f(V2(m.positions(v, 0), m.positions(v, 1))).transpose();
  return uv;
}

UVs to_corners(const TriMesh& m, const UVs& uv) {
  UVs c(3 * m.num_faces(), 2);
  for (int f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) c.row(3 * f + k) = uv.row(m.triangles(f, k));
  return c;
}

// ------------------------------------------------------------------------------------------

TEST(TriangleStretch, IdentityScaleAnisotropyDegenerate) {
  const V3 q1(0, 0, 0), q2(1, 0, 0), q3(0.3, 0.8, 0);
  const V2 p1(0, 0), p2(1, 0), p3(0.3, 0.8);
  TriangleStretch s = triangle_stretch(q1, q2, q3, p1, p2, p3);
  EXPECT_NEAR(s.l2, 1, 1e-14);
  EXPECT_NEAR(s.linf, 1, 1e-14);
  s = triangle_stretch(q1, q2, q3, 4 * p1, 4 * p2, 4 * p3);
  EXPECT_NEAR(s.l2, 0.25, 1e-14);
  EXPECT_NEAR(s.linf, 0.25, 1e-14);
  // uv = (2x, y): the Jacobian of uv -> 3D is diag(1/2, 1).
  auto st = [](const V2& p) { return V2(2 * p.x(), p.y()); };
  s = triangle_stretch(q1, q2, q3, st(p1), st(p2), st(p3));
  EXPECT_NEAR(s.l2, std::sqrt((0.25 + 1) / 2), 1e-14);
  EXPECT_NEAR(s.linf, 1, 1e-14);
  // Rotating the uv triangle changes nothing; a tilted 3D triangle is isometric to its unfolding.
  const Eigen::Rotation2Dd r(0.7);
  s = triangle_stretch(q1, q2, q3, r * p1, r * p2, r * p3);
  EXPECT_NEAR(s.l2, 1, 1e-14);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.4, V3(1, 2, 3).normalized()).toRotationMatrix();
  s = triangle_stretch(R * q1, R * q2, R * q3, p1, p2, p3);
  EXPECT_NEAR(s.l2, 1, 1e-14);
  EXPECT_NEAR(s.linf, 1, 1e-14);
  s = triangle_stretch(q1, q2, q3, p1, p2, 0.5 * (p1 + p2));
  EXPECT_TRUE(std::isinf(s.l2));
  EXPECT_TRUE(std::isinf(s.linf));
}

TEST(MeasureDistortion, FlatMeshByItsOwnCoordinatesIsIsometric) {
  const TriMesh m = flat_grid(12);
  const UVs uv = map_xy(m, [](const V2& p) { return p; });
  for (bool corners : {false, true}) {
    const DistortionReport r = measure_distortion(m, corners ? to_corners(m, uv) : uv, corners);
    EXPECT_NEAR(r.l2, 1, 1e-12);
    EXPECT_NEAR(r.linf, 1, 1e-12);
    EXPECT_NEAR(r.l2_normalized, 1, 1e-12);
    EXPECT_NEAR(r.linf_normalized, 1, 1e-12);
    EXPECT_NEAR(r.angle_distortion, 1, 1e-12);
    EXPECT_NEAR(r.area_distortion, 1, 1e-12);
    EXPECT_NEAR(r.area_3d, 1, 1e-12);
    EXPECT_NEAR(r.area_uv, 1, 1e-12);
    EXPECT_EQ(r.flipped, 0);
    EXPECT_EQ(r.degenerate, 0);
  }
}

TEST(MeasureDistortion, UniformScaleShearAndNonuniformArea) {
  const TriMesh m = flat_grid(10);
  DistortionReport r = measure_distortion(m, map_xy(m, [](const V2& p) { return V2(3 * p); }), false);
  EXPECT_NEAR(r.l2, 1.0 / 3, 1e-12);
  EXPECT_NEAR(r.l2_normalized, 1, 1e-12);
  EXPECT_NEAR(r.angle_distortion, 1, 1e-12);
  EXPECT_NEAR(r.area_distortion, 1, 1e-12);

  // A shear keeps area but not angles.
  r = measure_distortion(m, map_xy(m, [](const V2& p) { return V2(p.x() + 0.5 * p.y(), p.y()); }), false);
  EXPECT_GT(r.l2_normalized, 1.01);
  EXPECT_GT(r.linf_normalized, r.l2_normalized);
  EXPECT_GT(r.angle_distortion, 1.01);
  EXPECT_NEAR(r.area_distortion, 1, 1e-12);

  // x -> x^2 on [1,2]: areas vary across the chart, normalized area distortion > 1.
  const TriMesh m2 = flat_grid(10, 1, 0);
  r = measure_distortion(m2, map_xy(m2, [](const V2& p) { return V2(p.x() * p.x(), p.y()); }), false);
  EXPECT_GT(r.area_distortion, 1.05);
  EXPECT_GT(r.l2_normalized, 1.0);

  // The face subset: the left column of the grid, mapped isometrically there.
  std::vector<int> some = {0, 1, 20, 21};
  r = measure_distortion(m, map_xy(m, [](const V2& p) { return p; }), false, some);
  EXPECT_NEAR(r.l2_normalized, 1, 1e-12);
  EXPECT_LT(r.area_3d, 0.1);
}

TEST(MeasureDistortion, FlippedDegenerateAndInvalidInput) {
  const TriMesh m = flat_grid(6);
  DistortionReport r = measure_distortion(m, map_xy(m, [](const V2& p) { return V2(-p.x(), p.y()); }), false);
  EXPECT_EQ(r.flipped, m.num_faces());
  EXPECT_NEAR(r.l2_normalized, 1, 1e-12);  // a mirror is still an isometry
  r = measure_distortion(m, map_xy(m, [](const V2& p) { return V2(p.x(), 0); }), false);
  EXPECT_EQ(r.degenerate, m.num_faces());
  EXPECT_TRUE(std::isinf(r.l2));
  UVs bad = map_xy(m, [](const V2& p) { return p; });
  EXPECT_THROW(measure_distortion(m, bad, true), InvalidInputError);
  EXPECT_THROW(measure_distortion(m, bad, false, {m.num_faces()}), InvalidInputError);
  bad(3, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(measure_distortion(m, bad, false), InvalidInputError);
}

TEST(VertexStretch, AreaWeightedRmsOfIncidentTriangles) {
  TriMesh m = flat_grid(8);
  Eigen::VectorXd s = vertex_stretch(m, map_xy(m, [](const V2& p) { return V2(2 * p); }));
  for (int v = 0; v < m.num_vertices(); ++v) EXPECT_NEAR(s[v], 0.5, 1e-12);

  UVs uv = map_xy(m, [](const V2& p) { return p; });
  const int moved = 4 * 9 + 4;  // an interior vertex
  uv(moved, 0) += 0.03;
  s = vertex_stretch(m, uv);
  double num = 0, den = 0;
  for (int f = 0; f < m.num_faces(); ++f) {
    bool incident = false;
    for (int c = 0; c < 3; ++c) incident |= m.triangles(f, c) == moved;
    if (!incident) continue;
    V3 q[3];
    V2 p[3];
    for (int c = 0; c < 3; ++c) {
      q[c] = m.positions.row(m.triangles(f, c)).transpose();
      p[c] = uv.row(m.triangles(f, c)).transpose();
    }
    const double a = 0.5 * (q[1] - q[0]).cross(q[2] - q[0]).norm();
    const double l2 = triangle_stretch(q[0], q[1], q[2], p[0], p[1], p[2]).l2;
    num += l2 * l2 * a;
    den += a;
  }
  EXPECT_NEAR(s[moved], std::sqrt(num / den), 1e-12);
  EXPECT_GT(std::abs(s[moved] - 1), 1e-3);
  EXPECT_NEAR(s[0], 1, 1e-12);  // far corner unaffected
  EXPECT_THROW(vertex_stretch(m, UVs(3, 2)), InvalidInputError);
}

// ------------------------------------------------------------------------------------------

TEST(CheckInjective, GridIsInjectiveAndFoldsAreFound) {
  const int n = 8;
  const TriMesh m = flat_grid(n);
  UVs uv = map_xy(m, [](const V2& p) { return p; });
  const std::vector<int> loop = grid_boundary(n);
  InjectivityReport r = check_injective(m.triangles, uv, loop);
  EXPECT_TRUE(r.injective());
  EXPECT_TRUE(r.boundary_simple);

  UVs folded = uv;
  folded.row(4 * (n + 1) + 4) << 0.9, 0.9;  // interior vertex dragged out of its ring
  r = check_injective(m.triangles, folded, loop);
  EXPECT_GT(r.flipped, 0);
  EXPECT_FALSE(r.bad_faces.empty());
  EXPECT_FALSE(r.injective());
  EXPECT_TRUE(r.boundary_simple);

  UVs crossing = uv;
  crossing.row(3) << 0.4, 1.2;  // a bottom boundary vertex pushed past the top side
  r = check_injective(m.triangles, crossing, loop);
  EXPECT_FALSE(r.boundary_simple);
  EXPECT_FALSE(r.injective());
  EXPECT_THROW(check_injective(m.triangles, uv, {0, 1, 1000}), InvalidInputError);
}

UVs polygon(const std::vector<V2>& pts) {
  UVs uv(pts.size(), 2);
  for (size_t i = 0; i < pts.size(); ++i) uv.row(i) = pts[i].transpose();
  return uv;
}
std::vector<int> iota_loop(int n) {
  std::vector<int> l(n);
  for (int i = 0; i < n; ++i) l[i] = i;
  return l;
}

TEST(CheckInjective, BoundaryPolygonCases) {
  const Triangles none(0, 3);
  auto simple = [&](const std::vector<V2>& p) { return check_injective(none, polygon(p), iota_loop(int(p.size()))).boundary_simple; };
  EXPECT_TRUE(simple({{0, 0}, {1, 0}, {1, 1}, {0, 1}}));
  EXPECT_TRUE(simple({{0, 0}, {1, 0}, {0, 1}}));
  EXPECT_FALSE(simple({{0, 0}, {1, 1}, {1, 0}, {0, 1}}));              // bow tie
  EXPECT_FALSE(simple({{0, 0}, {2, 0}, {2, 2}, {1, 0}, {0, 2}}));      // vertex touching an edge
  EXPECT_FALSE(simple({{0, 0}, {2, 0}, {1, 0}, {1, 1}}));              // spike doubling back
  EXPECT_FALSE(simple({{0, 0}, {1, 0}, {1, 1}, {1, 1}, {0, 1}}));      // repeated point
  EXPECT_TRUE(simple({{0, 0}, {1, 0}, {2, 0}, {2, 1}, {0, 1}}));       // straight through a vertex is fine
  // A notch vertex within one ulp of the edge P-Q on the line y = x: exactly on it (adjacent
  // edges overlap), just inside (simple), just across (edges cross).
  const V2 P(0.5, 0.5), Q(24, 24), far(0, 40);
  const double ulp = 0x1p-49;  // spacing of doubles near 12
  EXPECT_FALSE(simple({P, Q, far, V2(12, 12)}));
  EXPECT_TRUE(simple({P, Q, far, V2(12 - ulp, 12)}));
  EXPECT_FALSE(simple({P, Q, far, V2(12 + ulp, 12)}));
  EXPECT_TRUE(simple({P, Q, far, V2(12, 12 + ulp)}));
  EXPECT_FALSE(simple({P, Q, far, V2(12, 12 - ulp)}));
}

TEST(CheckInjective, LargeCircleBoundary) {
  const int n = 100000;
  std::vector<V2> p(n);
  for (int i = 0; i < n; ++i) p[i] = V2(std::cos(2 * M_PI * i / n), std::sin(2 * M_PI * i / n));
  EXPECT_TRUE(check_injective(Triangles(0, 3), polygon(p), iota_loop(n)).boundary_simple);
  p[n / 3] = V2(0.5, -0.9);  // a spike across the disk and out through the far side
  EXPECT_FALSE(check_injective(Triangles(0, 3), polygon(p), iota_loop(n)).boundary_simple);
}

// ------------------------------------------------------------------------------------------

TEST(AtlasOverlaps, TouchingIsNotOverlapping) {
  // Two triangles sharing an edge, one touching at a vertex, one identical copy.
  UVs uv(12, 2);
  uv << 0, 0, 1, 0, 0, 1,   //
      1, 0, 1, 1, 0, 1,     // shares the edge (1,0)-(0,1)
      1, 1, 2, 1, 1, 2,     // touches at (1,1)
      0, 0, 0, 1, 1, 0;     // the first triangle again, clockwise
  std::vector<std::pair<int, int>> pairs;
  EXPECT_FALSE(atlas_overlaps(uv, {{0, 1}, {2}}, &pairs));
  EXPECT_TRUE(pairs.empty());
  EXPECT_TRUE(atlas_overlaps(uv, {{0, 1}, {2}, {3}}, &pairs));
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0], std::make_pair(0, 2));
  EXPECT_TRUE(atlas_overlaps(uv, {{0, 3}}));  // within one chart
  EXPECT_THROW(atlas_overlaps(uv, {{4}}), InvalidInputError);
}

// A disk as a fan of k triangles; corner uvs appended to `uv`, face ids returned.
std::vector<int> add_disk(std::vector<V2>& corners, int k, double radius, const V2& center) {
  std::vector<int> faces;
  for (int i = 0; i < k; ++i) {
    faces.push_back(int(corners.size() / 3));
    corners.push_back(center);
    corners.push_back(center + radius * V2(std::cos(2 * M_PI * i / k), std::sin(2 * M_PI * i / k)));
    corners.push_back(center + radius * V2(std::cos(2 * M_PI * (i + 1) / k), std::sin(2 * M_PI * (i + 1) / k)));
  }
  return faces;
}

// ------------------------------------------------------------------------------------------

struct PackedBox {
  V2 lo = V2::Constant(std::numeric_limits<double>::infinity()), hi = -V2::Constant(std::numeric_limits<double>::infinity());
};
std::vector<PackedBox> placed_boxes(const std::vector<UVs>& charts, const std::vector<ChartPlacement>& pl) {
  std::vector<PackedBox> boxes(charts.size());
  for (size_t i = 0; i < charts.size(); ++i)
    for (Eigen::Index j = 0; j < charts[i].rows(); ++j) {
      const V2 p = pl[i].apply(charts[i].row(j).transpose());
      boxes[i].lo = boxes[i].lo.cwiseMin(p);
      boxes[i].hi = boxes[i].hi.cwiseMax(p);
    }
  return boxes;
}
void expect_valid_packing(const std::vector<UVs>& charts, const std::vector<ChartPlacement>& pl, double margin) {
  ASSERT_EQ(pl.size(), charts.size());
  const std::vector<PackedBox> b = placed_boxes(charts, pl);
  const double tol = 1e-12;
  std::vector<int> used;
  for (size_t i = 0; i < b.size(); ++i) {
    if (charts[i].rows() == 0) continue;
    used.push_back(int(i));
    EXPECT_GE(b[i].lo.minCoeff(), margin - tol) << i;
    EXPECT_LE(b[i].hi.maxCoeff(), 1 - margin + tol) << i;
    EXPECT_NEAR(pl[i].rotation.determinant(), 1, 1e-12);
    EXPECT_TRUE((pl[i].rotation * pl[i].rotation.transpose()).isIdentity(1e-12));
  }
  int bad = 0;
  for (size_t a = 0; a < used.size(); ++a)
    for (size_t c = a + 1; c < used.size(); ++c) {
      const PackedBox &p = b[used[a]], &q = b[used[c]];
      const double gap = std::max({q.lo.x() - p.hi.x(), p.lo.x() - q.hi.x(), q.lo.y() - p.hi.y(), p.lo.y() - q.hi.y()});
      bad += gap < margin - tol;
    }
  EXPECT_EQ(bad, 0);
}

UVs rectangle_points(double w, double h, double angle, const V2& shift, int per_side = 5) {
  UVs uv(4 * per_side, 2);
  const Eigen::Rotation2Dd r(angle);
  int k = 0;
  for (int i = 0; i < per_side; ++i) {
    const double t = double(i) / per_side;
    for (const V2& p : {V2(t * w, 0), V2(w, t * h), V2(w - t * w, h), V2(0, h - t * h)}) uv.row(k++) = (r * p + shift).transpose();
  }
  return uv;
}

TEST(PackCharts, EqualAreaChartsGetEqualSize) {
  std::vector<UVs> charts = {rectangle_points(1, 1, 0, V2(0, 0)), rectangle_points(5, 5, 0, V2(3, -7))};
  const auto pl = pack_charts(charts, {2.0, 2.0});
  expect_valid_packing(charts, pl, 0.005);
  const auto b = placed_boxes(charts, pl);
  EXPECT_NEAR((b[0].hi - b[0].lo).x(), (b[1].hi - b[1].lo).x(), 1e-12);
  EXPECT_NEAR((b[0].hi - b[0].lo).y(), (b[1].hi - b[1].lo).y(), 1e-12);
  EXPECT_NEAR(pl[0].scale / pl[1].scale, 5, 1e-12);
}

TEST(PackCharts, RelativeScalesAndRotation) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.2, 3), ang(0, M_PI);
  std::vector<UVs> charts;
  std::vector<double> area3d, hull;
  for (int i = 0; i < 60; ++i) {
    const double w = u(rng), h = u(rng);
    charts.push_back(rectangle_points(w, h, ang(rng), V2(u(rng), u(rng))));
    hull.push_back(w * h);
    area3d.push_back(u(rng));
  }
  for (bool rotate : {true, false}) {
    PackOptions opt;
    opt.rotate = rotate;
    opt.margin = 0.01;
    const auto pl = pack_charts(charts, area3d, opt);
    expect_valid_packing(charts, pl, 0.01);
    for (int i = 1; i < 60; ++i)
      EXPECT_NEAR(pl[i].scale / pl[0].scale, std::sqrt(area3d[i] / hull[i]) / std::sqrt(area3d[0] / hull[0]), 1e-9);
    if (rotate) {
      // Rotated to the minimum-area box: the box is the rectangle itself, and landscape.
      const auto b = placed_boxes(charts, pl);
      for (int i = 0; i < 60; ++i) {
        const V2 d = b[i].hi - b[i].lo;
        EXPECT_NEAR(d.x() * d.y(), pl[i].scale * pl[i].scale * hull[i], 1e-9 * d.x() * d.y()) << i;
        EXPECT_GE(d.x(), d.y() - 1e-12);
      }
    }
  }
}

// A regular 1024-gon among 20k points inside it, some a hair inside its edges: the hull that
// the rotation comes from keeps every one of its vertices (most lie just outside the octagon of
// extreme points that screens the rest), so the box is the square on the polygon's apothem.
TEST(PackCharts, TheHullOfManyPointsKeepsEveryVertex) {
  constexpr int kSides = 1024;
  const double tilt = 0.3;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(0, 1);
  UVs uv(kSides + 20000, 2);
  for (int i = 0; i < kSides; ++i) {
    const double a = tilt + 2 * M_PI * i / kSides;
    uv.row(i) << 5 + std::cos(a), -2 + std::sin(a);
  }
  for (int i = 0; i < 20000; ++i) {
    // A point on a random edge, pulled towards the centre by a relative 1e-15 to 1.
    const int e = static_cast<int>(unit(rng) * kSides) % kSides;
    const V2 a = uv.row(e).transpose(), b = uv.row((e + 1) % kSides).transpose(), centre(5, -2);
    const V2 on_edge = a + unit(rng) * (b - a);
    const double pull = std::pow(10.0, -15 * unit(rng));
    uv.row(kSides + i) = (on_edge + pull * (centre - on_edge)).transpose();
  }
  const auto pl = pack_charts({uv}, {1.0});
  const auto b = placed_boxes({uv}, pl);
  const V2 d = b[0].hi - b[0].lo;
  const double apothem = std::cos(M_PI / kSides);
  EXPECT_NEAR(d.x() / pl[0].scale, 2 * apothem, 1e-12);
  EXPECT_NEAR(d.y() / pl[0].scale, 2 * apothem, 1e-12);
}

TEST(PackCharts, UsesTheSquareReasonably) {
  std::vector<UVs> charts(100, rectangle_points(1, 1, 0, V2(0, 0)));
  const auto pl = pack_charts(charts, std::vector<double>(100, 1.0), {0.002, true});
  expect_valid_packing(charts, pl, 0.002);
  double used = 0;
  for (const auto& b : placed_boxes(charts, pl)) used += (b.hi - b.lo).prod();
  EXPECT_GT(used, 0.8);  // a 10 x 10 grid of squares fills ~96% of the atlas
}

TEST(PackCharts, DegenerateChartsAndInvalidInput) {
  UVs point(1, 2), segment(2, 2), collinear(3, 2);
  point << 0.3, 0.3;
  segment << 0, 0, 2, 1;
  collinear << 0, 0, 1, 1, 2, 2;
  std::vector<UVs> charts = {rectangle_points(1, 2, 0.3, V2(0, 0)), point, segment, UVs(0, 2), collinear,
                             rectangle_points(1, 1, 0, V2(0, 0))};
  const std::vector<double> area = {1.0, 0.0, 0.5, 0.0, 1.0, 0.0};
  const auto pl = pack_charts(charts, area);
  expect_valid_packing(charts, pl, 0.005);
  for (const auto& p : pl) {
    EXPECT_TRUE(std::isfinite(p.scale));
    EXPECT_GT(p.scale, 0);
    EXPECT_TRUE(p.offset.allFinite());
  }
  const auto only_points = pack_charts({point, point, point}, {0.0, 0.0, 0.0});
  expect_valid_packing({point, point, point}, only_points, 0.005);
  EXPECT_TRUE(pack_charts({}, {}).empty());
  EXPECT_THROW(pack_charts(charts, {1.0}), InvalidInputError);
  EXPECT_THROW(pack_charts({point}, {-1.0}), InvalidInputError);
  EXPECT_THROW(pack_charts({point}, {1.0}, {0.6, true}), InvalidInputError);
}

TEST(PackCharts, PackedDisksDoNotOverlapAndStackedOnesDo) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(0.1, 4);
  const int n = 40;
  std::vector<std::vector<V2>> disk_corners(n);
  std::vector<std::vector<int>> local_faces(n);
  std::vector<UVs> charts;
  std::vector<double> area3d;
  for (int i = 0; i < n; ++i) {
    local_faces[i] = add_disk(disk_corners[i], 24, u(rng), V2(u(rng), u(rng)));
    charts.push_back(polygon(disk_corners[i]));
    area3d.push_back(u(rng));
  }
  const auto pl = pack_charts(charts, area3d);
  expect_valid_packing(charts, pl, 0.005);
  auto atlas = [&](const std::vector<ChartPlacement>& placement, std::vector<std::vector<int>>& faces) {
    std::vector<V2> all;
    faces.assign(n, {});
    for (int i = 0; i < n; ++i)
      for (size_t c = 0; c < disk_corners[i].size(); ++c) {
        if (c % 3 == 0) faces[i].push_back(int(all.size() / 3));
        all.push_back(placement[i].apply(disk_corners[i][c]));
      }
    return polygon(all);
  };
  std::vector<std::vector<int>> faces;
  UVs uv = atlas(pl, faces);
  std::vector<std::pair<int, int>> pairs;
  EXPECT_FALSE(atlas_overlaps(uv, faces, &pairs));
  EXPECT_TRUE(pairs.empty());

  // Chart 7 put on top of chart 3.
  auto stacked = pl;
  const V2 center3 = pl[3].apply(charts[3].row(0).transpose());
  stacked[7].offset += center3 - stacked[7].apply(charts[7].row(0).transpose());
  uv = atlas(stacked, faces);
  EXPECT_TRUE(atlas_overlaps(uv, faces, &pairs));
  EXPECT_NE(std::find(pairs.begin(), pairs.end(), std::make_pair(3, 7)), pairs.end());
  for (const auto& pr : pairs) EXPECT_TRUE(pr.first == 7 || pr.second == 7);  // may also cover 3's neighbours
  EXPECT_TRUE(std::is_sorted(pairs.begin(), pairs.end()));
  EXPECT_EQ(std::adjacent_find(pairs.begin(), pairs.end()), pairs.end());
  EXPECT_TRUE(atlas_overlaps(uv, faces));

  // Chart 5 folds over itself: one fan triangle's outer corners mirrored through the center.
  uv = atlas(pl, faces);
  const int f = faces[5][0];
  const V2 center = uv.row(3 * f).transpose();
  for (int c = 1; c < 3; ++c) uv.row(3 * f + c) = (2 * center - V2(uv.row(3 * f + c).transpose())).transpose();
  EXPECT_TRUE(atlas_overlaps(uv, faces, &pairs));
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0], std::make_pair(5, 5));
}

TEST(PackCharts, ThousandChartsMillionPoints) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u(0.05, 2);
  std::vector<UVs> charts;
  std::vector<double> area3d;
  for (int i = 0; i < 1000; ++i) {
    const int k = 1000;
    UVs c(k, 2);
    const double rx = u(rng), ry = u(rng);
    for (int j = 0; j < k; ++j) c.row(j) << rx * std::cos(2 * M_PI * j / k), ry * std::sin(2 * M_PI * j / k);
    charts.push_back(std::move(c));
    area3d.push_back(u(rng));
  }
  const auto pl = pack_charts(charts, area3d, {0.001, true});
  expect_valid_packing(charts, pl, 0.001);
}

}  // namespace
}  // namespace paragraph::param
