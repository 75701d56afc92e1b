// Chart parameterization: injectivity of every chart, seamless cylinder cuts, stretch bounds a
// wrong map would break, the paper's Table 2 observation (cutting lowers stretch), and a
// packed atlas without overlap on real meshes.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <string>

#include "param/chart_detail.h"
#include "param/flatten.h"
#include "paragraph/errors.h"
#include "paragraph/mesh/io.h"
#include "paragraph/mesh/shapes.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/param/charts.h"
#include "paragraph/param/pack.h"
#include "paragraph/param/relax.h"
#include "paragraph/report/obj.h"
#include "paragraph/segment/segmentation.h"
#include "paragraph/union_find.h"

using namespace paragraph;
using namespace paragraph::param;

namespace {

TriMesh load(const std::string& name) { return read_mesh(std::string(PARAGRAPH_TEST_DATA) + "/" + name); }

SegmentOptions height_z(int levels) {
  SegmentOptions o;
  o.field.axis = Eigen::Vector3d(0, 0, 1);
  o.levels = levels;
  return o;
}

// One relaxed chart per primitive, split where its normalized L2 is above 1.1.
AtlasOptions relaxed_with_splits() {
  AtlasOptions o;
  o.chart.relax = true;
  o.layout = ChartLayout::Primitives;
  o.stretch_threshold = 1.1;
  return o;
}

// The atlas's chart of highest normalized L2 stretch (atlas.charts must not be empty).
const Chart& most_stretched(const Atlas& atlas) {
  return *std::max_element(atlas.charts.begin(), atlas.charts.end(), [](const Chart& a, const Chart& b) {
    return a.distortion.l2_normalized < b.distortion.l2_normalized;
  });
}

// True when one of the chart's notes contains `fragment`.
// Every note of a chart, one per line (for failure messages).
std::string all_notes(const Chart& chart) {
  std::string out;
  for (const std::string& note : chart.notes) out += note + "\n";
  return out;
}

bool has_note(const Chart& chart, const std::string& fragment) {
  return std::any_of(chart.notes.begin(), chart.notes.end(),
                     [&](const std::string& note) { return note.find(fragment) != std::string::npos; });
}

// The atlas's chart of primitive prim, or nullptr.
const Chart* chart_of(const Atlas& atlas, int prim) {
  for (const Chart& c : atlas.charts)
    if (c.primitive == prim) return &c;
  return nullptr;
}

void expect_atlas_valid(const Segmentation& seg, const Atlas& atlas, const std::string& what) {
  ASSERT_EQ(atlas.corner_uv.rows(), 3 * seg.mesh.num_faces()) << what;
  EXPECT_EQ(atlas.total.flipped, 0) << what;
  EXPECT_EQ(atlas.total.degenerate, 0) << what;
  // The totals are those of the corner uv, however build_atlas came by them (for one chart
  // from the chart's own measures).
  const DistortionReport measured = measure_distortion(seg.mesh, atlas.corner_uv, true);
  EXPECT_EQ(atlas.total.flipped, measured.flipped) << what;
  EXPECT_EQ(atlas.total.degenerate, measured.degenerate) << what;
  const std::pair<double, double> pairs[] = {{atlas.total.l2, measured.l2},
                                             {atlas.total.linf, measured.linf},
                                             {atlas.total.l2_normalized, measured.l2_normalized},
                                             {atlas.total.linf_normalized, measured.linf_normalized},
                                             {atlas.total.area_3d, measured.area_3d},
                                             {atlas.total.area_uv, measured.area_uv},
                                             {atlas.total.angle_distortion, measured.angle_distortion},
                                             {atlas.total.area_distortion, measured.area_distortion}};
  for (const auto& [reported, actual] : pairs) EXPECT_NEAR(reported, actual, 1e-9 * std::abs(actual)) << what;
  for (const Chart& c : atlas.charts) {
    EXPECT_TRUE(c.injectivity.injective()) << what << ": chart of primitive " << c.primitive << " (" << c.domain
                                           << ") flipped " << c.injectivity.flipped << " degenerate "
                                           << c.injectivity.degenerate << " simple " << c.injectivity.boundary_simple;
  }
  EXPECT_GE(atlas.corner_uv.minCoeff(), 0.0) << what;
  EXPECT_LE(atlas.corner_uv.maxCoeff(), 1.0) << what;
  std::vector<std::vector<int>> chart_faces;
  for (const Chart& c : atlas.charts) chart_faces.push_back(c.face_source);
  EXPECT_FALSE(atlas_overlaps(atlas.corner_uv, chart_faces)) << what;
  // Every face belongs to exactly one chart.
  std::vector<int> covered(seg.mesh.num_faces(), 0);
  for (const Chart& c : atlas.charts)
    for (int f : c.face_source) ++covered[f];
  for (int f = 0; f < seg.mesh.num_faces(); ++f) ASSERT_EQ(covered[f], 1) << what << " face " << f;
  // A polygon's triangles agree on the uv of each vertex they share.
  if (seg.mesh.polygon_ids.size()) {
    std::map<std::pair<int, int>, Eigen::Vector2d> uv_of;
    for (int f = 0; f < seg.mesh.num_faces(); ++f)
      for (int k = 0; k < 3; ++k) {
        const auto key = std::make_pair(seg.mesh.polygon_ids[f], seg.mesh.triangles(f, k));
        const Eigen::Vector2d uv = atlas.corner_uv.row(3 * f + k).transpose();
        auto [it, inserted] = uv_of.emplace(key, uv);
        if (!inserted) ASSERT_EQ(it->second, uv) << what << ": polygon " << key.first << " split in uv";
      }
  }
}

// The relaxed one-chart-per-component atlas of a segmentation with one component, checked
// valid and of one chart.
Atlas one_relaxed_chart(Segmentation& seg, const std::string& what) {
  AtlasOptions o;
  o.layout = ChartLayout::Components;
  o.chart.relax = true;
  Atlas atlas = build_atlas(seg, o);
  expect_atlas_valid(seg, atlas, what);
  EXPECT_EQ(atlas.charts.size(), 1u) << what;
  return atlas;
}

}  // namespace

TEST(Charts, FlatDiskIsNearlyIsometric) {
  Segmentation seg = segment_mesh(disk(12, 48), height_z(4));
  ASSERT_EQ(seg.primitives.size(), 1u);
  const Chart chart = parameterize_primitive(seg, build_topology(seg.mesh), 0);
  EXPECT_TRUE(chart.injectivity.injective());
  EXPECT_EQ(chart.domain, "circle");
  EXPECT_LT(chart.distortion.l2_normalized, 1.05);
  EXPECT_GE(chart.distortion.l2_normalized, 1.0 - 1e-9);
}

// A flat strip of triangles whose largest angles are near 180 degrees has every vertex on its
// boundary: relaxed, it lies flat exactly (a map from the circle crushed them to 2.0 before);
// the paper's fixed circle is kept without the relaxation.
TEST(Charts, AFlatStripOfObtuseTrianglesLiesFlatExactly) {
  const int n = 10;
  TriMesh strip;
  strip.positions.resize(2 * n + 1, 3);
  for (int i = 0; i <= n; ++i) strip.positions.row(i) << i, 0, 0;
  for (int i = 0; i < n; ++i) strip.positions.row(n + 1 + i) << i + 0.5, 0.01, 0;
  strip.triangles.resize(2 * n - 1, 3);
  for (int i = 0; i < n; ++i) {
    strip.triangles.row(2 * i) << i, i + 1, n + 1 + i;
    if (i + 1 < n) strip.triangles.row(2 * i + 1) << i + 1, n + 2 + i, n + 1 + i;
  }
  Segmentation seg = segment_mesh(strip, SegmentOptions{});
  Atlas atlas = one_relaxed_chart(seg, "obtuse strip");
  EXPECT_EQ(atlas.charts[0].domain, "unfolded");
  EXPECT_NEAR(atlas.total.l2_normalized, 1.0, 1e-9);
  EXPECT_NEAR(atlas.total.linf_normalized, 1.0, 1e-9);

  AtlasOptions fixed;
  fixed.layout = ChartLayout::Components;
  const Atlas paper = build_atlas(seg, fixed);
  ASSERT_EQ(paper.charts.size(), 1u);
  EXPECT_EQ(paper.charts[0].domain, "circle");
}

// A closed needle: one ring of 32 triangles 10 long and 0.03 wide round a tube, and flat fan
// caps. Each cone (a cap and the needles at its rim) is developable, its cap's centre flat: it
// lies flat exactly (2.4 and 3.3 relaxed from the circle before).
TEST(Charts, DevelopableConesWithAFlatInsideVertexLieFlatExactly) {
  const int n = 32;
  const double radius = 0.005, length = 10;
  TriMesh needle;
  needle.positions.resize(2 * n + 2, 3);
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < n; ++j) {
      const double a = 2 * M_PI * j / n;
      needle.positions.row(k * n + j) << radius * std::cos(a), radius * std::sin(a), k * length;
    }
  needle.positions.row(2 * n) << 0, 0, 0;
  needle.positions.row(2 * n + 1) << 0, 0, length;
  std::vector<Eigen::Vector3i> tris;
  for (int j = 0; j < n; ++j) {
    const int a = j, b = (j + 1) % n, c = b + n, d = a + n;
    tris.emplace_back(a, b, c);
    tris.emplace_back(a, c, d);
    tris.emplace_back(2 * n, b, a);          // bottom cap, facing -z
    tris.emplace_back(2 * n + 1, d, c);      // top cap, facing +z
  }
  needle.triangles.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t i = 0; i < tris.size(); ++i) needle.triangles.row(static_cast<Eigen::Index>(i)) = tris[i].transpose();
  Segmentation seg = segment_mesh(needle, SegmentOptions{});
  AtlasOptions o = relaxed_with_splits();
  o.layout = ChartLayout::Auto;
  const Atlas atlas = build_atlas(seg, o);
  expect_atlas_valid(seg, atlas, "needle");
  EXPECT_LT(atlas.total.l2_normalized, 1.001);
  for (const Chart& c : atlas.charts) EXPECT_EQ(c.domain, "unfolded");
}

TEST(Charts, TorusChartsAndSeamlessCylinderCuts) {
  Segmentation seg = segment_mesh(torus(1.0, 0.4, 48, 24), height_z(16));
  const Topology topology = build_topology(seg.mesh);
  int cylinders = 0;
  for (const auto& prim : seg.primitives) {
    const Chart chart = parameterize_primitive(seg, topology, prim.id);
    EXPECT_TRUE(chart.injectivity.injective()) << "primitive " << prim.id;
    if (prim.type != PrimitiveType::Cylinder) continue;
    ++cylinders;
    EXPECT_EQ(chart.domain, "square");
    ASSERT_EQ(chart.cuts.size(), 1u);
    // Both copies of every cut vertex: one at s = 0, one at s = 1, at the same height.
    ASSERT_EQ(chart.cut_copies.size(), chart.cuts.front().size());
    for (const auto& [a, b] : chart.cut_copies) {
      EXPECT_NEAR(chart.uv(a, 1), chart.uv(b, 1), 1e-12);
      EXPECT_NEAR(std::abs(chart.uv(a, 0) - chart.uv(b, 0)), 1.0, 1e-12);
    }
  }
  EXPECT_EQ(cylinders, 2);
}

TEST(Charts, CuttingLowersStretchOnACylinder) {
  // Table 2 of the paper: the cut map onto the square beats the map with a free inner loop.
  Segmentation seg = segment_mesh(open_cylinder(16, 32), height_z(4));
  ASSERT_EQ(seg.primitives.size(), 1u);
  const Topology topology = build_topology(seg.mesh);
  ChartOptions annulus;
  annulus.cylinder = CylinderDomain::Annulus;
  ChartOptions rectangle;
  rectangle.cylinder = CylinderDomain::Rectangle;
  const Chart uncut = parameterize_primitive(seg, topology, 0, annulus);
  const Chart square = parameterize_primitive(seg, topology, 0);
  const Chart rect = parameterize_primitive(seg, topology, 0, rectangle);
  EXPECT_TRUE(square.injectivity.injective());
  EXPECT_TRUE(rect.injectivity.injective());
  EXPECT_LT(square.distortion.l2_normalized, uncut.distortion.l2_normalized);
  EXPECT_LE(rect.distortion.l2_normalized, square.distortion.l2_normalized + 1e-9);
  // The unrolled tube of circumference 2*pi and length 2 is developable: the rectangle is
  // close to isometric (the virtual rings along both loops cost a few percent).
  EXPECT_LT(rect.distortion.l2_normalized, 1.10);
}

TEST(Charts, CuttingLowersStretchOnABody) {
  Segmentation seg = segment_mesh(torus(1.0, 0.4, 48, 24), height_z(16));
  const Topology topology = build_topology(seg.mesh);
  for (const auto& prim : seg.primitives) {
    if (prim.type != PrimitiveType::Body) continue;
    // The body mapped with its longest loop on the circle and the other loops free.
    TriMesh body;
    std::map<int, int> local;
    body.triangles.resize(static_cast<Eigen::Index>(prim.faces.size()), 3);
    for (size_t i = 0; i < prim.faces.size(); ++i)
      for (int k = 0; k < 3; ++k) {
        const int v = seg.mesh.triangles(prim.faces[i], k);
        auto it = local.emplace(v, static_cast<int>(local.size())).first;
        body.triangles(i, k) = it->second;
      }
    body.positions.resize(static_cast<Eigen::Index>(local.size()), 3);
    for (const auto& [v, l] : local) body.positions.row(l) = seg.mesh.positions.row(v);
    const Topology bt = build_topology(body);
    auto loops = mesh_boundary_loops(bt);
    ASSERT_EQ(loops.size(), 3u);
    std::sort(loops.begin(), loops.end(), [](const auto& a, const auto& b) { return a.size() > b.size(); });
    std::vector<int> fixed(body.num_vertices(), -1);
    UVs pinned(static_cast<Eigen::Index>(loops[0].size()), 2);
    for (size_t i = 0; i < loops[0].size(); ++i) {
      const double a = 2 * M_PI * i / loops[0].size();
      pinned.row(i) << std::cos(a), std::sin(a);
      fixed[loops[0][i]] = static_cast<int>(i);
    }
    const UVs uncut = solve_barycentric(barycentric_weights(body, bt, WeightKind::ShapePreserving), fixed, pinned);
    const DistortionReport before = measure_distortion(body, uncut, false);
    const Chart chart = parameterize_primitive(seg, topology, prim.id);
    EXPECT_TRUE(chart.injectivity.injective());
    EXPECT_EQ(chart.cuts.size(), 2u);
    EXPECT_LT(chart.distortion.l2_normalized, before.l2_normalized) << "body " << prim.id;
  }
}

TEST(Charts, SquareDisksStayInjective) {
  Segmentation seg = segment_mesh(uv_sphere(16, 24), height_z(6));
  ChartOptions square;
  square.disk = DiskDomain::Square;
  const Topology topology = build_topology(seg.mesh);
  for (const auto& prim : seg.primitives) {
    const Chart chart = parameterize_primitive(seg, topology, prim.id, square);
    EXPECT_EQ(chart.domain, "square");
    EXPECT_TRUE(chart.injectivity.injective()) << "primitive " << prim.id;
  }
}

TEST(Charts, EveryWeightKindIsInjective) {
  Segmentation seg = segment_mesh(load("eight.off"), SegmentOptions{});
  for (WeightKind kind : {WeightKind::Uniform, WeightKind::ShapePreserving, WeightKind::MeanValue}) {
    AtlasOptions o;
    o.chart.weights = kind;
    const Atlas atlas = build_atlas(seg, o);
    expect_atlas_valid(seg, atlas, std::string("eight.off ") + to_string(kind));
  }
}

TEST(Charts, StretchReductionKeepsInjectivityAndHelps) {
  Segmentation seg = segment_mesh(load("torus.off"), SegmentOptions{});
  AtlasOptions plain, reduced;
  reduced.chart.reduce_stretch = true;
  const Atlas a = build_atlas(seg, plain);
  const Atlas b = build_atlas(seg, reduced);
  expect_atlas_valid(seg, b, "torus reduced");
  for (size_t i = 0; i < a.charts.size(); ++i)
    EXPECT_LE(b.charts[i].distortion.l2, a.charts[i].distortion.l2 * (1 + 1e-9)) << "chart " << i;
}

TEST(Charts, AdaptiveSplitsLowerStretch) {
  Segmentation seg = segment_mesh(load("fertility.off"), SegmentOptions{});
  Segmentation adaptive_seg = seg;
  const Atlas plain = build_atlas(seg);
  AtlasOptions o;
  o.stretch_threshold = 1.15;
  const Atlas adaptive = build_atlas(adaptive_seg, o);
  expect_atlas_valid(adaptive_seg, adaptive, "fertility adaptive");
  EXPECT_TRUE(check_segmentation(adaptive_seg).empty());
  EXPECT_GE(adaptive.charts.size(), plain.charts.size());
  // One chart per primitive, or the disks grown from it (grow_disks.h).
  std::set<int> charted;
  for (const Chart& c : adaptive.charts) charted.insert(c.primitive);
  EXPECT_EQ(charted.size(), adaptive_seg.primitives.size());
  EXPECT_GE(adaptive.charts.size(), adaptive_seg.primitives.size());
  EXPECT_FALSE(adaptive.notes.empty());
}

class RealMeshAtlas : public ::testing::TestWithParam<const char*> {};

TEST_P(RealMeshAtlas, InjectiveChartsPackedWithoutOverlap) {
  for (BoundaryMode mode : {BoundaryMode::AlongEdges, BoundaryMode::Exact}) {
    SegmentOptions so;
    so.boundary = mode;
    Segmentation seg = segment_mesh(load(GetParam()), so);
    const Atlas atlas = build_atlas(seg);
    expect_atlas_valid(seg, atlas, std::string(GetParam()) + (mode == BoundaryMode::Exact ? " exact" : " edges"));
    EXPECT_EQ(atlas.charts.size(), seg.primitives.size());
    bool cut = atlas.charts.size() > 1;
    for (const Chart& c : atlas.charts) cut |= !c.cuts.empty();
    EXPECT_EQ(atlas.seam_edges.empty(), !cut);
  }
}

INSTANTIATE_TEST_SUITE_P(SharedMeshes, RealMeshAtlas,
                         ::testing::Values("eight.off", "torus.off", "fertility.off", "3holes.off", "bob_tri.obj",
                                           "spot.obj", "horse_quad.obj", "eight.open.off", "eight.hole.off",
                                           "hemisphere.off", "halftunnel.off", "kitten.nf20k.off", "suzanne.obj"),
                         [](const ::testing::TestParamInfo<const char*>& info) {
                           std::string name = info.param;
                           for (char& c : name)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return name;
                         });

TEST(Charts, RelaxationLowersStretchAndKeepsCylindersSeamless) {
  Segmentation seg = segment_mesh(torus(1.0, 0.4, 48, 24), height_z(16));
  const Topology topology = build_topology(seg.mesh);
  ChartOptions relaxed;
  relaxed.relax = true;
  for (const auto& prim : seg.primitives) {
    const Chart fixed = parameterize_primitive(seg, topology, prim.id);
    const Chart free = parameterize_primitive(seg, topology, prim.id, relaxed);
    EXPECT_TRUE(free.injectivity.injective()) << "primitive " << prim.id;
    EXPECT_LE(free.distortion.l2_normalized, fixed.distortion.l2_normalized + 1e-9) << "primitive " << prim.id;
    if (prim.type != PrimitiveType::Cylinder) {
      // Cones and bodies (cut to disks) relax from their conformal flattening, not the circle.
      EXPECT_EQ(free.domain.rfind("conformal", 0), 0u) << "primitive " << prim.id << ": " << free.domain;
      EXPECT_LT(free.distortion.l2_normalized, 1.05) << "primitive " << prim.id;
      continue;
    }
    // The two copies of the cut still differ by one and the same translation (its sign says
    // which side of the cut the copy took).
    ASSERT_FALSE(free.cut_copies.empty());
    const Eigen::Vector2d shift = (free.uv.row(free.cut_copies[0].second) - free.uv.row(free.cut_copies[0].first)).transpose();
    EXPECT_GT(shift.norm(), 0.0);
    for (const auto& [a, b] : free.cut_copies) {
      const Eigen::Vector2d d = (free.uv.row(b) - free.uv.row(a)).transpose();
      EXPECT_LT(std::min((d - shift).norm(), (d + shift).norm()), 1e-9 * shift.norm());
    }
  }
  AtlasOptions o;
  o.chart.relax = true;
  const Atlas atlas = build_atlas(seg, o);
  expect_atlas_valid(seg, atlas, "relaxed torus");
  EXPECT_LT(atlas.total.l2_normalized, build_atlas(seg).total.l2_normalized);
}

// A start the relaxation would not bring back (RelaxOptions::max_start_energy; here any start
// that is not an isometry, as 4 per unit area is) is kept as it is, injective, and the chart
// says so: a cone's conformal start, a cylinder's and a square disk's barycentric maps. No
// scaffold follows, and the domain does not claim a relaxation.
TEST(Charts, StartsBeyondReachAreKeptAndSaidSo) {
  Segmentation seg = segment_mesh(torus(1.0, 0.4, 48, 24), height_z(16));
  const Topology topology = build_topology(seg.mesh);
  auto has_note = [](const Chart& chart, const std::string& text) {
    return std::any_of(chart.notes.begin(), chart.notes.end(),
                       [&](const std::string& n) { return n.find(text) != std::string::npos; });
  };
  for (DiskDomain disk : {DiskDomain::Circle, DiskDomain::Square}) {
    ChartOptions options;
    options.relax = true;
    options.disk = disk;
    options.relax_options.max_start_energy = 4;
    int cones = 0, cylinders = 0;
    for (const auto& prim : seg.primitives) {
      const Chart chart = parameterize_primitive(seg, topology, prim.id, options);
      const std::string what = "primitive " + std::to_string(prim.id) + " (" + chart.domain + ")";
      EXPECT_TRUE(chart.injectivity.injective()) << what;
      EXPECT_EQ(chart.domain.find("+relaxed"), std::string::npos) << what;
      if (prim.type == PrimitiveType::Cone) {
        ++cones;
        const bool conformal = disk == DiskDomain::Circle;
        EXPECT_EQ(chart.domain, conformal ? "conformal" : "square") << what;
        EXPECT_TRUE(has_note(chart, conformal ? "not relaxed: the conformal start is crowded"
                                              : "not relaxed: the barycentric map is crowded"))
            << what;
      } else if (prim.type == PrimitiveType::Cylinder) {
        ++cylinders;
        EXPECT_TRUE(has_note(chart, "not relaxed: the barycentric map is crowded")) << what;
      }
    }
    EXPECT_GT(cones, 0);
    EXPECT_GT(cylinders, 0);
  }
}

TEST(Charts, SingleChartPerComponent) {
  // Figure 15: handles cut along contours, the rest like a body, one disk per component.
  for (const char* name : {"torus.off", "eight.off", "fertility.off", "eight.hole.off", "spot.obj", "suzanne.obj"}) {
    for (bool relax : {false, true}) {
      Segmentation seg = segment_mesh(load(name), SegmentOptions{});
      AtlasOptions o;
      o.layout = ChartLayout::Components;
      o.chart.relax = relax;
      const Atlas atlas = build_atlas(seg, o);
      const std::string what = std::string(name) + (relax ? " relaxed" : "");
      ASSERT_EQ(atlas.charts.size(), seg.components.size()) << what;
      for (const Chart& c : atlas.charts) {
        EXPECT_EQ(c.primitive, -1);
        EXPECT_STREQ(chart_kind(c), "component");
        // One disk: the chart mesh has exactly one boundary loop.
        EXPECT_EQ(mesh_boundary_loops(build_topology(c.mesh)).size(), 1u) << what;
      }
      expect_atlas_valid(seg, atlas, what);
    }
  }
}

TEST(Charts, AutoLayoutKeepsComponentsWholeOnlyWithinTheThreshold) {
  AtlasOptions o;
  o.chart.relax = true;
  o.layout = ChartLayout::Auto;
  o.stretch_threshold = 1.1;
  // A torus of revolution opens into one chart well within 1.1.
  {
    Segmentation seg = segment_mesh(load("torus.off"), SegmentOptions{});
    const Atlas atlas = build_atlas(seg, o);
    expect_atlas_valid(seg, atlas, "torus auto");
    ASSERT_EQ(atlas.charts.size(), 1u);
    EXPECT_STREQ(chart_kind(atlas.charts[0]), "component");
    EXPECT_LE(atlas.charts[0].distortion.l2_normalized, 1.1);
    ASSERT_FALSE(atlas.notes.empty());
    EXPECT_NE(atlas.notes[0].find("kept as one chart"), std::string::npos) << atlas.notes[0];
  }
  // The cow as one chart is far above it: it is charted per primitive, and the primitives
  // above the threshold are slit open (cones) or split until the atlas is within it.
  {
    Segmentation seg = segment_mesh(load("spot.obj"), SegmentOptions{});
    const size_t primitives = seg.primitives.size();
    const Atlas atlas = build_atlas(seg, o);
    expect_atlas_valid(seg, atlas, "spot auto");
    bool slit = false;
    for (const Chart& c : atlas.charts) {
      EXPECT_GE(c.primitive, 0);
      slit = slit || (c.type == PrimitiveType::Cone && !c.cuts.empty());
    }
    EXPECT_TRUE(slit || atlas.charts.size() > primitives);
    EXPECT_NE(atlas.notes[0].find("charted per primitive"), std::string::npos) << atlas.notes[0];
    EXPECT_LE(atlas.total.l2_normalized, 1.1);
  }
  // Without a threshold Auto is Primitives.
  {
    Segmentation seg = segment_mesh(load("torus.off"), SegmentOptions{});
    AtlasOptions off = o;
    off.stretch_threshold = 0;
    EXPECT_EQ(build_atlas(seg, off).charts.size(), seg.primitives.size());
  }
}

TEST(Charts, ExactModeInsertsTheCutsIntoTheMesh) {
  // Figure 5: in exact mode a cylinder's or body's cut is the pre-image of its segment,
  // inserted into the triangulation, not an edge path near it.
  for (const char* name : {"torus.off", "eight.off", "fertility.off"}) {
    SegmentOptions so;
    so.boundary = BoundaryMode::Exact;
    so.levels = 8;
    Segmentation seg = segment_mesh(load(name), so);
    const int vertices_before = seg.mesh.num_vertices();
    AtlasOptions o;
    o.chart.relax = true;
    const Atlas atlas = build_atlas(seg, o);
    const std::string what = std::string(name) + " exact";
    expect_atlas_valid(seg, atlas, what);
    const auto problems = check_segmentation(seg);
    EXPECT_TRUE(problems.empty()) << what << ": " << (problems.empty() ? "" : problems.front());
    EXPECT_GT(seg.mesh.num_vertices(), vertices_before) << what;
    ASSERT_EQ(static_cast<int>(seg.field.size()), seg.mesh.num_vertices());
    ASSERT_EQ(static_cast<int>(seg.source_vertex.size()), seg.mesh.num_vertices());
    const Topology topology = build_topology(seg.mesh);
    std::set<std::pair<int, int>> edges;
    for (int h = 0; h < 3 * seg.mesh.num_faces(); ++h) {
      const int u = topology.tail[h], v = he_head(topology, h);
      edges.emplace(std::min(u, v), std::max(u, v));
    }
    int inserted_cuts = 0, new_vertices_on_cuts = 0;
    for (const Chart& c : atlas.charts) {
      if (c.type == PrimitiveType::Cone) continue;
      bool inserted = false;
      for (const auto& n : c.notes) inserted |= n.find("inserted into the mesh") != std::string::npos;
      if (!inserted) continue;
      ++inserted_cuts;
      for (const auto& cut : c.cuts) {
        ASSERT_GE(cut.size(), 2u);
        // A chain of mesh edges whose inner vertices are the inserted crossings (or old
        // vertices the segment passes through).
        for (size_t i = 1; i < cut.size(); ++i)
          EXPECT_TRUE(edges.count({std::min(cut[i - 1], cut[i]), std::max(cut[i - 1], cut[i])})) << what;
        for (size_t i = 1; i + 1 < cut.size(); ++i) new_vertices_on_cuts += seg.source_vertex[cut[i]] < 0 && cut[i] >= vertices_before;
      }
      if (c.type != PrimitiveType::Cylinder) continue;
      // The strip still closes: every copy one translation from its vertex.
      const Eigen::Vector2d shift = (c.uv.row(c.cut_copies[0].second) - c.uv.row(c.cut_copies[0].first)).transpose();
      for (const auto& [a, b] : c.cut_copies) {
        const Eigen::Vector2d d = (c.uv.row(b) - c.uv.row(a)).transpose();
        EXPECT_LT(std::min((d - shift).norm(), (d + shift).norm()), 1e-9 * shift.norm()) << what;
      }
    }
    EXPECT_GT(inserted_cuts, 0) << what;
    EXPECT_GT(new_vertices_on_cuts, 0) << what;
  }
}

TEST(Charts, ChartsThatCollapseOncePackedAreGrownIntoDisks) {
  // A thin tube under the paper's annulus (inner loop free): the inner loop's triangles are
  // injective in the chart's own domain but round to zero area once the chart is scaled into
  // the atlas. Such a chart is grown into disks and the atlas packed again.
  TriMesh tube = open_cylinder(200, 16);
  tube.positions.col(0) *= 0.02;
  tube.positions.col(1) *= 0.02;
  tube.positions.col(2) *= 2.5;
  Segmentation seg = segment_mesh(tube, height_z(16));
  AtlasOptions o;
  o.chart.cylinder = CylinderDomain::Annulus;
  const Atlas atlas = build_atlas(seg, o);
  expect_atlas_valid(seg, atlas, "tube");
  int grown = 0, annuli = 0;
  for (const std::string& n : atlas.notes)
    grown += n.find("(annulus) lost") != std::string::npos && n.find("once packed: grown into") != std::string::npos;
  for (const Chart& c : atlas.charts) annuli += c.domain.rfind("annulus", 0) == 0;
  EXPECT_GT(grown, 0) << "the reproducer no longer collapses once packed";
  for (const Chart& c : atlas.charts) EXPECT_TRUE(c.injectivity.injective());
  for (const std::string& n : atlas.notes) EXPECT_EQ(n.find("of zero area once packed"), std::string::npos) << n;
  EXPECT_LT(annuli, static_cast<int>(seg.primitives.size()));
}

TEST(Charts, AMarginWithoutRoomForTheChartsIsNarrowed) {
  // 600 separate triangles, one chart each: a margin of 0.05 leaves no room for them (it must
  // be at most 1 / (sqrt(600) + 1) = 0.039), which failed the unwrap; now the atlas is packed
  // with a narrower margin, and a note says which.
  constexpr int n = 600;
  TriMesh soup;
  soup.positions.resize(3 * n, 3);
  soup.triangles.resize(n, 3);
  for (int i = 0; i < n; ++i) {
    const double x = i % 25, y = i / 25;
    soup.positions.row(3 * i) << x, y, 0;
    soup.positions.row(3 * i + 1) << x + 0.5, y, 0;
    soup.positions.row(3 * i + 2) << x, y + 0.5, 0.1;
    soup.triangles.row(i) << 3 * i, 3 * i + 1, 3 * i + 2;
  }
  Segmentation seg = segment_mesh(soup, SegmentOptions{});
  AtlasOptions o;
  o.pack.margin = 0.05;
  EXPECT_THROW(pack_charts(std::vector<UVs>(n, UVs::Identity(3, 2)), std::vector<double>(n, 1.0), o.pack),
               InvalidInputError)
      << "the margin has room for the charts: the case tests nothing";
  const Atlas atlas = build_atlas(seg, o);
  expect_atlas_valid(seg, atlas, "600 triangles");
  EXPECT_EQ(atlas.charts.size(), static_cast<size_t>(n));
  const auto note = std::find_if(atlas.notes.begin(), atlas.notes.end(), [](const std::string& s) {
    return s.rfind("a margin of 0.05 leaves no room for 600 charts: packed with a margin of", 0) == 0;
  });
  ASSERT_NE(note, atlas.notes.end());
  const double used = std::stod(note->substr(note->rfind(' ') + 1));
  EXPECT_GT(used, 0.0);
  EXPECT_LE(used, 1 / (std::sqrt(600.0) + 1));
  // The narrower margin is kept to the atlas border.
  EXPECT_GE(atlas.corner_uv.minCoeff(), used * (1 - 1e-5));  // the note gives 6 digits
  EXPECT_LE(atlas.corner_uv.maxCoeff(), 1 - used * (1 - 1e-5));
}

TEST(Charts, ChartsThatAreNotInjectiveAreGrownIntoDisks) {
  // A double cone of 2 x 250 slivers under --fixed-boundary: split across its rim into two
  // cones whose rim vertices each join both apexes on the chart's boundary, so the fixed
  // circle's barycentric map squeezes the middle of the rim together by a constant factor a
  // vertex, below double precision (30 and 36 flipped triangles). Grown into disks, each maps
  // injectively.
  constexpr int n = 250;
  TriMesh cone;
  cone.positions.resize(n + 2, 3);
  for (int i = 0; i < n; ++i)
    cone.positions.row(i) << std::cos(2 * M_PI * i / n), std::sin(2 * M_PI * i / n), 0;
  cone.positions.row(n) << 0, 0, 1;
  cone.positions.row(n + 1) << 0, 0, -1;
  cone.triangles.resize(2 * n, 3);
  for (int i = 0; i < n; ++i) {
    cone.triangles.row(2 * i) << i, (i + 1) % n, n;
    cone.triangles.row(2 * i + 1) << (i + 1) % n, i, n + 1;
  }
  SegmentOptions so;
  so.field.axis = Eigen::Vector3d(1, 0, 0);
  Segmentation seg = segment_mesh(cone, so);
  AtlasOptions o;
  o.chart.relax = false;
  o.stretch_threshold = 0;
  const Atlas atlas = build_atlas(seg, o);
  expect_atlas_valid(seg, atlas, "double cone");
  int grown = 0;
  for (const std::string& n : atlas.notes) grown += n.find("is not injective") != std::string::npos && n.find("grown into") != std::string::npos;
  EXPECT_GT(grown, 0) << "the reproducer no longer folds";
  EXPECT_GT(atlas.charts.size(), seg.primitives.size());
  for (const Chart& c : atlas.charts) {
    EXPECT_TRUE(c.injectivity.injective());
    EXPECT_EQ(c.domain, "circle");
  }
}

TEST(Charts, ComponentChartsOpenTheirConesAtTheTips) {
  // One chart per component cuts every cone from its tip to the rest of the cut graph (or, on a
  // closed genus-0 surface, joins the tips in a tree): the knight (closed, genus 0) no longer
  // squeezes through a slit, the kitten (genus 1) opens its ears.
  struct Case {
    const char* name;
    double max_l2;
  };
  for (const Case& k : {Case{"decimated-knight.off", 2.0}, Case{"kitten.nf20k.off", 1.1}, Case{"bob_tri.obj", 1.1}}) {
    Segmentation seg = segment_mesh(load(k.name), SegmentOptions{});
    AtlasOptions o;
    o.chart.relax = true;
    o.layout = ChartLayout::Components;
    const Atlas atlas = build_atlas(seg, o);
    expect_atlas_valid(seg, atlas, k.name);
    ASSERT_EQ(atlas.charts.size(), 1u);
    const auto& notes = atlas.charts[0].notes;
    const auto summary = std::find_if(notes.begin(), notes.end(),
                                      [](const std::string& n) { return n.rfind("one chart for component", 0) == 0; });
    ASSERT_NE(summary, notes.end()) << k.name;
    const std::string& note = *summary;
    EXPECT_NE(note.find("path(s) to cone tips"), std::string::npos) << note;
    EXPECT_EQ(note.find(" 0 path(s) to cone tips"), std::string::npos) << note;
    EXPECT_EQ(note.find("slit"), std::string::npos) << note;
    EXPECT_LT(atlas.total.l2_normalized, k.max_l2) << k.name;
  }
}

// A cigar (a sphere stretched 10 times along z) is two long cones. Squeezed into a disk, each
// crowds its tip; above the stretch threshold it is cut from its tip (the pole) to its
// boundary and unrolls like a paper cone, with no split and no extra chart.
TEST(Charts, LongConesAreCutFromTheirTips) {
  TriMesh cigar = uv_sphere(24, 16);
  cigar.positions.col(2) *= 10.0;
  SegmentOptions so;
  so.field.axis = Eigen::Vector3d(0, 0, 1);
  for (double threshold : {0.0, 1.1}) {
    Segmentation seg = segment_mesh(cigar, so);
    ASSERT_EQ(seg.primitives.size(), 2u);
    AtlasOptions o;
    o.chart.relax = true;
    o.layout = ChartLayout::Primitives;
    o.stretch_threshold = threshold;
    const Atlas atlas = build_atlas(seg, o);
    expect_atlas_valid(seg, atlas, "cigar");
    ASSERT_EQ(atlas.charts.size(), 2u) << "no split was needed";
    for (const Chart& chart : atlas.charts) {
      if (threshold == 0) {
        EXPECT_TRUE(chart.cuts.empty());
        EXPECT_GT(chart.distortion.l2_normalized, 1.5) << "the test needs cones the disk map crowds";
        continue;
      }
      ASSERT_EQ(chart.cuts.size(), 1u);
      const std::vector<int>& cut = chart.cuts.front();
      // From the boundary loop to the pole, which is the vertex of extreme height.
      const BoundaryLoop& loop = seg.loops[seg.primitives[chart.primitive].loops.front()];
      EXPECT_NE(std::find(loop.vertices.begin(), loop.vertices.end(), cut.front()), loop.vertices.end());
      EXPECT_NEAR(std::abs(seg.mesh.positions(cut.back(), 2)), 10.0, 1e-9);
      EXPECT_LT(chart.distortion.l2_normalized, 1.02);
      ASSERT_FALSE(chart.notes.empty());
      EXPECT_TRUE(has_note(chart, "cut from its tip")) << all_notes(chart);
    }
  }
}

// The cigar above, nu x nv, segmented along z (two long cones) and charted per primitive,
// relaxed, with coarse charts of coarse_chart_vertices (0: none) and that stretch threshold;
// the atlas checked valid, of two charts.
struct CigarAtlas {
  Segmentation seg;
  AtlasOptions options;
  Atlas atlas;
};
CigarAtlas fine_cigar_atlas(int nu, int nv, int coarse_chart_vertices, double stretch_threshold) {
  TriMesh cigar = uv_sphere(nu, nv);
  cigar.positions.col(2) *= 10.0;
  SegmentOptions so;
  so.field.axis = Eigen::Vector3d(0, 0, 1);
  CigarAtlas out;
  out.seg = segment_mesh(cigar, so);
  out.options.chart.relax = true;
  out.options.chart.coarse_chart_vertices = coarse_chart_vertices;
  out.options.layout = ChartLayout::Primitives;
  out.options.stretch_threshold = stretch_threshold;
  out.atlas = build_atlas(out.seg, out.options);
  expect_atlas_valid(out.seg, out.atlas, "cigar " + std::to_string(nu) + "x" + std::to_string(nv));
  EXPECT_EQ(out.atlas.charts.size(), 2u) << "no split was needed";
  return out;
}

// The same cigar, finer, with coarse charts scaled down to it: each cone's own map is left on
// its coarse chart, measured there above the threshold, and replaced by its slit's, which is
// the one refined. The chart kept is whole and measured at full size all the same.
TEST(Charts, AChartItsSlitReplacesIsLeftOnItsCoarseChart) {
  const CigarAtlas cigar = fine_cigar_atlas(96, 64, 800, 1.1);
  const AtlasOptions& o = cigar.options;
  for (const Chart& chart : cigar.atlas.charts) {
    ASSERT_GT(chart.mesh.num_vertices(), 2 * o.chart.coarse_chart_vertices) << "the test needs cones with a coarse chart";
    EXPECT_EQ(chart.cuts.size(), 1u);
    EXPECT_TRUE(has_note(chart, "cut from its tip to its boundary")) << all_notes(chart);
    // Before the slit: the coarse chart's stretch; after it: the chart's, refined from its own.
    EXPECT_TRUE(has_note(chart, "(on its coarse chart) -> ")) << all_notes(chart);
    EXPECT_TRUE(has_note(chart, "relaxed as a coarse chart")) << all_notes(chart);
    ASSERT_EQ(chart.uv.rows(), chart.mesh.num_vertices());
    const DistortionReport again = measure_distortion(chart.mesh, chart.uv, false);
    EXPECT_EQ(again.l2_normalized, chart.distortion.l2_normalized);
    EXPECT_EQ(again.flipped + again.degenerate, 0);
    EXPECT_TRUE(chart.injectivity.injective());
    EXPECT_LT(chart.distortion.l2_normalized, 1.1);
  }
}

// A finer cigar without slits, mapped at full size: each cone's conformal start crowds its tip
// and is relaxed first as a coarser chart, its vertices then put back. The chart relaxes from
// there to a valid map, and one of lower energy than the relaxation straight from that start
// gives (with the threshold at 0 neither undoes the crowding: L2 about 500-800 against
// 1100-1500).
TEST(Charts, ACrowdedStartRelaxesFirstAsACoarserChart) {
  const CigarAtlas cigar = fine_cigar_atlas(140, 96, 0, 0);
  const AtlasOptions& o = cigar.options;
  for (const Chart& chart : cigar.atlas.charts) {
    EXPECT_TRUE(has_note(chart, "relaxed first as a coarser chart")) << all_notes(chart);
    EXPECT_EQ(chart.domain, "conformal+relaxed");
    EXPECT_TRUE(chart.injectivity.injective());
    const Topology t = build_topology(chart.mesh);
    const std::vector<int> loop = mesh_boundary_loops(t).front();
    detail::FlattenOptions flatten;
    flatten.weights = o.chart.weights;
    const detail::FlattenResult start = detail::flatten_boundary_first(chart.mesh, t, loop, flatten);
    ASSERT_TRUE(start.uv.has_value()) << start.refused;
    const double start_energy = relax_energy(chart.mesh, *start.uv);
    EXPECT_GE(start_energy, 20) << "the test needs a crowded start";
    const RelaxResult direct = relax_chart(chart.mesh, *start.uv, loop, {}, o.chart.relax_options);
    EXPECT_LT(relax_energy(chart.mesh, chart.uv), direct.kept_initial ? start_energy : direct.energy_after);
  }
}

// A cigar (a sphere stretched 3 times along z) with a finger sticking out sideways from its
// upper half: the finger holds no extremum of the height, so it stays inside that cone.
TriMesh cigar_with_a_finger() {
  TriMesh shape = uv_sphere(24, 16);
  for (int v = 0; v < shape.num_vertices(); ++v) {
    const double x = shape.positions(v, 0), y = shape.positions(v, 1), z = 3 * shape.positions(v, 2);
    const double r = std::hypot(x, y), angle = std::atan2(y, x);
    const double finger = 2.0 * std::exp(-(z - 1.5) * (z - 1.5) / (2 * 0.15 * 0.15)) * std::exp(-angle * angle / (2 * 0.3 * 0.3));
    const double scale = r > 0 ? (r + finger) / r : 1.0;
    shape.positions.row(v) << x * scale, y * scale, z;
  }
  return shape;
}

// The cut from the tip leaves the finger crowded; a second slit, from the vertex the chart
// stretches most (on the finger), opens it too.
TEST(Charts, ASecondSlitOpensWhatTheTipCutLeftCrowded) {
  const TriMesh shape = cigar_with_a_finger();
  SegmentOptions so;
  so.field.axis = Eigen::Vector3d(0, 0, 1);
  Segmentation plain_seg = segment_mesh(shape, so), seg = plain_seg;
  ASSERT_EQ(seg.primitives.size(), 2u);
  AtlasOptions o;
  o.chart.relax = true;
  o.layout = ChartLayout::Primitives;
  const Atlas plain = build_atlas(plain_seg, o);
  o.stretch_threshold = 1.1;
  const Atlas atlas = build_atlas(seg, o);
  expect_atlas_valid(seg, atlas, "cigar with a finger");
  ASSERT_EQ(atlas.charts.size(), 2u);
  const Chart& fingered = most_stretched(plain);
  EXPECT_GT(fingered.distortion.l2_normalized, 1.3) << "the test needs a finger the disk map crowds";
  const Chart* same = chart_of(atlas, fingered.primitive);
  ASSERT_NE(same, nullptr);
  const Chart& chart = *same;
  ASSERT_EQ(chart.cuts.size(), 2u);
  EXPECT_TRUE(has_note(chart, "most stretched vertex")) << all_notes(chart);
  const int target = chart.cuts.back().back();
  EXPECT_GT(std::hypot(seg.mesh.positions(target, 0), seg.mesh.positions(target, 1)), 1.5) << "the slit ends on the finger";
  EXPECT_LT(chart.distortion.l2_normalized, 1.05);
}

// As one chart (tips joined, the finger crowded) the cigar is above the threshold; a slit from
// its most stretched vertex brings it within, so Auto keeps it whole: one island.
TEST(Charts, ASlitKeepsAComponentWhole) {
  SegmentOptions so;
  so.field.axis = Eigen::Vector3d(0, 0, 1);
  const Segmentation base = segment_mesh(cigar_with_a_finger(), so);
  AtlasOptions o;
  o.chart.relax = true;
  o.layout = ChartLayout::Components;
  Segmentation unslit_seg = base;
  const Atlas unslit = build_atlas(unslit_seg, o);
  ASSERT_EQ(unslit.charts.size(), 1u);
  EXPECT_GT(unslit.charts[0].distortion.l2_normalized, 1.1) << "the test needs a component above the threshold";
  o.layout = ChartLayout::Auto;
  o.stretch_threshold = 1.1;
  Segmentation seg = base;
  const Atlas atlas = build_atlas(seg, o);
  expect_atlas_valid(seg, atlas, "cigar with a finger, auto");
  ASSERT_EQ(atlas.charts.size(), 1u);
  const Chart& chart = atlas.charts[0];
  EXPECT_STREQ(chart_kind(chart), "component");
  EXPECT_LT(chart.distortion.l2_normalized, 1.05);
  EXPECT_NE(chart.notes.front().find("path(s) to cone tips"), std::string::npos) << chart.notes.front();
  EXPECT_TRUE(has_note(chart, "most stretched vertex")) << all_notes(chart);
}

// A body is cut to a disk along paths between its loops; on the knight seen along z with 8
// levels, one such disk squeezes a protrusion (78 relaxed). Slits from its most stretched
// vertices open it, on top of the cuts it already has.
TEST(Charts, SlitsOpenABodyOnTopOfItsCuts) {
  SegmentOptions so;
  so.field.axis = Eigen::Vector3d(0, 0, 1);
  so.levels = 8;
  const Segmentation base = segment_mesh(load("decimated-knight.off"), so);
  AtlasOptions o;
  o.chart.relax = true;
  o.layout = ChartLayout::Primitives;
  Segmentation plain_seg = base;
  const Atlas plain = build_atlas(plain_seg, o);
  const Chart* worst = &most_stretched(plain);
  ASSERT_EQ(worst->type, PrimitiveType::Body);
  EXPECT_GT(worst->distortion.l2_normalized, 10.0) << "the test needs a body its disk map crowds";
  o.stretch_threshold = 1.1;
  o.max_splits = 0;  // slits alone
  Segmentation seg = base;
  const Atlas atlas = build_atlas(seg, o);
  expect_atlas_valid(seg, atlas, "knight z 8");
  const Chart* same = chart_of(atlas, worst->primitive);
  ASSERT_NE(same, nullptr);
  EXPECT_GT(same->cuts.size(), worst->cuts.size()) << "slits come on top of the body's cuts";
  EXPECT_LE(same->distortion.l2_normalized, 1.1);
  EXPECT_TRUE(has_note(*same, "most stretched vertex")) << all_notes(*same);
}

// A gently bent plate with a row of 12 square holes across the height direction: one body with
// 14 loops, cut loop by loop into one injective disk with a cut per inner loop.
// A bent plate 4 long with rows of 10 or 11 holes (2 x 4 cells, some 1 x 4 at the ends), segmented along y
// with 2 levels: one body. Its cells are quads (two triangles of one polygon each).
Segmentation plate_with_holes(int hole_rows) {
  const int nx = 64, ny = 6 + 6 * hole_rows;
  TriMesh plate;
  plate.positions.resize((nx + 1) * (ny + 1), 3);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const double x = 4.0 * i / nx, y = 1.0 * j / 16;
      plate.positions.row(j * (nx + 1) + i) << x, y, 0.1 * std::sin(3 * x) * std::cos(2 * y);
    }
  std::vector<Eigen::Vector3i> faces;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      // Holes 2 cells wide every 6; each row shifted by 3 cells from the last, so that the
      // shortest way from a hole to the next row runs slantwise, across the quads' diagonals.
      const bool hole_row = j >= 6 && (j - 6) % 6 < 4;
      const int shifted = i + 3 * ((j - 6) / 6);
      if (hole_row && i >= 2 && i < 62 && (shifted % 6 == 1 || shifted % 6 == 2)) continue;
      const int a = j * (nx + 1) + i, b = a + 1, c = a + nx + 2, d = a + nx + 1;
      faces.push_back({a, b, c});
      faces.push_back({a, c, d});
    }
  plate.triangles.resize(static_cast<Eigen::Index>(faces.size()), 3);
  plate.polygon_ids.resize(static_cast<Eigen::Index>(faces.size()));
  for (size_t f = 0; f < faces.size(); ++f) {
    plate.triangles.row(static_cast<Eigen::Index>(f)) = faces[f].transpose();
    plate.polygon_ids[static_cast<Eigen::Index>(f)] = static_cast<int>(f / 2);
  }
  SegmentOptions so;
  so.field.axis = Eigen::Vector3d(0, 1, 0);
  so.levels = 2;
  return segment_mesh(plate, so);
}

TEST(Charts, ABodyWithManyLoopsEndsAsOneDisk) {
  // 12 loops: cut one map at a time (Section 3.1.2). 33 loops: joined by a tree of shortest
  // paths, cut at once. Either way no quad is cut in two (expect_atlas_valid).
  for (int rows : {1, 3}) {
    Segmentation seg = plate_with_holes(rows);
    ASSERT_EQ(seg.primitives.size(), 1u);
    const size_t loops = seg.primitives[0].loops.size();
    ASSERT_EQ(loops > 16, rows > 1) << loops << " loops";
    AtlasOptions o;
    o.chart.relax = true;
    const Atlas atlas = build_atlas(seg, o);
    expect_atlas_valid(seg, atlas, "plate with holes");
    ASSERT_EQ(atlas.charts.size(), 1u);
    const Chart& chart = atlas.charts[0];
    EXPECT_EQ(chart.cuts.size(), loops - 1);
    EXPECT_EQ(mesh_boundary_loops(build_topology(chart.mesh)).size(), 1u);
    EXPECT_LT(chart.distortion.l2_normalized, 1.05) << rows << " rows of holes";
    const bool tree = has_note(chart, "tree of shortest paths");
    EXPECT_EQ(tree, loops > 16) << rows << " rows of holes";
    if (!tree) continue;
    // Every cut joins a new loop to the tree by a shortest path: no longer than the hole
    // spacing allows (4 cells = 0.25 apart along a row, 2 cells = 0.125 between rows).
    double longest = 0;
    int diagonals = 0;  // edges across a quad: both x and y change
    for (const auto& cut : chart.cuts) {
      double length = 0;
      for (size_t i = 1; i < cut.size(); ++i) {
        const Eigen::RowVector3d step = seg.mesh.positions.row(cut[i]) - seg.mesh.positions.row(cut[i - 1]);
        length += step.norm();
        diagonals += step.x() != 0 && step.y() != 0;
      }
      longest = std::max(longest, length);
    }
    EXPECT_LT(longest, 0.5);
    EXPECT_EQ(diagonals, 0);
  }
}

// The quad horse with 40 one-quad holes, noise and a rotation (horse_quad.holes.off, from a
// stress run): cuts must find their way between the holes along quad edges. The rule against
// two path edges on one triangle made a search over vertices give up there and cut through a
// quad, which the OBJ export and the Blender operator refuse.
TEST(Charts, CutsFindTheirWayAroundQuadsBetweenManyHoles) {
  const TriMesh holes = load("horse_quad.holes.off");
  ASSERT_GT(holes.polygon_ids.size(), 0);
  for (int levels : {16, 48}) {
    SegmentOptions so;
    so.levels = levels;
    Segmentation seg = segment_mesh(holes, so);
    AtlasOptions o;
    o.layout = ChartLayout::Primitives;
    o.chart.relax = true;
    const Atlas atlas = build_atlas(seg, o);
    expect_atlas_valid(seg, atlas, std::to_string(levels) + " levels");
    for (const Chart& c : atlas.charts)
      for (const std::string& note : c.notes) EXPECT_EQ(note.find("diagonal"), std::string::npos) << note;
  }
}

// One primitive of every face of seg, as segment_mesh would never make it (tests of handles).
Primitive all_faces_primitive(const Segmentation& seg, int genus) {
  Primitive all;
  all.id = 0;
  all.component = 0;
  all.type = PrimitiveType::Cone;
  all.genus = genus;
  for (int f = 0; f < seg.mesh.num_faces(); ++f) all.faces.push_back(f);
  return all;
}

// segment_mesh leaves a handle in a primitive only when every split failed, and says so; the
// chart then cuts it open along a non-separating cycle and carries on as a body. Here the whole
// of a torus with one quad missing is made a single primitive by hand: genus 1, one loop.
TEST(Charts, APrimitiveWithAHandleIsCutOpenAlongACycle) {
  TriMesh torus_mesh = torus(1, 0.4, 24, 12);
  TriMesh open = torus_mesh;
  open.triangles.resize(torus_mesh.num_faces() - 2, 3);
  for (int f = 2; f < torus_mesh.num_faces(); ++f) open.triangles.row(f - 2) = torus_mesh.triangles.row(f);
  Segmentation seg = segment_mesh(open, SegmentOptions{});
  std::vector<BoundaryLoop> mesh_loops;
  for (const BoundaryLoop& loop : seg.loops)
    if (loop.primitive_b < 0) mesh_loops.push_back(loop);
  ASSERT_EQ(mesh_loops.size(), 1u);
  Primitive whole = all_faces_primitive(seg, 1);
  whole.loops = {0};
  mesh_loops[0].id = 0;
  mesh_loops[0].primitive_a = 0;
  seg.loops = mesh_loops;
  seg.primitives = {whole};
  seg.primitive_of_face.assign(seg.mesh.num_faces(), 0);
  ASSERT_FALSE(check_segmentation(seg).empty()) << "a genus-1 primitive breaks the guarantees";
  ChartOptions o;
  o.relax = true;
  const Chart chart = parameterize_primitive(seg, build_topology(seg.mesh), 0, o);
  EXPECT_TRUE(chart.injectivity.injective());
  const Topology t = build_topology(chart.mesh);
  EXPECT_EQ(mesh_boundary_loops(t).size(), 1u);
  EXPECT_EQ(euler_characteristic(t), 1) << "a disk";
  ASSERT_FALSE(chart.notes.empty());
  EXPECT_NE(chart.notes.front().find("handle cycle"), std::string::npos) << chart.notes.front();
  // The handle's cycle closes on itself; the two cuts joining the three loops follow.
  ASSERT_EQ(chart.cuts.size(), 3u);
  EXPECT_EQ(chart.cuts.front().front(), chart.cuts.front().back());
  EXPECT_LT(chart.distortion.l2_normalized, 1.2);

  // A whole closed torus as one primitive (no loop at all): cut along one cycle it is a tube,
  // which then goes the body's way, not the square cylinder's.
  Segmentation closed = segment_mesh(torus_mesh, SegmentOptions{});
  closed.loops.clear();
  closed.primitives = {all_faces_primitive(closed, 1)};
  closed.primitive_of_face.assign(closed.mesh.num_faces(), 0);
  const Chart tube = parameterize_primitive(closed, build_topology(closed.mesh), 0, o);
  EXPECT_TRUE(tube.injectivity.injective());
  const Topology tt = build_topology(tube.mesh);
  EXPECT_EQ(mesh_boundary_loops(tt).size(), 1u);
  EXPECT_EQ(euler_characteristic(tt), 1) << "a disk";
  EXPECT_LT(tube.distortion.l2_normalized, 1.2);

  // The single-chart layout cuts such a handle too, rather than refusing the component.
  const Atlas atlas = one_relaxed_chart(seg, "component with a handle");
  ASSERT_EQ(atlas.charts.size(), 1u);
  const Chart& whole_chart = atlas.charts[0];
  EXPECT_LT(whole_chart.primitive, 0);
  EXPECT_EQ(euler_characteristic(build_topology(whole_chart.mesh)), 1) << "a disk";
  EXPECT_TRUE(has_note(whole_chart, "component had genus 1: cut open along 1 handle cycle"));
}

// A cylinder of CGAL's b9_mesh.off (its primitive 42, 61 long thin triangles) whose cut left
// an edge between two cut vertices that are not neighbours on the cut, with a vertex of degree
// 3 inside the triangle they close: on the straight side of the rectangle that vertex and its
// three triangles mapped flat (3D areas 0.5-0.9, uv areas 1e-19), and one flipped once packed.
TEST(Charts, ACylinderCutHasNoChords) {
  Segmentation seg = segment_mesh(load("b9_cylinder.off"), SegmentOptions{});
  std::vector<BoundaryLoop> mesh_loops;
  for (const BoundaryLoop& loop : seg.loops)
    if (loop.primitive_b < 0) mesh_loops.push_back(loop);
  ASSERT_EQ(mesh_loops.size(), 2u);
  Primitive tube = all_faces_primitive(seg, 0);
  tube.type = PrimitiveType::Cylinder;
  tube.loops = {0, 1};
  for (int i = 0; i < 2; ++i) {
    mesh_loops[i].id = i;
    mesh_loops[i].primitive_a = 0;
  }
  seg.loops = mesh_loops;
  seg.primitives = {tube};
  seg.primitive_of_face.assign(seg.mesh.num_faces(), 0);
  ASSERT_TRUE(check_segmentation(seg).empty());
  const Topology t = build_topology(seg.mesh);
  for (const bool relax : {false, true}) {
    SCOPED_TRACE(relax ? "relaxed" : "rectangle");
    ChartOptions o;
    o.relax = relax;
    o.cylinder = CylinderDomain::Rectangle;
    const Chart chart = parameterize_primitive(seg, t, 0, o);
    ASSERT_EQ(chart.cuts.size(), 1u);
    const std::vector<int>& cut = chart.cuts[0];
    std::set<std::pair<int, int>> edges;
    for (int f = 0; f < seg.mesh.num_faces(); ++f)
      for (int k = 0; k < 3; ++k) {
        const int a = seg.mesh.triangles(f, k), b = seg.mesh.triangles(f, (k + 1) % 3);
        edges.insert({std::min(a, b), std::max(a, b)});
      }
    for (size_t i = 0; i < cut.size(); ++i)
      for (size_t j = i + 2; j < cut.size(); ++j)
        EXPECT_FALSE(edges.count({std::min(cut[i], cut[j]), std::max(cut[i], cut[j])})) << "chord " << i << "-" << j;
    EXPECT_TRUE(chart.injectivity.injective());
    EXPECT_EQ(chart.distortion.degenerate, 0);
    if (relax) {  // the fixed rectangle stretches these long triangles far more (L2 24)
      EXPECT_LT(chart.distortion.linf_normalized, 10);
      EXPECT_LT(chart.distortion.l2_normalized, 1.5);
    }
  }
}

// Surfaces of genus 1 to 3 riddled with holes, each made one primitive by hand: every handle
// must be cut open along a cycle that leaves the chart in one piece, so that it ends a disk.
// With the loops capped by faces, a cycle running along a loop or touching it twice was
// non-separating on the capped surface but cut the chart apart (CGAL's cheese.off fell into
// 43 pieces, then failed as "not a disk with holes").
TEST(Charts, HandleCyclesNeverCutAChartApart) {
  // With capped loops, 4 of these tori and every other case were cut apart.
  const std::pair<int, unsigned> cases[] = {{1, 1}, {1, 2}, {1, 3}, {1, 4}, {1, 5}, {1, 6}, {1, 7},
                                            {1, 8}, {1, 9}, {1, 10}, {2, 3}, {2, 5}, {3, 1}};
  for (const auto& [genus, seed] : cases) {
    SCOPED_TRACE("genus " + std::to_string(genus) + ", seed " + std::to_string(seed));
    const TriMesh whole = genus == 1 ? torus(1, 0.4, 24, 8) : genus_surface(genus, 16);
    // Holes of one or two faces that share no vertex (so none is pinched), until a fifth of
    // the faces are gone: most vertices end on a loop, and many handles have no cycle inside.
    std::mt19937 rng(seed);
    std::vector<char> drop(whole.num_faces(), 0), used(whole.num_vertices(), 0);
    const Topology wt = build_topology(whole);
    for (int tries = 0, dropped = 0; dropped < whole.num_faces() / 5 && tries < 100000; ++tries) {
      const int f = static_cast<int>(rng() % whole.num_faces());
      std::vector<int> hole{f};
      if (rng() % 2) hole.push_back(he_face(wt.twin[3 * f + static_cast<int>(rng() % 3)]));
      bool free = true;
      for (int h : hole)
        for (int k = 0; k < 3; ++k) free = free && !used[whole.triangles(h, k)];
      if (!free) continue;
      for (int h : hole) {
        drop[h] = 1;
        ++dropped;
        for (int k = 0; k < 3; ++k) used[whole.triangles(h, k)] = 1;
      }
    }
    TriMesh holed = whole;
    holed.triangles.resize(0, 3);
    std::vector<Eigen::Vector3i> kept;
    for (int f = 0; f < whole.num_faces(); ++f)
      if (!drop[f]) kept.push_back(whole.triangles.row(f).transpose());
    holed.triangles.resize(static_cast<Eigen::Index>(kept.size()), 3);
    for (size_t f = 0; f < kept.size(); ++f) holed.triangles.row(static_cast<Eigen::Index>(f)) = kept[f].transpose();
    Segmentation seg = segment_mesh(holed, SegmentOptions{});
    ASSERT_EQ(seg.components.size(), 1u);
    const Topology t = build_topology(seg.mesh);
    const auto loops = mesh_boundary_loops(t);
    const int g = (2 - euler_characteristic(t) - static_cast<int>(loops.size())) / 2;
    ASSERT_EQ(g, genus);
    seg.primitives = {all_faces_primitive(seg, g)};
    seg.primitive_of_face.assign(seg.mesh.num_faces(), 0);
    seg.loops.clear();
    for (size_t l = 0; l < loops.size(); ++l) {
      BoundaryLoop loop;
      loop.id = static_cast<int>(l);
      loop.primitive_a = 0;
      for (int v : loops[l]) loop.vertices.push_back(v);
      seg.loops.push_back(loop);
      seg.primitives[0].loops.push_back(static_cast<int>(l));
    }
    // The first candidate itself, before cut_handles could check it: the faces stay joined
    // across every edge off the cycle.
    const std::vector<int> cycle = detail::handle_cycle(seg.mesh, t, 0);
    ASSERT_GE(cycle.size(), 3u);
    std::set<std::pair<int, int>> on_cycle;
    for (size_t i = 0; i < cycle.size(); ++i)
      on_cycle.insert(std::minmax(cycle[i], cycle[(i + 1) % cycle.size()]));
    UnionFind joined(seg.mesh.num_faces());
    for (int h = 0; h < 3 * seg.mesh.num_faces(); ++h)
      if (t.twin[h] >= 0 && !on_cycle.count(std::minmax(t.tail[h], he_head(t, h)))) joined.unite(he_face(h), he_face(t.twin[h]));
    int pieces = 0;
    for (int f = 0; f < seg.mesh.num_faces(); ++f) pieces += joined.find(f) == f;
    EXPECT_EQ(pieces, 1) << "the first cycle cuts the chart apart";
    ChartOptions o;
    o.relax = false;
    const Chart chart = parameterize_primitive(seg, t, 0, o);
    EXPECT_TRUE(has_note(chart, "cut open along " + std::to_string(g) + " handle cycle(s)")) << chart.notes.front();
    const Topology ct = build_topology(chart.mesh);
    EXPECT_EQ(face_components(ct).count, 1);
    EXPECT_EQ(euler_characteristic(ct), 1) << "a disk";
    EXPECT_TRUE(chart.injectivity.injective());
  }
}

// CGAL's cactus under height along z: one cylinder holds the arms as protrusions, and its
// rectangle's barycentric map is crowded beyond what relaxation undoes (L2 39,102, L∞ 565,707).
// Cut open it is a disk, mapped as a body is: a conformal start and slits from the arms.
TEST(Charts, ACrowdedCylinderIsMappedAsABody) {
  Segmentation seg = segment_mesh(load("cactus.off"), height_z(16));
  AtlasOptions o;
  o.chart.relax = true;
  o.layout = ChartLayout::Primitives;
  o.stretch_threshold = 1.1;  // the front-ends' default, which slits aim at
  const Atlas atlas = build_atlas(seg, o);
  expect_atlas_valid(seg, atlas, "cactus");
  int crowded = 0;
  for (const Chart& c : atlas.charts) {
    if (c.type != PrimitiveType::Cylinder || !has_note(c, "mapped as a body")) continue;
    ++crowded;
    EXPECT_TRUE(has_note(c, "cut from its most stretched vertex")) << "the arms are slit open";
    EXPECT_LT(c.distortion.l2_normalized, 1.1);
    EXPECT_LT(c.distortion.linf_normalized, 3);
  }
  EXPECT_EQ(crowded, 1);
  EXPECT_LT(atlas.total.l2_normalized, 1.05);
}

// An adaptive split is kept only if its pieces together (the root of their area-weighted mean
// squared L2) come out below the chart they replace. CGAL's couplingdown under height along z
// had a body at 2.42 split into three pieces, one of them at 7.43; the atlas ended at 4.84.
TEST(Charts, AdaptiveSplitsThatRaiseTheStretchAreTakenBack) {
  Segmentation seg = segment_mesh(load("couplingdown.off"), height_z(16));
  const Atlas atlas = build_atlas(seg, relaxed_with_splits());
  expect_atlas_valid(seg, atlas, "couplingdown");
  EXPECT_TRUE(check_segmentation(seg).empty());
  int taken_back = 0;
  for (const std::string& note : atlas.notes) taken_back += note.find(": taken back") != std::string::npos;
  EXPECT_GE(taken_back, 1);
  // Every primitive has its chart, or the disks grown from it where those stretch less
  // (grow_disks.h).
  std::set<int> charted;
  for (const Chart& c : atlas.charts) {
    ASSERT_GE(c.primitive, 0);
    ASSERT_LT(c.primitive, static_cast<int>(seg.primitives.size()));
    charted.insert(c.primitive);
  }
  EXPECT_EQ(charted.size(), seg.primitives.size());
  EXPECT_LT(atlas.total.l2_normalized, 2.5);
}

// The mesh with each vertex where separate fans of faces meet split into one per fan (the
// repair MeshLab makes: pymeshlab's sample cow is tests/data/cow.obj so mended).
TriMesh split_pinched_vertices(TriMesh mesh) {
  std::vector<std::vector<int>> faces_of(mesh.num_vertices());
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) faces_of[mesh.triangles(f, k)].push_back(f);
  std::vector<Eigen::RowVector3d> added;
  for (int v = 0; v < static_cast<int>(faces_of.size()); ++v) {
    const std::vector<int>& star = faces_of[v];
    UnionFind fans(static_cast<int>(star.size()));
    for (size_t i = 0; i < star.size(); ++i)
      for (size_t j = i + 1; j < star.size(); ++j) {
        int shared = 0;  // vertices of the two faces besides v in common: an edge out of v
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b)
            shared += mesh.triangles(star[i], a) != v && mesh.triangles(star[i], a) == mesh.triangles(star[j], b);
        if (shared > 0) fans.unite(static_cast<int>(i), static_cast<int>(j));
      }
    std::map<int, int> vertex_of_fan;
    for (size_t i = 0; i < star.size(); ++i) {
      const int fan = fans.find(static_cast<int>(i));
      if (vertex_of_fan.empty()) vertex_of_fan[fan] = v;
      if (!vertex_of_fan.count(fan)) {
        vertex_of_fan[fan] = mesh.num_vertices() + static_cast<int>(added.size());
        added.push_back(mesh.positions.row(v));
      }
      for (int k = 0; k < 3; ++k)
        if (mesh.triangles(star[i], k) == v) mesh.triangles(star[i], k) = vertex_of_fan[fan];
    }
  }
  const Eigen::Index n = mesh.positions.rows();
  mesh.positions.conservativeResize(n + static_cast<Eigen::Index>(added.size()), 3);
  for (size_t i = 0; i < added.size(); ++i) mesh.positions.row(n + static_cast<Eigen::Index>(i)) = added[i];
  return mesh;
}

// A cone holds the protrusions that f has no extremum on: the cow's legs and head, under height
// along its length, are all in its largest cone, each slit open from its most stretched vertex.
// When a cone had four slits in all (its tip's and three) that chart stayed at 1.110 and was
// grown into 141 disks instead; now a fifth takes it to 1.030: one chart, and five in the atlas.
TEST(Charts, AConeIsSlitOpenOnceForEachProtrusion) {
  Segmentation seg = segment_mesh(split_pinched_vertices(load("cow.obj")), SegmentOptions{});
  ASSERT_TRUE(check_segmentation(seg).empty());
  AtlasOptions o = relaxed_with_splits();
  o.layout = ChartLayout::Auto;
  const Atlas atlas = build_atlas(seg, o);
  expect_atlas_valid(seg, atlas, "cow");
  EXPECT_LE(atlas.charts.size(), seg.primitives.size());
  const auto largest = std::max_element(atlas.charts.begin(), atlas.charts.end(), [](const Chart& a, const Chart& b) {
    return a.mesh.num_faces() < b.mesh.num_faces();
  });
  EXPECT_EQ(largest->type, PrimitiveType::Cone);
  EXPECT_GE(largest->cuts.size(), 5u);
  EXPECT_GT(largest->mesh.num_faces(), seg.mesh.num_faces() * 3 / 4);
  EXPECT_LE(atlas.total.l2_normalized, 1.1);
}

// A sphere under radial noise of three tenths of its radius (tests/data/noisy_sphere.off, 5,120
// faces): the 16 splits are spent with the atlas still above the threshold (1.123 in 216
// charts before), and its charts above it are grown into disks, worst first, until the atlas
// is within it.
TEST(Charts, ChartsAboveTheThresholdAreGrownAsDisksOnceTheSplitsAreSpent) {
  const TriMesh noisy = load("noisy_sphere.off");
  Segmentation seg = segment_mesh(noisy, SegmentOptions{});
  AtlasOptions o = relaxed_with_splits();
  o.layout = ChartLayout::Auto;
  const Atlas atlas = build_atlas(seg, o);
  expect_atlas_valid(seg, atlas, "noisy sphere");
  int spent = 0;
  for (const std::string& note : atlas.notes) spent += note.find("splits spent and the atlas above") != std::string::npos;
  EXPECT_GE(spent, 1);
  EXPECT_LE(atlas.total.l2_normalized, 1.1);
  // Only as many as that takes: every chart above the threshold grown gave 590 charts.
  EXPECT_LT(atlas.charts.size(), 400u);
  // On the fixed circle the atlas stays far above the threshold: each chart is tried once, not
  // the pieces grown from it again (they come back whole), nor after max_splits 0.
  AtlasOptions fixed = relaxed_with_splits();
  fixed.chart.relax = false;
  fixed.max_splits = 1;
  Segmentation fixed_seg = segment_mesh(noisy, SegmentOptions{});
  const Atlas circles = build_atlas(fixed_seg, fixed);
  expect_atlas_valid(fixed_seg, circles, "noisy sphere, fixed circles");
  EXPECT_GT(circles.total.l2_normalized, 1.1);
  int tried = 0;
  for (const std::string& note : circles.notes) tried += note.find("splits spent") != std::string::npos;
  EXPECT_GE(tried, 1);
  EXPECT_LT(tried, 50);
  // Nor are grown circles grown again in pieces of half their area, which only multiplies them.
  EXPECT_LT(circles.charts.size(), 800u);
  fixed.max_splits = 0;
  Segmentation unsplit_seg = segment_mesh(noisy, SegmentOptions{});
  const Atlas unsplit = build_atlas(unsplit_seg, fixed);
  EXPECT_EQ(unsplit.charts.size(), unsplit_seg.primitives.size());
}

// A chart that no contour of f splits, a primitive that kept 52 handles of a wireframe's
// struts: disks grown on it replace it (its chart cut open along the handles stretched 2.30),
// whole polygons and all, and every other chart no contour splits gets the same chance (a
// tube of long thin triangles, b9_cylinder, 1.50 -> 1.01). Triangulated, a wireframe's struts
// make developable disks that wind round them and overlap flat: they are grown again into
// pieces of at most half their area (cylinder_wireframe_tri, 1.13 -> 1.00).
TEST(Charts, ChartsNoContourSplitsAreGrownAsDisks) {
  for (const char* name :
       {"ico_wireframe.off", "b9_cylinder.off", "cylinder_wireframe.off", "cylinder_wireframe_tri.off"}) {
    SCOPED_TRACE(name);
    Segmentation seg = segment_mesh(load(name), SegmentOptions{});
    AtlasOptions o = relaxed_with_splits();
    o.layout = ChartLayout::Auto;
    const Atlas atlas = build_atlas(seg, o);
    expect_atlas_valid(seg, atlas, name);
    int grown = 0;
    for (const std::string& note : atlas.notes) grown += note.find("disk charts of bounded curvature instead") != std::string::npos;
    EXPECT_GE(grown, 1);
    int grown_charts = 0;
    for (const Chart& c : atlas.charts) grown_charts += has_note(c, "a disk grown from primitive");
    EXPECT_GT(grown_charts, 1);
    EXPECT_LT(atlas.total.l2_normalized, 1.1);
  }
}

// A wireframe's struts leave 52 handles in one primitive: it is charted as grown disks at once,
// not cut open along them first, and its component is not tried as one chart. Without a stretch
// threshold (no charts of last resort) the primitive is cut open as before.
TEST(Charts, PrimitivesWithManyHandlesGoStraightToGrownDisks) {
  Segmentation seg = segment_mesh(load("ico_wireframe.off"), SegmentOptions{});
  const auto most_handles = std::max_element(seg.primitives.begin(), seg.primitives.end(),
                                             [](const Primitive& a, const Primitive& b) { return a.genus < b.genus; });
  ASSERT_GT(most_handles->genus, 16);
  const int handle_primitive = most_handles->id;
  AtlasOptions o = relaxed_with_splits();
  o.layout = ChartLayout::Auto;
  Segmentation auto_seg = seg;
  const Atlas atlas = build_atlas(auto_seg, o);
  expect_atlas_valid(auto_seg, atlas, "ico_wireframe");
  auto atlas_note = [&](const std::string& fragment) {
    return std::any_of(atlas.notes.begin(), atlas.notes.end(),
                       [&](const std::string& n) { return n.find(fragment) != std::string::npos; });
  };
  EXPECT_TRUE(atlas_note("too many for one chart cut open along them"));
  EXPECT_TRUE(atlas_note("primitive " + std::to_string(handle_primitive) + " kept " +
                         std::to_string(most_handles->genus) + " handles (more than 16): grown into"));
  int from_handles = 0;
  for (const Chart& c : atlas.charts) {
    EXPECT_FALSE(has_note(c, "had genus")) << "a chart was cut open along handle cycles";
    if (c.primitive == handle_primitive) {
      ++from_handles;
      EXPECT_TRUE(has_note(c, "a disk grown from primitive"));
    }
  }
  EXPECT_GT(from_handles, 16);
  size_t covered = 0;
  for (const Chart& c : atlas.charts) covered += c.face_source.size();
  EXPECT_EQ(covered, static_cast<size_t>(seg.mesh.num_faces()));
  EXPECT_LT(atlas.total.l2_normalized, 1.1);

  ChartOptions plain;
  plain.relax = true;
  const Chart cut_open = parameterize_primitive(seg, build_topology(seg.mesh), handle_primitive, plain);
  EXPECT_TRUE(has_note(cut_open, "primitive had genus " + std::to_string(most_handles->genus) + ": cut open along"));
}

// On a quad mesh a handle's cycle runs along the quads' edges: one along a diagonal would give
// the quad's two triangles different uvs at its corners, which neither the OBJ export nor a
// Blender face corner can hold (CGAL's double-torus-3-holes.off failed so). The torus of quads
// as one closed primitive, and the whole mesh as one chart.
TEST(Charts, HandleCyclesOfAQuadMeshKeepOffTheDiagonals) {
  const int nu = 24, nv = 12;
  TriMesh quads = torus(1, 0.4, nu, nv);
  quads.polygon_ids.resize(quads.num_faces());
  for (int f = 0; f < quads.num_faces(); ++f) quads.polygon_ids[f] = f / 2;  // add_quad's two triangles
  // Vertex at(i, j) = i * nv + j; a quad's diagonal changes both i and j.
  auto diagonal_steps = [&](const std::vector<std::vector<int>>& cuts) {
    int n = 0;
    for (const auto& cut : cuts)
      for (size_t k = 1; k < cut.size(); ++k) n += cut[k - 1] / nv != cut[k] / nv && cut[k - 1] % nv != cut[k] % nv;
    return n;
  };
  Segmentation seg = segment_mesh(quads, SegmentOptions{});
  ASSERT_EQ(seg.mesh.num_vertices(), nu * nv);
  seg.loops.clear();
  seg.primitives = {all_faces_primitive(seg, 1)};
  seg.primitive_of_face.assign(seg.mesh.num_faces(), 0);
  ChartOptions o;
  o.relax = true;
  const Chart tube = parameterize_primitive(seg, build_topology(seg.mesh), 0, o);
  EXPECT_TRUE(tube.injectivity.injective());
  ASSERT_FALSE(tube.cuts.empty());
  EXPECT_TRUE(has_note(tube, "primitive had genus 1: cut open along 1 handle cycle"));
  EXPECT_EQ(diagonal_steps(tube.cuts), 0);

  const Atlas atlas = one_relaxed_chart(seg, "quad torus as one primitive");
  ASSERT_EQ(atlas.charts.size(), 1u);
  EXPECT_TRUE(has_note(atlas.charts[0], "component had genus 1: cut open along 1 handle cycle"));
  EXPECT_EQ(diagonal_steps(atlas.charts[0].cuts), 0);

  // Written as OBJ the quads stay quads; one whose two triangles disagree on a corner's uv (as
  // where a cut found no way but a diagonal) is written as its two triangles, which keep both.
  auto f_lines = [](const std::string& obj) {
    int n = 0;
    for (size_t at = obj.find("\nf "); at != std::string::npos; at = obj.find("\nf ", at + 1)) ++n;
    return n;
  };
  report::UvObjStats whole, stats;
  const std::string whole_obj = report::uv_obj_polygons(seg, quads, atlas, &whole);
  EXPECT_EQ(f_lines(whole_obj), nu * nv);
  EXPECT_EQ(whole.polygons_split_by_seams, 0);
  EXPECT_EQ(whole.polygons_written_as_triangles, 0);
  // Read back, every quad splits into the triangles its UVs were made on (add_quad's (a, b, c)
  // and (a, c, d), where ear clipping from the first corner would cut the other diagonal).
  {
    const std::string path = (std::filesystem::temp_directory_path() / "paragraph_quad_torus_uv.obj").string();
    write_file_atomic(path, whole_obj);
    const TriMesh back = read_mesh(path);
    std::filesystem::remove(path);
    auto triangles_of_polygons = [](const TriMesh& m, const Eigen::VectorXi& polygon) {
      std::map<int, std::set<std::array<int, 3>>> out;
      for (int f = 0; f < m.num_faces(); ++f) {
        std::array<int, 3> t{m.triangles(f, 0), m.triangles(f, 1), m.triangles(f, 2)};
        std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
        out[polygon[f]].insert(t);
      }
      return out;
    };
    Eigen::VectorXi polygon_of_segmented(seg.mesh.num_faces());
    for (int f = 0; f < seg.mesh.num_faces(); ++f) polygon_of_segmented[f] = quads.polygon_of(seg.source_face[f]);
    ASSERT_EQ(back.num_faces(), seg.mesh.num_faces());
    EXPECT_EQ(triangles_of_polygons(back, back.polygon_ids), triangles_of_polygons(seg.mesh, polygon_of_segmented));
  }
  Atlas split = atlas;
  const int shared = seg.mesh.triangles(1, 0);  // add_quad's triangles (a, b, c) and (a, c, d)
  ASSERT_EQ(seg.mesh.triangles(0, 0), shared);
  split.corner_uv.row(3) += Eigen::RowVector2d(1e-3, 0);
  const std::string obj = report::uv_obj_polygons(seg, quads, split, &stats);
  EXPECT_EQ(stats.polygons_split_by_seams, 1);
  EXPECT_EQ(f_lines(obj), nu * nv + 1);
  EXPECT_EQ(stats.uvs, whole.uvs + 1);
}

TEST(Charts, ExactModeOnClusteredValuesMakesNoSlivers) {
  // Three nearly flat turns of a ring sampled alike on every turn: under height its vertex
  // values come in near-equal clusters, one member per turn. A contour level between two
  // members of a cluster used to split edges 1e-16 from their ends, and once packed such a
  // triangle flipped.
  const int around = 900, across = 12;
  TriMesh ring;
  ring.positions.resize((around + 1) * (across + 1), 3);
  for (int i = 0; i <= around; ++i)
    for (int j = 0; j <= across; ++j) {
      const double t = 6 * M_PI * i / around, r = 0.2 + 0.8 * j / across;
      ring.positions.row(i * (across + 1) + j) << r * std::cos(t), r * std::sin(t), 0.005 * t;
    }
  ring.triangles.resize(2 * around * across, 3);
  for (int i = 0, f = 0; i < around; ++i)
    for (int j = 0; j < across; ++j) {
      const int a = i * (across + 1) + j, b = a + across + 1;
      ring.triangles.row(f++) << a, b, b + 1;
      ring.triangles.row(f++) << a, b + 1, a + 1;
    }
  double mean_edge = 0;
  for (int f = 0; f < ring.num_faces(); ++f)
    mean_edge += (ring.positions.row(ring.triangles(f, 0)) - ring.positions.row(ring.triangles(f, 1))).norm();
  mean_edge /= ring.num_faces();
  for (int levels : {8, 32}) {
    SegmentOptions so;
    so.boundary = BoundaryMode::Exact;
    so.levels = levels;
    Segmentation seg = segment_mesh(ring, so);
    double shortest = std::numeric_limits<double>::infinity();
    for (int f = 0; f < seg.mesh.num_faces(); ++f)
      for (int c = 0; c < 3; ++c)
        shortest = std::min(shortest, (seg.mesh.positions.row(seg.mesh.triangles(f, c)) -
                                       seg.mesh.positions.row(seg.mesh.triangles(f, (c + 1) % 3))).norm());
    EXPECT_GT(shortest, 2e-4 * mean_edge) << levels << " levels";
    AtlasOptions o;
    o.chart.relax = true;
    o.layout = ChartLayout::Auto;
    o.stretch_threshold = 1.1;
    const Atlas atlas = build_atlas(seg, o);
    expect_atlas_valid(seg, atlas, "helix ring exact " + std::to_string(levels));
    EXPECT_LT(atlas.total.l2_normalized, 1.1) << levels << " levels";
  }
}

TEST(Charts, LargeChartsMapThroughACoarseChartAboutAsWellAsAtFullSize) {
  // coarse_chart_vertices scaled down to these meshes: a torus as one chart (12,800 vertices,
  // cut to a disk through a coarse cut map, then mapped as a disk) and a tube (29,000
  // vertices, a cylinder cut open onto the square) go through a coarse chart.
  struct Case {
    const char* name;
    TriMesh mesh;
    ChartLayout layout;
  };
  const Case cases[] = {{"torus 160x80", torus(1.0, 0.4, 160, 80), ChartLayout::Components},
                        {"tube 120x240", open_cylinder(120, 240), ChartLayout::Primitives}};
  for (const Case& test : cases) {
    Segmentation seg = segment_mesh(test.mesh, height_z(16));
    AtlasOptions full;
    full.layout = test.layout;
    full.chart.relax = true;
    full.chart.coarse_chart_vertices = 0;
    AtlasOptions coarse = full;
    coarse.chart.coarse_chart_vertices = 5000;
    const Atlas reference = build_atlas(seg, full), atlas = build_atlas(seg, coarse);
    expect_atlas_valid(seg, atlas, test.name);
    ASSERT_EQ(atlas.charts.size(), reference.charts.size()) << test.name;
    int through_coarse = 0;
    for (size_t i = 0; i < atlas.charts.size(); ++i) {
      const Chart& c = atlas.charts[i];
      const std::string chart = std::string(test.name) + ", chart " + std::to_string(i) + " (" + chart_kind(c) + ")";
      through_coarse += has_note(c, "relaxed as a coarse chart");
      EXPECT_LT(c.distortion.l2_normalized, reference.charts[i].distortion.l2_normalized + 0.01) << chart;
      // The band along the boundary is relaxed at full size: without it the torus's worst
      // triangle, on the boundary, was twice as stretched as at full size.
      EXPECT_LT(c.distortion.linf_normalized, 1.25 * reference.charts[i].distortion.linf_normalized) << chart;
      if (c.type != PrimitiveType::Cylinder || c.primitive < 0) continue;
      // The strip still closes: the cut copies kept the coarse chart's one translation.
      ASSERT_FALSE(c.cut_copies.empty()) << chart;
      const Eigen::Vector2d shift = (c.uv.row(c.cut_copies[0].second) - c.uv.row(c.cut_copies[0].first)).transpose();
      for (const auto& [a, b] : c.cut_copies) {
        const Eigen::Vector2d d = (c.uv.row(b) - c.uv.row(a)).transpose();
        EXPECT_LT(std::min((d - shift).norm(), (d + shift).norm()), 1e-9 * shift.norm()) << chart;
      }
    }
    EXPECT_EQ(through_coarse, 1) << test.name;
  }
}

TEST(Charts, ComponentsJoinTheirLoopsByOneTree) {
  // A component's loops are joined by one tree of shortest paths, not a map per loop: fertility
  // as one chart (genus 4, 8 loops after its contour and tip cuts) had 1.061 that way, bob
  // (genus 1, 2 loops: the cylinder cut of Section 3.1.1) 1.036.
  struct Case {
    const char* name;
    size_t loops;
    double max_l2;
  };
  for (const Case& k : {Case{"fertility.off", 8, 1.045}, Case{"bob_tri.obj", 2, 1.032}}) {
    Segmentation seg = segment_mesh(load(k.name), SegmentOptions{});
    const Atlas atlas = one_relaxed_chart(seg, k.name);
    ASSERT_EQ(atlas.charts.size(), 1u);
    const Chart& chart = atlas.charts[0];
    EXPECT_TRUE(has_note(chart, std::to_string(k.loops) + " boundary loops joined by a tree of shortest paths (as for every one-chart component)"))
        << k.name;
    EXPECT_EQ(mesh_boundary_loops(build_topology(chart.mesh)).size(), 1u) << k.name;
    EXPECT_LT(chart.distortion.l2_normalized, k.max_l2) << k.name;
  }
}

// Where the primitive to split kept a handle, its pieces may keep it too: of the contours that
// split it, the one whose pieces keep the fewest handles is taken, not the first. On CGAL's
// cheese along z (one handle left in a body of 239 loops) the first left the handle in a piece of
// 7,012 faces at L2 1.91, and the atlas at 1.49 instead of 1.08. Splits are also allowed at all
// beside a primitive with handles (split_primitive answers for what it breaks).
TEST(Charts, SplitsOfAPrimitiveWithAHandleKeepTheFewestHandles) {
  Segmentation seg = segment_mesh(load("cheese.off"), height_z(16));
  int handles = 0;
  for (const auto& p : seg.primitives) handles += p.genus;
  ASSERT_GT(handles, 0) << "every handle is cut now: this test needs another segmentation that keeps one";
  const Atlas atlas = build_atlas(seg, relaxed_with_splits());
  expect_atlas_valid(seg, atlas, "cheese.off along z");
  int kept = 0;
  for (const auto& p : seg.primitives) kept += p.genus;
  EXPECT_LE(kept, handles);
  EXPECT_LT(atlas.total.l2_normalized, 1.2);
}
