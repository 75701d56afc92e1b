// Tests of the conformal start (boundary-first flattening): planar and developable charts come
// out isometric (wrong turning angles or a wrong closure would bend them), a curved cap keeps
// its boundary lengths (the Dirichlet-to-Neumann flux is right, on the factorized and on the
// multigrid path), slit tips open flat, a polygon that crosses itself is blended with a circle's
// until simple, the interior solved with the Poisson solve's
// factorization is harmonic with the tips held, what is not a disk is refused, and the harmonic
// interior is the conformal one, with the barycentric one where it folds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "param/flatten.h"
#include "param/chart_detail.h"
#include "mesh_from_lists.h"
#include "paragraph/segment/segmentation.h"
#include "paragraph/mesh/io.h"
#include "paragraph/mesh/shapes.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/param/barycentric.h"
#include "paragraph/param/metrics.h"
#include "paragraph/param/relax.h"

namespace paragraph::param::detail {
namespace {

// An nx x ny grid of unit squares in the z = 0 plane, each split along a diagonal that
// alternates; cells where keep(i, j) is false are left out.
template <typename Keep>
TriMesh grid(int nx, int ny, Keep keep) {
  std::vector<int> index((nx + 1) * (ny + 1), -1);
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3i> faces;
  auto at = [&](int i, int j) {
    int& k = index[j * (nx + 1) + i];
    if (k < 0) {
      k = static_cast<int>(points.size());
      points.emplace_back(i, j, 0);
    }
    return k;
  };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      if (!keep(i, j)) continue;
      const int a = at(i, j), b = at(i + 1, j), c = at(i + 1, j + 1), d = at(i, j + 1);
      if ((i + j) % 2) {
        faces.emplace_back(a, b, c);
        faces.emplace_back(a, c, d);
      } else {
        faces.emplace_back(a, b, d);
        faces.emplace_back(b, c, d);
      }
    }
  return mesh_from_lists(points, faces);
}

std::vector<int> boundary(const TriMesh& m) {
  const auto loops = mesh_boundary_loops(build_topology(m));
  EXPECT_EQ(loops.size(), 1u);
  return loops.front();
}

FlattenResult flatten(const TriMesh& m, const std::vector<int>& loop, const std::vector<int>& tips = {}) {
  FlattenOptions options;
  options.tips = tips;
  return flatten_boundary_first(m, build_topology(m), loop, options);
}

// Largest relative change of a boundary edge's length from 3D to uv.
double boundary_length_change(const TriMesh& m, const UVs& uv, const std::vector<int>& loop) {
  double worst = 0;
  for (size_t i = 0; i < loop.size(); ++i) {
    const int a = loop[i], b = loop[(i + 1) % loop.size()];
    const double l3 = (m.positions.row(a) - m.positions.row(b)).norm(), l2 = (uv.row(a) - uv.row(b)).norm();
    worst = std::max(worst, std::abs(l2 / l3 - 1));
  }
  return worst;
}

TEST(Flatten, ANonConvexPlanarChartFlattensOntoItself) {
  // An L: two reflex corners' worth of turning to get right.
  const TriMesh l = grid(12, 12, [](int i, int j) { return i < 5 || j < 5; });
  std::vector<int> loop = boundary(l);
  for (bool reversed : {false, true}) {
    if (reversed) std::reverse(loop.begin(), loop.end());
    const FlattenResult r = flatten(l, loop);
    ASSERT_TRUE(r.uv) << r.refused;
    const DistortionReport d = measure_distortion(l, *r.uv, false);
    EXPECT_EQ(d.flipped, 0) << "reversed " << reversed;
    EXPECT_NEAR(d.l2_normalized, 1.0, 1e-9) << "reversed " << reversed;
    EXPECT_NEAR(d.linf_normalized, 1.0, 1e-9) << "reversed " << reversed;
    EXPECT_LT(boundary_length_change(l, *r.uv, loop), 1e-9);
  }
}

TEST(Flatten, ARolledStripUnrollsFlat) {
  // A 4 x 40 strip rolled into three quarters of a cylinder: developable, so the start is an
  // isometry, where the circle would squeeze it badly.
  TriMesh strip = grid(40, 4, [](int, int) { return true; });
  const double radius = 40 / (1.5 * M_PI);
  for (int v = 0; v < strip.num_vertices(); ++v) {
    const double x = strip.positions(v, 0);
    strip.positions(v, 0) = radius * std::cos(x / radius);
    strip.positions(v, 2) = radius * std::sin(x / radius);
  }
  const std::vector<int> loop = boundary(strip);
  const FlattenResult r = flatten(strip, loop);
  ASSERT_TRUE(r.uv) << r.refused;
  const DistortionReport d = measure_distortion(strip, *r.uv, false);
  EXPECT_NEAR(d.l2_normalized, 1.0, 1e-9);
  EXPECT_NEAR(d.linf_normalized, 1.0, 1e-9);

  std::vector<int> fixed(strip.num_vertices(), -1);
  UVs circle(loop.size(), 2);
  for (size_t i = 0; i < loop.size(); ++i) {
    fixed[loop[i]] = static_cast<int>(i);
    const double a = 2 * M_PI * static_cast<double>(i) / static_cast<double>(loop.size());
    circle.row(i) << std::cos(a), std::sin(a);
  }
  const UVs tutte = solve_barycentric(barycentric_weights(strip, build_topology(strip), WeightKind::ShapePreserving),
                                      fixed, circle);
  EXPECT_GT(measure_distortion(strip, tutte, false).l2_normalized, 1.5);
}

// The unit disk lifted onto a sphere of radius 1.5: positive curvature throughout, so the
// boundary must turn by the flux of the scale factor for the polygon to close.
TriMesh cap(int rings, int segments) {
  TriMesh m = disk(rings, segments);
  for (int v = 0; v < m.num_vertices(); ++v) {
    const double x = m.positions(v, 0), y = m.positions(v, 1);
    m.positions(v, 2) = std::sqrt(2.25 - x * x - y * y);
  }
  return m;
}

TEST(Flatten, ACurvedCapClosesKeepingItsBoundaryLengths) {
  // 1,600 unknowns are factorized, 42,000 go through the multigrid.
  for (const auto& [rings, segments] : {std::pair{40, 40}, std::pair{140, 300}}) {
    const TriMesh m = cap(rings, segments);
    const std::vector<int> loop = boundary(m);
    const FlattenResult r = flatten(m, loop);
    ASSERT_TRUE(r.uv) << r.refused;
    const DistortionReport d = measure_distortion(m, *r.uv, false);
    EXPECT_EQ(d.flipped, 0);
    EXPECT_EQ(d.degenerate, 0);
    // Without the boundary flux the polygon would be a loop turning by less than 2 pi, and
    // closing it would stretch its edges by tens of percent.
    EXPECT_LT(boundary_length_change(m, *r.uv, loop), 0.01) << rings << " rings";
    EXPECT_LT(d.angle_distortion, 1.01) << rings << " rings";  // conformal, up to the mesh
  }
}

// Slits a grid along x = column from its bottom side up to y = top: the vertices on the slit
// below its tip are copied for the cells right of it. Returns the tip.
int slit(TriMesh& m, double column, double top) {
  const int nv = m.num_vertices();
  int tip = -1;
  for (int v = 0; v < nv; ++v)
    if (m.positions(v, 0) == column && m.positions(v, 1) == top) tip = v;
  std::vector<int> copy_of(nv, -1);
  int added = 0;
  for (int v = 0; v < nv; ++v)
    if (m.positions(v, 0) == column && m.positions(v, 1) < top) copy_of[v] = nv + added++;
  m.positions.conservativeResize(nv + added, 3);
  for (int v = 0; v < nv; ++v)
    if (copy_of[v] >= 0) m.positions.row(copy_of[v]) = m.positions.row(v);
  for (int f = 0; f < m.num_faces(); ++f) {
    const double cx = (m.positions(m.triangles(f, 0), 0) + m.positions(m.triangles(f, 1), 0) + m.positions(m.triangles(f, 2), 0)) / 3;
    const double cy = (m.positions(m.triangles(f, 0), 1) + m.positions(m.triangles(f, 1), 1) + m.positions(m.triangles(f, 2), 1)) / 3;
    if (cx > column && cy < top)
      for (int c = 0; c < 3; ++c)
        if (copy_of[m.triangles(f, c)] >= 0) m.triangles(f, c) = copy_of[m.triangles(f, c)];
  }
  return tip;
}

TEST(Flatten, SlitTipsOpenFlat) {
  // A 10 x 10 square slit from the middle of its bottom side up to its centre.
  TriMesh m = grid(10, 10, [](int, int) { return true; });
  const int tip = slit(m, 5, 5);
  const std::vector<int> loop = boundary(m);
  ASSERT_EQ(loop.size(), 40u + 10u);

  // Kept as a slit, its two sides lie on each other: the conformal polygon crosses itself, and
  // the start's boundary turns partly as a circle's would, which opens the slit.
  const FlattenResult closed = flatten(m, loop);
  EXPECT_TRUE(closed.polygon_crossed);
  ASSERT_TRUE(closed.uv) << closed.refused;
  EXPECT_LT(closed.blend, 1);
  EXPECT_TRUE(check_injective(m.triangles, *closed.uv, loop).injective());
  const FlattenResult r = flatten(m, loop, {tip});
  ASSERT_TRUE(r.uv) << r.refused;
  EXPECT_EQ(measure_distortion(m, *r.uv, false).flipped, 0);
  double angle = 0;
  for (int f = 0; f < m.num_faces(); ++f)
    for (int c = 0; c < 3; ++c)
      if (m.triangles(f, c) == tip) {
        const Eigen::Vector2d p = r.uv->row(tip), a = r.uv->row(m.triangles(f, (c + 1) % 3)),
                              b = r.uv->row(m.triangles(f, (c + 2) % 3));
        const Eigen::Vector2d e1 = a - p, e2 = b - p;
        angle += std::atan2(std::abs(e1.x() * e2.y() - e1.y() * e2.x()), e1.dot(e2));
      }
  EXPECT_NEAR(angle, M_PI, 1e-6);
  EXPECT_FALSE(r.polygon_crossed);
  EXPECT_EQ(r.blend, 1);
}

TEST(Flatten, APolygonThatCrossesItselfIsBlendedWithACircleUntilSimple) {
  // A ruffled annulus z = 0.5 rho sin(3 psi), 1 <= rho <= 2, cut open along psi = 0: about 2.8 pi
  // around, so its conformal flattening winds past itself and the polygon crosses. The start then
  // turns partly as a circle would: simple, injective, and far nearer the chart's own shape than
  // the circle's barycentric map.
  const int nr = 8, na = 120;
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3i> faces;
  for (int j = 0; j <= na; ++j)
    for (int i = 0; i <= nr; ++i) {
      const double rho = 1 + double(i) / nr, psi = 2 * M_PI * j / na;
      points.emplace_back(rho * std::cos(psi), rho * std::sin(psi), 0.5 * rho * std::sin(3 * psi));
    }
  for (int j = 0; j < na; ++j)
    for (int i = 0; i < nr; ++i) {
      const int a = j * (nr + 1) + i, b = a + 1, c = a + nr + 2, d = a + nr + 1;
      faces.emplace_back(a, b, c);
      faces.emplace_back(a, c, d);
    }
  const TriMesh m = mesh_from_lists(points, faces);
  const std::vector<int> loop = boundary(m);
  const FlattenResult r = flatten(m, loop);
  EXPECT_TRUE(r.polygon_crossed);
  ASSERT_TRUE(r.uv) << r.refused;
  EXPECT_LT(r.blend, 1);
  EXPECT_GT(r.blend, 0);
  EXPECT_TRUE(check_injective(m.triangles, *r.uv, loop).injective());
  const Pinned circle = pin_on_circle(m, loop);
  const UVs on_circle = solve_barycentric(barycentric_weights(m, build_topology(m), WeightKind::ShapePreserving),
                                          circle.fixed, circle.uv);
  const double start = relax_energy(m, *r.uv), from_circle = relax_energy(m, on_circle);
  EXPECT_LT(start, 0.3 * from_circle) << start << " against the circle's " << from_circle;
}

TEST(Flatten, TheInteriorIsHarmonicWithTheSlitTipsHeldOnThePolygon) {
  // The tips are unknowns of the Poisson solve but held on the polygon by the interior map,
  // which reuses the Poisson solve's factorization: every interior vertex must still balance
  // its cotangent-weighted edges with the tips where the polygon put them. One, two and three
  // slits from the bottom of a 12 x 12 square.
  for (int slits = 1; slits <= 3; ++slits) {
    TriMesh m = grid(12, 12, [](int, int) { return true; });
    std::vector<int> tips;
    for (int s = 0; s < slits; ++s) tips.push_back(slit(m, 3 + 3 * s, 5 + s));
    const std::vector<int> loop = boundary(m);
    const FlattenResult r = flatten(m, loop, tips);
    ASSERT_TRUE(r.uv) << r.refused;
    ASSERT_FALSE(r.harmonic_folded);
    const UVs& uv = *r.uv;
    std::vector<Eigen::Vector2d> balance(m.num_vertices(), Eigen::Vector2d::Zero());
    for (int f = 0; f < m.num_faces(); ++f)
      for (int c = 0; c < 3; ++c) {
        const int o = m.triangles(f, c), i = m.triangles(f, (c + 1) % 3), j = m.triangles(f, (c + 2) % 3);
        const Eigen::Vector3d e1 = m.positions.row(i) - m.positions.row(o), e2 = m.positions.row(j) - m.positions.row(o);
        const double w = 0.5 * e1.dot(e2) / e1.cross(e2).norm();
        const Eigen::Vector2d d = (uv.row(j) - uv.row(i)).transpose();
        balance[i] += w * d;
        balance[j] -= w * d;
      }
    std::vector<char> on_loop(m.num_vertices(), 0);
    for (int v : loop) on_loop[v] = 1;
    double worst = 0;
    for (int v = 0; v < m.num_vertices(); ++v)
      if (!on_loop[v]) worst = std::max(worst, balance[v].norm());
    EXPECT_LT(worst, 1e-9) << slits << " slits";
    // And the tips are not where the interior alone would balance them (else this proves
    // nothing): their own sums are far from zero.
    for (int tip : tips) EXPECT_GT(balance[tip].norm(), 1e-3) << slits << " slits";
  }
}

TEST(Flatten, WhatIsNotADiskIsRefused) {
  const TriMesh tube = open_cylinder(4, 16);
  const auto loops = mesh_boundary_loops(build_topology(tube));
  ASSERT_EQ(loops.size(), 2u);
  const FlattenResult r = flatten(tube, loops.front());
  EXPECT_FALSE(r.uv);
  EXPECT_NE(r.refused.find("turns"), std::string::npos) << r.refused;
}

}  // namespace
TEST(Flatten, TheHarmonicInteriorComesFirstAndTheBarycentricOneWhereItFolds) {
  // On a curved cap the harmonic interior is the conformal map: closer to angle-preserving
  // than the barycentric one in the same polygon.
  {
    const TriMesh m = cap(40, 40);
    const std::vector<int> loop = boundary(m);
    FlattenOptions options;
    const FlattenResult harmonic = flatten_boundary_first(m, build_topology(m), loop, options);
    options.harmonic = false;
    const FlattenResult barycentric = flatten_boundary_first(m, build_topology(m), loop, options);
    ASSERT_TRUE(harmonic.uv && barycentric.uv);
    EXPECT_FALSE(harmonic.harmonic_folded);
    EXPECT_LT(measure_distortion(m, *harmonic.uv, false).angle_distortion,
              measure_distortion(m, *barycentric.uv, false).angle_distortion);
  }
  // The primitives of real meshes, cut to disks: where the harmonic interior folds the
  // barycentric one is the start, and each can succeed where the other folds.
  int folded_then_barycentric = 0, harmonic_only = 0, starts = 0, crossed = 0, blended = 0;
  for (const std::string file : {"decimated-knight.off", "camelhead.off", "horse_quad.holes.off", "fertility.off"}) {
    const Segmentation seg = segment_mesh(read_mesh(std::string(PARAGRAPH_TEST_DATA) + "/" + file));
    for (const Primitive& prim : seg.primitives) {
      Chart chart;
      Topology t = extract_faces(seg, seg.topology, prim.faces, {}, chart);
      if (genus_of(t, static_cast<int>(mesh_boundary_loops(t).size())) != 0) continue;
      t = cut_to_disk(chart, t, ChartOptions{}, true);
      const std::vector<int> loop = mesh_boundary_loops(t).front();
      FlattenOptions options;
      const FlattenResult first = flatten_boundary_first(chart.mesh, t, loop, options);
      options.harmonic = false;
      const FlattenResult barycentric = flatten_boundary_first(chart.mesh, t, loop, options);
      const std::string what = file + " primitive " + std::to_string(prim.id);
      EXPECT_FALSE(barycentric.harmonic_folded) << what;
      // The same polygon either way: the conformal one, or where that crosses itself, one whose
      // curvature is partly a circle's.
      EXPECT_EQ(first.polygon_crossed, barycentric.polygon_crossed) << what;
      EXPECT_EQ(first.blend, barycentric.blend) << what;
      if (first.polygon_crossed) {
        ++crossed;
        if (first.uv || first.harmonic_folded) EXPECT_LT(first.blend, 1) << what;
        blended += first.uv.has_value();
      } else {
        EXPECT_EQ(first.blend, 1) << what;
      }
      if (first.uv) {
        ++starts;
        EXPECT_TRUE(check_injective(chart.mesh.triangles, *first.uv, loop).injective()) << what;
      }
      if (first.harmonic_folded) {
        // The fallback is the barycentric start itself.
        ASSERT_EQ(first.uv.has_value(), barycentric.uv.has_value()) << what;
        if (first.uv) EXPECT_EQ(*first.uv, *barycentric.uv) << what;
        folded_then_barycentric += barycentric.uv.has_value();
      } else if (first.uv) {
        harmonic_only += !barycentric.uv;
      } else {
        // Refused before either interior was solved, for the polygon itself (with every blend):
        // alike either way.
        EXPECT_EQ(first.refused, "the boundary polygon is not simple") << what;
        EXPECT_TRUE(first.polygon_crossed) << what;
        EXPECT_FALSE(barycentric.uv) << what;
        EXPECT_EQ(first.refused, barycentric.refused) << what;
      }
    }
  }
  EXPECT_GE(starts, 20);
  EXPECT_GE(folded_then_barycentric, 1);
  EXPECT_GE(crossed, 1);
  EXPECT_GE(blended, 1);
  EXPECT_GE(harmonic_only, 1);
}

}  // namespace paragraph::param::detail
