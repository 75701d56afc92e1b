// Stress regressions for the parameterization guarantees: option sweeps, fields, boundary
// modes, synthetic genus-g surfaces, rotated and noisy inputs. Every chart must be injective
// (also re-checked against every boundary loop and for self-overlap), the packed atlas must be
// flip-free, degenerate-free, overlap-free and inside [0,1]^2, cover every face once, keep
// polygons whole, and cylinder cuts must close: fixed square charts with the copies at equal v
// and u exactly 1 apart, rectangles at one common width, relaxed charts by one translation.
#include <gtest/gtest.h>

#include <algorithm>

#include <cmath>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "paragraph/errors.h"
#include "paragraph/mesh/io.h"
#include "paragraph/mesh/shapes.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/param/charts.h"
#include "paragraph/segment/segmentation.h"

using namespace paragraph;
using namespace paragraph::param;

namespace {

TriMesh load(const std::string& name) { return read_mesh(std::string(PARAGRAPH_TEST_DATA) + "/" + name); }

std::string describe(const AtlasOptions& o) {
  std::ostringstream s;
  s << to_string(o.chart.weights) << " disk=" << to_string(o.chart.disk) << " cyl=" << to_string(o.chart.cylinder)
    << " relax=" << o.chart.relax << " reduce=" << o.chart.reduce_stretch << " charts=" << to_string(o.layout)
    << " threshold=" << o.stretch_threshold;
  return s.str();
}

// All the guarantees of one chart, checked independently of Chart::injectivity where possible.
void expect_chart_valid(const Chart& c, const std::string& what) {
  const std::string tag = what + ": chart of primitive " + std::to_string(c.primitive) + " (" + chart_kind(c) + ", " +
                          c.domain + ")";
  EXPECT_TRUE(c.injectivity.injective()) << tag << " flipped " << c.injectivity.flipped << " degenerate "
                                         << c.injectivity.degenerate << " simple " << c.injectivity.boundary_simple;
  ASSERT_TRUE(c.uv.allFinite()) << tag;
  const bool annulus = c.domain.rfind("annulus", 0) == 0;
  const auto loops = mesh_boundary_loops(build_topology(c.mesh));
  EXPECT_EQ(loops.size(), annulus ? 2u : 1u) << tag;
  for (const auto& loop : loops) EXPECT_TRUE(check_injective(c.mesh.triangles, c.uv, loop).injective()) << tag;
  UVs corner(3 * c.mesh.num_faces(), 2);
  std::vector<int> faces(c.mesh.num_faces());
  for (int f = 0; f < c.mesh.num_faces(); ++f) {
    faces[f] = f;
    for (int k = 0; k < 3; ++k) corner.row(3 * f + k) = c.uv.row(c.mesh.triangles(f, k));
  }
  EXPECT_FALSE(atlas_overlaps(corner, {faces})) << tag << ": chart overlaps itself";

  // A disk grown from a cylinder (charts of last resort, grow_disks.h) has no cut.
  const bool grown = std::any_of(c.notes.begin(), c.notes.end(),
                                 [](const std::string& n) { return n.rfind("a disk grown from primitive", 0) == 0; });
  if (c.primitive < 0 || c.type != PrimitiveType::Cylinder || annulus || grown) return;
  ASSERT_EQ(c.cuts.size(), 1u) << tag;
  ASSERT_EQ(c.cut_copies.size(), c.cuts.front().size()) << tag;
  if (c.domain.find("+relaxed") == std::string::npos) {
    // Fixed boundary: both copies pinned at one height, on the two vertical sides.
    const double width = std::abs(c.uv(c.cut_copies[0].first, 0) - c.uv(c.cut_copies[0].second, 0));
    if (c.domain == "square") {
      EXPECT_EQ(width, 1.0) << tag;
    }
    for (const auto& [a, b] : c.cut_copies) {
      EXPECT_EQ(c.uv(a, 1), c.uv(b, 1)) << tag << " copies " << a << ", " << b;
      EXPECT_EQ(std::abs(c.uv(a, 0) - c.uv(b, 0)), width) << tag << " copies " << a << ", " << b;
    }
  } else {
    const Eigen::Vector2d shift = (c.uv.row(c.cut_copies[0].second) - c.uv.row(c.cut_copies[0].first)).transpose();
    EXPECT_GT(shift.norm(), 0.0) << tag;
    for (const auto& [a, b] : c.cut_copies) {
      const Eigen::Vector2d d = (c.uv.row(b) - c.uv.row(a)).transpose();
      EXPECT_LE(std::min((d - shift).norm(), (d + shift).norm()), 1e-9 * shift.norm()) << tag;
    }
  }
}

void expect_atlas_valid(const Segmentation& seg, const Atlas& atlas, const std::string& what) {
  const int nf = seg.mesh.num_faces();
  ASSERT_EQ(atlas.corner_uv.rows(), 3 * nf) << what;
  ASSERT_TRUE(atlas.corner_uv.allFinite()) << what;
  EXPECT_EQ(atlas.total.flipped, 0) << what;
  EXPECT_EQ(atlas.total.degenerate, 0) << what;
  EXPECT_GE(atlas.corner_uv.minCoeff(), 0.0) << what;
  EXPECT_LE(atlas.corner_uv.maxCoeff(), 1.0) << what;
  std::vector<std::vector<int>> chart_faces;
  for (const Chart& c : atlas.charts) chart_faces.push_back(c.face_source);
  EXPECT_FALSE(atlas_overlaps(atlas.corner_uv, chart_faces)) << what;
  std::vector<int> covered(nf, 0);
  for (const Chart& c : atlas.charts)
    for (int f : c.face_source) {
      ASSERT_TRUE(f >= 0 && f < nf) << what;
      ++covered[f];
    }
  for (int f = 0; f < nf; ++f) ASSERT_EQ(covered[f], 1) << what << " face " << f;
  if (seg.mesh.polygon_ids.size()) {
    std::map<std::pair<int, int>, Eigen::Vector2d> uv_of;
    for (int f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) {
        const auto key = std::make_pair(seg.mesh.polygon_ids[f], seg.mesh.triangles(f, k));
        const Eigen::Vector2d uv = atlas.corner_uv.row(3 * f + k).transpose();
        auto [it, inserted] = uv_of.emplace(key, uv);
        if (!inserted) {
          ASSERT_EQ(it->second, uv) << what << ": polygon " << key.first << " split in uv";
        }
      }
  }
  for (const Chart& c : atlas.charts) expect_chart_valid(c, what);
}

// Segments once, then builds and checks an atlas per option set (each on a copy of the
// segmentation, since adaptive splits change it).
void run(const TriMesh& mesh, const SegmentOptions& so, const std::vector<AtlasOptions>& all, const std::string& name) {
  Segmentation seg;
  try {
    seg = segment_mesh(mesh, so);
  } catch (const std::exception& e) {
    FAIL() << name << ": segment_mesh threw " << e.what();
  }
  for (const AtlasOptions& o : all) {
    const std::string what = name + " [" + describe(o) + "]";
    Segmentation copy = seg;
    Atlas atlas;
    try {
      atlas = build_atlas(copy, o);
    } catch (const std::exception& e) {
      ADD_FAILURE() << what << ": build_atlas threw " << e.what();
      continue;
    }
    expect_atlas_valid(copy, atlas, what);
    if (o.stretch_threshold > 0) {
      const auto problems = check_segmentation(copy);
      EXPECT_TRUE(problems.empty()) << what << ": " << (problems.empty() ? "" : problems.front());
    }
  }
}

AtlasOptions options(WeightKind w, DiskDomain d, CylinderDomain c, bool relax, bool reduce = false,
                     ChartLayout layout = ChartLayout::Primitives, double threshold = 0) {
  AtlasOptions o;
  o.chart.weights = w;
  o.chart.disk = d;
  o.chart.cylinder = c;
  o.chart.relax = relax;
  o.chart.reduce_stretch = reduce;
  o.layout = layout;
  o.stretch_threshold = threshold;
  return o;
}

SegmentOptions field(FieldKind kind, int levels, BoundaryMode mode = BoundaryMode::AlongEdges) {
  SegmentOptions so;
  so.field.kind = kind;
  so.levels = levels;
  so.boundary = mode;
  return so;
}

const WeightKind kWeights[] = {WeightKind::Uniform, WeightKind::ShapePreserving, WeightKind::MeanValue};
const DiskDomain kDisks[] = {DiskDomain::Circle, DiskDomain::Square};
const CylinderDomain kCylinders[] = {CylinderDomain::Square, CylinderDomain::Rectangle, CylinderDomain::Annulus};

}  // namespace

// Every combination of weights, disk, cylinder and relaxation, with stretch reduction,
// per-component and auto layouts and adaptive splits on top, on the genus-2 eight in both
// boundary modes.
TEST(ParamStress, FullOptionSweepOnEight) {
  const TriMesh eight = load("eight.off");
  for (BoundaryMode mode : {BoundaryMode::AlongEdges, BoundaryMode::Exact}) {
    std::vector<AtlasOptions> all;
    for (WeightKind w : kWeights)
      for (DiskDomain d : kDisks)
        for (CylinderDomain c : kCylinders)
          for (bool relax : {false, true}) {
            if (mode == BoundaryMode::Exact && w != WeightKind::MeanValue) continue;
            all.push_back(options(w, d, c, relax));
          }
    for (bool relax : {false, true}) {
      all.push_back(options(WeightKind::MeanValue, DiskDomain::Square, CylinderDomain::Square, relax, true,
                            ChartLayout::Components));
      all.push_back(options(WeightKind::Uniform, DiskDomain::Circle, CylinderDomain::Rectangle, relax, false,
                            ChartLayout::Components));
      all.push_back(options(WeightKind::ShapePreserving, DiskDomain::Square, CylinderDomain::Rectangle, relax, true));
      all.push_back(options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, relax, false,
                            ChartLayout::Primitives, 1.2));
      all.push_back(options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, relax, false,
                            ChartLayout::Auto, 1.1));
    }
    all.push_back(options(WeightKind::Uniform, DiskDomain::Square, CylinderDomain::Annulus, false, true,
                          ChartLayout::Primitives, 1.2));
    run(eight, field(FieldKind::Height, 16, mode), all,
        std::string("eight.off height 16 ") + (mode == BoundaryMode::Exact ? "exact" : "edges"));
  }
}

// Quads stay whole in uv under every cylinder domain, stretch reduction, adaptive splits and
// per-component and auto layouts.
TEST(ParamStress, QuadMeshKeepsPolygonsWholeUnderEveryOption) {
  const TriMesh horse = load("horse_quad.obj");
  std::vector<AtlasOptions> all;
  for (CylinderDomain c : kCylinders)
    for (bool relax : {false, true}) all.push_back(options(WeightKind::ShapePreserving, DiskDomain::Circle, c, relax));
  all.push_back(options(WeightKind::MeanValue, DiskDomain::Square, CylinderDomain::Rectangle, false, true));
  all.push_back(options(WeightKind::Uniform, DiskDomain::Circle, CylinderDomain::Square, true, false,
                        ChartLayout::Primitives, 1.2));
  all.push_back(options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, true, false,
                        ChartLayout::Components));
  all.push_back(options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, true, false,
                        ChartLayout::Auto, 1.1));
  run(horse, field(FieldKind::Height, 16), all, "horse_quad height 16");
  run(horse, field(FieldKind::Geodesic, 8),
      {options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, false)}, "horse_quad geodesic 8");
  run(horse, field(FieldKind::IntegralGeodesic, 48),
      {options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, true)}, "horse_quad igeo 48");
}

// Every field at every level in both boundary modes, fixed and relaxed (fixed only for the
// finer exact segmentations, to keep the run short).
TEST(ParamStress, EveryFieldLevelAndBoundaryMode) {
  const TriMesh mesh = load("eight.hole.off");
  const AtlasOptions relaxed = options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, true);
  const AtlasOptions fixed = options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, false);
  for (FieldKind kind : {FieldKind::Height, FieldKind::Distance, FieldKind::Geodesic, FieldKind::IntegralGeodesic,
                         FieldKind::CurvatureExtrema})
    for (int levels : {2, 8, 16, 48})
      for (BoundaryMode mode : {BoundaryMode::AlongEdges, BoundaryMode::Exact})
        run(mesh, field(kind, levels, mode),
            mode == BoundaryMode::Exact && levels >= 8 ? std::vector<AtlasOptions>{fixed}
                                                       : std::vector<AtlasOptions>{relaxed, fixed},
            std::string("eight.hole ") + to_string(kind) + " " + std::to_string(levels) +
                (mode == BoundaryMode::Exact ? " exact" : " edges"));
}

// Relaxed up to genus 3, fixed boundary for all five.
TEST(ParamStress, GenusSurfacesOneToFive) {
  const std::vector<AtlasOptions> both = {
      options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, true),
      options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, false)};
  for (int g = 1; g <= 5; ++g)
    run(genus_surface(g, 16), SegmentOptions{}, g <= 3 ? both : std::vector<AtlasOptions>{both.back()},
        "genus_surface(" + std::to_string(g) + ", 16)");
  run(genus_surface(3, 16), field(FieldKind::Geodesic, 8, BoundaryMode::Exact),
      {options(WeightKind::MeanValue, DiskDomain::Circle, CylinderDomain::Rectangle, true)}, "genus_surface(3, 16) geodesic exact");
}

TEST(ParamStress, SubdividedTori) {
  for (int level = 0; level <= 3; ++level) {
    std::vector<AtlasOptions> all = {options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, true)};
    if (level <= 2) {
      all.push_back(options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, false));
      all.push_back(options(WeightKind::Uniform, DiskDomain::Square, CylinderDomain::Rectangle, false));
    }
    run(subdivided_torus(level), SegmentOptions{}, all, "subdivided_torus(" + std::to_string(level) + ")");
  }
}

// Rigidly rotated and randomly perturbed copies (deterministic generator): the default height
// axis moves, ties disappear, triangles lose their symmetry.
TEST(ParamStress, RotatedAndNoisyCopies) {
  auto rotated = [](TriMesh m, double a, double b) {
    Eigen::Matrix3d rx, rz;
    rx << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
    rz << std::cos(b), -std::sin(b), 0, std::sin(b), std::cos(b), 0, 0, 0, 1;
    const Eigen::Matrix3d r = rz * rx;
    for (int v = 0; v < m.num_vertices(); ++v) m.positions.row(v) = (r * m.positions.row(v).transpose()).transpose();
    return m;
  };
  auto noisy = [](TriMesh m, double amplitude, unsigned seed) {
    double mean = 0;
    for (int f = 0; f < m.num_faces(); ++f)
      for (int k = 0; k < 3; ++k)
        mean += (m.positions.row(m.triangles(f, k)) - m.positions.row(m.triangles(f, (k + 1) % 3))).norm();
    mean /= 3.0 * m.num_faces();
    unsigned long long state = seed;
    auto uniform = [&]() {  // in [-1, 1)
      state = state * 6364136223846793005ULL + 1442695040888963407ULL;
      return static_cast<double>(state >> 11) / 4503599627370496.0 - 1.0;
    };
    for (int v = 0; v < m.num_vertices(); ++v)
      for (int k = 0; k < 3; ++k) m.positions(v, k) += amplitude * mean * uniform();
    return m;
  };
  const std::vector<AtlasOptions> all = {
      options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, true),
      options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, false),
      options(WeightKind::MeanValue, DiskDomain::Square, CylinderDomain::Rectangle, false, true)};
  const std::vector<std::pair<std::string, TriMesh>> meshes = {
      {"eight rotated", rotated(load("eight.off"), 0.7, 1.9)},
      {"suzanne rotated", rotated(load("suzanne.obj"), 2.1, -0.4)},
      {"horse_quad rotated", rotated(load("horse_quad.obj"), -1.2, 0.5)},
      {"torus noisy", noisy(load("torus.off"), 0.3, 3)},
      {"eight.open noisy", noisy(load("eight.open.off"), 0.15, 8)},
      {"subdivided_torus(2) rotated noisy", noisy(rotated(subdivided_torus(2), 0.3, 0.9), 0.2, 5)},
  };
  for (const auto& [name, mesh] : meshes) {
    run(mesh, SegmentOptions{}, all, name + " height 16");
    run(mesh, field(FieldKind::Geodesic, 8, BoundaryMode::Exact), all, name + " geodesic 8 exact");
  }
}

// Three components, triangles and quads mixed: per-primitive, per-component and auto atlases.
TEST(ParamStress, SuzanneComponentsInBothModes) {
  const TriMesh suzanne = load("suzanne.obj");
  std::vector<AtlasOptions> all;
  for (ChartLayout layout : {ChartLayout::Primitives, ChartLayout::Components, ChartLayout::Auto})
    for (bool relax : {false, true})
      all.push_back(options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, relax, false,
                            layout, layout == ChartLayout::Auto ? 1.1 : 0.0));
  for (BoundaryMode mode : {BoundaryMode::AlongEdges, BoundaryMode::Exact})
    for (int levels : {2, 16, 48})
      run(suzanne, field(FieldKind::Height, levels, mode), all,
          "suzanne " + std::to_string(levels) + (mode == BoundaryMode::Exact ? " exact" : " edges"));
}

// Cases that broke the guarantees before the boundary barrier and the exact cuts: a square
// cylinder one face tall (genus_surface(2, 24) under geodesic distance at 48 levels), exact
// contours next to vertices on a thin torus, a three-sided tube. With relaxation (the default
// of every front-end), per primitive and in auto layout, they are clean; so are they on the
// fixed domains, the paper's annulus too, since charts that are not injective, or that lose
// triangles once packed, are grown into disks (the annulus alone left 41-49 flipped).
TEST(ParamStress, FormerKnownLimitsAreClean) {
  const std::vector<AtlasOptions> all = {
      options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, true),
      options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, true, false,
              ChartLayout::Auto, 1.1),
      options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Square, false),
      options(WeightKind::Uniform, DiskDomain::Square, CylinderDomain::Annulus, false),
      options(WeightKind::MeanValue, DiskDomain::Circle, CylinderDomain::Rectangle, false)};
  run(genus_surface(2, 24), field(FieldKind::Geodesic, 48), all, "genus_surface(2, 24) geodesic 48");
  run(torus(1, 0.1, 64, 3), field(FieldKind::Height, 16, BoundaryMode::Exact), all, "torus(1, 0.1, 64, 3) exact");
  run(open_cylinder(64, 3), SegmentOptions{}, all, "open_cylinder(64, 3)");
  // Along edges, on the annulus: two of its charts lost triangles once packed, and the first
  // repacking (only one of them grown into disks) made the other overlap itself.
  run(torus(1, 0.1, 64, 3), field(FieldKind::Height, 16),
      {options(WeightKind::ShapePreserving, DiskDomain::Circle, CylinderDomain::Annulus, false)},
      "torus(1, 0.1, 64, 3) edges, annulus");
}
