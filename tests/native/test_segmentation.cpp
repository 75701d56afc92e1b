// Segmentation guarantees on synthetic shapes and real meshes: every primitive connected,
// genus 0, k >= 1 loops matching its type, faces covered once, loops shared by two primitives,
// and Reeb graph cycles == genus on closed orientable surfaces.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <sstream>
#include <string>

#include <Eigen/Geometry>

#include "paragraph/errors.h"
#include "paragraph/mesh/io.h"
#include "paragraph/mesh/shapes.h"
#include "paragraph/reeb/reeb_graph.h"
#include "paragraph/segment/segmentation.h"

using namespace paragraph;

namespace {

std::map<PrimitiveType, int> count_types(const Segmentation& seg) {
  std::map<PrimitiveType, int> n;
  for (const auto& p : seg.primitives) ++n[p.type];
  return n;
}

int total_cycles(const Segmentation& seg) {
  int c = 0;
  for (const auto& comp : seg.components) c += comp.reeb.cycles;
  return c;
}

int total_genus(const Segmentation& seg) {
  int g = 0;
  for (const auto& comp : seg.components) g += comp.genus;
  return g;
}

void expect_guarantees(const Segmentation& seg, const std::string& what) {
  const auto problems = check_segmentation(seg);
  for (const auto& p : problems) ADD_FAILURE() << what << ": " << p;
  for (const auto& comp : seg.components)
    if (comp.boundary_loops == 0) EXPECT_EQ(comp.reeb.cycles, comp.genus) << what << " component " << comp.component;
}

SegmentOptions height_along(Eigen::Vector3d axis, int levels = 16) {
  SegmentOptions o;
  o.field.kind = FieldKind::Height;
  o.field.axis = axis;
  o.levels = levels;
  return o;
}

TriMesh load(const std::string& name) { return read_mesh(std::string(PARAGRAPH_TEST_DATA) + "/" + name); }

// The median over a primitive's faces of f at their centroids: a contour through its middle.
double median_f(const Segmentation& seg, int prim) {
  std::vector<double> values;
  for (int f : seg.primitives[prim].faces)
    values.push_back((seg.field[seg.mesh.triangles(f, 0)] + seg.field[seg.mesh.triangles(f, 1)] +
                      seg.field[seg.mesh.triangles(f, 2)]) / 3);
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

}  // namespace

TEST(Segmentation, SphereGivesTwoCones) {
  for (int levels : {0, 1, 2, 8, 31}) {
    const Segmentation seg = segment_mesh(paragraph::uv_sphere(24, 32), height_along({0, 0, 1}, levels));
    expect_guarantees(seg, "sphere levels " + std::to_string(levels));
    auto n = count_types(seg);
    EXPECT_EQ(seg.primitives.size(), 2u) << "levels " << levels;
    EXPECT_EQ(n.count(PrimitiveType::Cone) ? n.at(PrimitiveType::Cone) : 0, 2) << "levels " << levels;
    EXPECT_EQ(total_cycles(seg), 0);
  }
}

TEST(Segmentation, VerticalTorusUnderHeight) {
  const Segmentation seg = segment_mesh(paragraph::torus(1.0, 0.4, 48, 24), height_along({0, 0, 1}, 16));
  expect_guarantees(seg, "torus");
  auto n = count_types(seg);
  EXPECT_EQ(n[PrimitiveType::Cone], 2);
  EXPECT_EQ(n[PrimitiveType::Cylinder], 2);
  EXPECT_EQ(n[PrimitiveType::Body], 2);
  EXPECT_EQ(total_cycles(seg), 1);
  // The shape graph: cones and cylinders attach to bodies only.
  for (const auto& loop : seg.loops) {
    ASSERT_GE(loop.primitive_b, 0);
    const auto ta = seg.primitives[loop.primitive_a].type, tb = seg.primitives[loop.primitive_b].type;
    EXPECT_TRUE(ta == PrimitiveType::Body || tb == PrimitiveType::Body);
  }
}

TEST(Segmentation, OpenShapes) {
  const Segmentation cyl = segment_mesh(paragraph::open_cylinder(12, 24), height_along({0, 0, 1}, 8));
  expect_guarantees(cyl, "open cylinder");
  ASSERT_EQ(cyl.primitives.size(), 1u);
  EXPECT_EQ(cyl.primitives[0].type, PrimitiveType::Cylinder);
  const Segmentation disk = segment_mesh(paragraph::disk(10, 24), height_along({1, 0, 0}, 8));
  expect_guarantees(disk, "disk");
  ASSERT_EQ(disk.primitives.size(), 1u);
  EXPECT_EQ(disk.primitives[0].type, PrimitiveType::Cone);
}

TEST(Segmentation, DoubleTorusEveryField) {
  const TriMesh mesh = paragraph::double_torus(28);
  for (FieldKind kind : {FieldKind::Height, FieldKind::Distance, FieldKind::Geodesic,
                         FieldKind::IntegralGeodesic, FieldKind::CurvatureExtrema}) {
    SegmentOptions o;
    o.field.kind = kind;
    o.levels = 12;
    const Segmentation seg = segment_mesh(mesh, o);
    expect_guarantees(seg, "double torus field " + std::to_string(static_cast<int>(kind)));
    EXPECT_EQ(total_genus(seg), 2);
    EXPECT_EQ(total_cycles(seg), 2);
  }
}

TEST(Segmentation, ComponentsAreSegmentedApart) {
  const Segmentation seg = segment_mesh(paragraph::two_spheres(), height_along({0, 0, 1}, 6));
  expect_guarantees(seg, "two spheres");
  ASSERT_EQ(seg.components.size(), 2u);
  for (const auto& comp : seg.components) EXPECT_EQ(comp.primitives.size(), 2u);
}

TEST(Segmentation, InterleavedComponentsKeepTheirTopology) {
  // A torus and an open cylinder in one mesh, their faces interleaved and their vertices
  // numbered backwards: each component's half-edges (taken from the whole mesh's, renumbered)
  // must still give the torus one cycle and the tube its two boundary loops.
  const TriMesh a = paragraph::torus(1.0, 0.35, 24, 12), b = paragraph::open_cylinder(6, 16);
  TriMesh mesh;
  const int na = a.num_vertices(), nb = b.num_vertices(), n = na + nb;
  mesh.positions.resize(n, 3);
  for (int v = 0; v < na; ++v) mesh.positions.row(n - 1 - v) = a.positions.row(v);
  for (int v = 0; v < nb; ++v) mesh.positions.row(n - 1 - (na + v)) = b.positions.row(v) + Eigen::RowVector3d(4, 0, 0);
  std::vector<Eigen::RowVector3i> faces;
  for (int f = 0; f < std::max(a.num_faces(), b.num_faces()); ++f) {
    if (f < a.num_faces()) faces.push_back((n - 1) - a.triangles.row(f).array());
    if (f < b.num_faces()) faces.push_back((n - 1 - na) - b.triangles.row(f).array());
  }
  mesh.triangles.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) mesh.triangles.row(static_cast<Eigen::Index>(f)) = faces[f];
  const Segmentation seg = segment_mesh(mesh, height_along({0, 0, 1}, 8));
  expect_guarantees(seg, "torus and tube");
  ASSERT_EQ(seg.components.size(), 2u);
  int genus = 0, loops = 0;
  for (const auto& comp : seg.components) {
    genus += comp.genus;
    loops += comp.boundary_loops;
  }
  EXPECT_EQ(genus, 1);
  EXPECT_EQ(loops, 2);
  EXPECT_EQ(total_cycles(seg), 1);
}

TEST(Segmentation, ExactModeInsertsContours) {
  const TriMesh mesh = paragraph::torus(1.0, 0.4, 32, 16);
  SegmentOptions o = height_along({0, 0, 1}, 10);
  o.boundary = BoundaryMode::Exact;
  const Segmentation seg = segment_mesh(mesh, o);
  expect_guarantees(seg, "exact torus");
  EXPECT_GT(seg.mesh.num_faces(), mesh.num_faces());
  EXPECT_EQ(seg.source_face.size(), static_cast<size_t>(seg.mesh.num_faces()));
  // Contour loops between primitives lie exactly on a level.
  for (const auto& loop : seg.loops) {
    if (loop.primitive_b < 0) continue;
    const double f0 = seg.field[loop.vertices.front()];
    for (int v : loop.vertices) EXPECT_NEAR(seg.field[v], f0, 1e-12);
    for (int v : loop.vertices) EXPECT_EQ(seg.source_vertex[v], -1);
  }
  auto n = count_types(seg);
  EXPECT_EQ(n.at(PrimitiveType::Body), 2);
}

TEST(Segmentation, SplitPrimitiveAlongContour) {
  Segmentation seg = segment_mesh(paragraph::torus(1.0, 0.4, 48, 24), height_along({0, 0, 1}, 16));
  int cylinder = -1;
  for (const auto& p : seg.primitives)
    if (p.type == PrimitiveType::Cylinder) cylinder = p.id;
  ASSERT_GE(cylinder, 0);
  double lo = 1e300, hi = -1e300;
  for (int f : seg.primitives[cylinder].faces)
    for (int k = 0; k < 3; ++k) {
      lo = std::min(lo, seg.field[seg.mesh.triangles(f, k)]);
      hi = std::max(hi, seg.field[seg.mesh.triangles(f, k)]);
    }
  const size_t before = seg.primitives.size();
  const auto pieces = split_primitive(seg, cylinder, 0.5 * (lo + hi));
  EXPECT_EQ(pieces.size(), 2u);
  EXPECT_EQ(seg.primitives.size(), before + 1);
  for (int p : pieces) EXPECT_EQ(seg.primitives[p].type, PrimitiveType::Cylinder);
  expect_guarantees(seg, "after split");
  const std::vector<int> labels_before = seg.primitive_of_face;
  const size_t loops_before = seg.loops.size();
  EXPECT_THROW(split_primitive(seg, cylinder, hi + 10), InvalidInputError);
  EXPECT_EQ(seg.primitive_of_face, labels_before);
  EXPECT_EQ(seg.loops.size(), loops_before);
}

// Splits that cannot keep the guarantees are refused and change nothing; those that succeed
// keep every guarantee (eight.off, many levels, exact contours: the case that used to leave
// loops shared by three primitives).
TEST(Segmentation, SplitsNeverBreakGuarantees) {
  for (BoundaryMode mode : {BoundaryMode::AlongEdges, BoundaryMode::Exact}) {
    SegmentOptions o;
    o.levels = 64;
    o.boundary = mode;
    Segmentation seg = segment_mesh(load("eight.off"), o);
    const size_t count = seg.primitives.size();
    for (size_t id = 0; id < count; ++id) {
      double lo = 1e300, hi = -1e300;
      for (int f : seg.primitives[id].faces)
        for (int k = 0; k < 3; ++k) {
          lo = std::min(lo, seg.field[seg.mesh.triangles(f, k)]);
          hi = std::max(hi, seg.field[seg.mesh.triangles(f, k)]);
        }
      const std::vector<int> before = seg.primitive_of_face;
      try {
        split_primitive(seg, static_cast<int>(id), 0.5 * (lo + hi));
      } catch (const InvalidInputError&) {
        EXPECT_EQ(seg.primitive_of_face, before);
      }
      expect_guarantees(seg, "eight.off split " + std::to_string(id));
    }
  }
}

// A handle thinner than a band is cut along a cycle with a strip of faces beside it. A strip
// touching its region's boundary, or pinched at a vertex, was merged back, and undid earlier
// cuts in cascade: along these directions CGAL's coupling (genus 9) kept 1-3 handles in a
// primitive, as did the helmet, anchor and turbine of CGAL's data under height.
TEST(Segmentation, HandleCutsAreNotMergedBack) {
  const TriMesh coupling = load("couplingdown.off");
  const std::vector<std::pair<Eigen::Vector3d, int>> cases = {
      {{2.040919, -2.555665, 0.418099}, 4},   {{-0.567770, -0.452649, -0.215597}, 48},
      {{-2.019986, -0.231932, -0.865213}, 48}, {{3.323000, 0.225787, -0.352631}, 48},
      {{-0.390801, 0.481945, -0.238554}, 48}, {{1.545821, 0.545106, -0.505229}, 48}};
  for (const auto& [axis, levels] : cases) {
    const Segmentation seg = segment_mesh(coupling, height_along(axis, levels));
    std::ostringstream what;
    what << "couplingdown.off along (" << axis.transpose() << "), " << levels << " levels";
    expect_guarantees(seg, what.str());
    EXPECT_EQ(total_cycles(seg), 9) << what.str();
  }
  // Two neighbouring regions, each holding a handle, cut in the same round: each cut was judged
  // against loops the other was redrawing, and both were merged back, round after round.
  const TriMesh double_torus = load("double-torus-3-holes.off");
  for (int levels : {4, 16}) {
    const Segmentation seg = segment_mesh(double_torus, height_along({0.9577587, -0.19980213, 0.02425957}, levels));
    const std::string what = "double-torus-3-holes.off along (0.958, -0.200, 0.024), " + std::to_string(levels) + " levels";
    expect_guarantees(seg, what);
    EXPECT_EQ(total_cycles(seg), 2) << what;
  }
}

// Each clear cut takes one handle off, so a region may need as many cuts as the component has
// handles: a budget of 26 cuts a region left 35 of the 133 handles of CGAL's cheese in one
// primitive.
TEST(Segmentation, EveryHandleOfAHighGenusMeshIsCut) {
  const Segmentation seg = segment_mesh(load("cheese.off"), SegmentOptions{});
  ASSERT_EQ(total_genus(seg), 133);
  expect_guarantees(seg, "cheese.off");
  EXPECT_EQ(total_cycles(seg), 133);
}

// Once its handles are cut, most of the cheese is one body with 239 loops, and every contour of
// f through it ran into one of them, which split_primitive refused. The contour now steps around
// the loops it meets.
TEST(Segmentation, SplitStepsAroundTheLoopsItMeets) {
  Segmentation seg = segment_mesh(load("cheese.off"), SegmentOptions{});
  int body = 0;
  for (const auto& p : seg.primitives)
    if (p.faces.size() > seg.primitives[body].faces.size()) body = p.id;
  const size_t loops = seg.primitives[body].loops.size();
  ASSERT_GT(loops, 100u);
  const std::vector<int> pieces = split_primitive(seg, body, median_f(seg, body));
  EXPECT_GE(pieces.size(), 2u);
  expect_guarantees(seg, "cheese.off after the split");
  for (int p : pieces) EXPECT_LT(seg.primitives[p].loops.size(), loops) << "piece " << p;
}

// A segmentation that keeps a handle in a primitive may still be split, the split answering only
// for what it breaks; before, every split of such a mesh was refused for that primitive's genus.
// On CGAL's elephant with 106 holes every strip around a handle meets a hole (docs/segmentation.md,
// Known limits), and one body keeps the 3 handles.
TEST(Segmentation, SplitsBesideAPrimitiveWithHandles) {
  Segmentation seg = segment_mesh(load("elephant-with-holes.off"), SegmentOptions{});
  int held = -1;
  for (const auto& p : seg.primitives)
    if (p.genus > 0) held = p.id;
  ASSERT_GE(held, 0) << "no primitive keeps a handle any more: this test needs another such segmentation";
  const int genus = seg.primitives[held].genus;
  const std::vector<int> pieces = split_primitive(seg, held, median_f(seg, held));
  ASSERT_GE(pieces.size(), 2u);
  int pieces_genus = 0;
  for (int p : pieces) pieces_genus += seg.primitives[p].genus;
  EXPECT_LE(pieces_genus, genus);
  for (const std::string& problem : check_segmentation(seg))
    EXPECT_NE(problem.find(" has genus "), std::string::npos) << problem;
}

// On a genus-3 mesh of 19 vertices most handles have no clear strip and their cuts are merged
// back; given a cut per handle more, the rounds ran on until the whole mesh was one closed
// genus-3 region. The best partition seen
// (one handle left) is kept instead of the last.
TEST(Segmentation, KeepsTheBestPartitionSeen) {
  const Segmentation seg = segment_mesh(load("3torus.off"), SegmentOptions{});
  ASSERT_EQ(total_genus(seg), 3);
  int genus_in_primitives = 0;
  for (const auto& p : seg.primitives) {
    genus_in_primitives += p.genus;
    EXPECT_FALSE(p.loops.empty()) << "primitive " << p.id << " is closed";
  }
  EXPECT_LE(genus_in_primitives, 1);
  EXPECT_EQ(total_cycles(seg) + genus_in_primitives, 3);
}

struct RealMesh {
  const char* file;
  int genus;
};

class RealMeshes : public ::testing::TestWithParam<RealMesh> {};

TEST_P(RealMeshes, GuaranteesHoldForEveryFieldAndLevelCount) {
  const TriMesh mesh = load(GetParam().file);
  for (FieldKind kind : {FieldKind::Height, FieldKind::Distance, FieldKind::IntegralGeodesic,
                         FieldKind::CurvatureExtrema, FieldKind::Geodesic}) {
    for (int levels : {4, 16, 48}) {
      SegmentOptions o;
      o.field.kind = kind;
      o.levels = levels;
      const Segmentation seg = segment_mesh(mesh, o);
      const std::string what = std::string(GetParam().file) + " field " + std::to_string(static_cast<int>(kind)) +
                               " levels " + std::to_string(levels);
      expect_guarantees(seg, what);
      EXPECT_EQ(total_genus(seg), GetParam().genus) << what;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(SharedMeshes, RealMeshes,
                         ::testing::Values(RealMesh{"eight.off", 2}, RealMesh{"torus.off", 1},
                                           RealMesh{"fertility.off", 4}, RealMesh{"3holes.off", 3},
                                           RealMesh{"bob_tri.obj", 1}, RealMesh{"spot.obj", 0},
                                           RealMesh{"decimated-knight.off", 0},
                                           RealMesh{"eight.open.off", 0}, RealMesh{"eight.hole.off", 2},
                                           RealMesh{"hemisphere.off", 0}, RealMesh{"halftunnel.off", 0},
                                           RealMesh{"horse_quad.obj", 0}, RealMesh{"suzanne.obj", 0},
                                           RealMesh{"kitten.nf20k.off", 1}, RealMesh{"camelhead.off", 0},
                                           // Its handles are a few polygons around: 12 of these 15
                                           // runs kept one in a primitive before handle cycles grew
                                           // from the region's middle and kept off its loops.
                                           RealMesh{"double-torus-3-holes.off", 2}),
                         [](const ::testing::TestParamInfo<RealMesh>& info) {
                           std::string name = info.param.file;
                           for (char& c : name)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return name;
                         });

namespace paragraph {
namespace {

// A part flat across the height axis has its ties broken a unit in the last place apart; the
// middle of such a gap rounds onto a vertex value, and a level there made exact mode insert
// vertices onto old ones (CGAL's boeing.off: 212 triangles of zero area, one flipped once
// packed). Levels keep strictly between vertex values, or are left out.
TEST(ContourLevels, NeverOnAVertexValue) {
  Eigen::VectorXd flat(9);
  flat[0] = 6.125;
  for (int i = 1; i < 9; ++i) flat[i] = std::nextafter(flat[i - 1], 10.0);
  EXPECT_TRUE(reeb::contour_levels(flat, 16).empty());
  Eigen::VectorXd mixed(12);
  mixed << 0, 1, 2, 3, 3, 3, 3, 3, 3, 3, 4, 5;
  for (int i = 5; i < 10; ++i) mixed[i] = std::nextafter(mixed[i - 1], 10.0);
  for (int count : {1, 4, 16, 64})
    for (double level : reeb::contour_levels(mixed, count))
      for (int i = 0; i < mixed.size(); ++i) EXPECT_NE(level, mixed[i]) << count << " levels";

  // In exact mode a sphere beside a flat disk (across the height axis z) gets its contours,
  // the disk none, and no triangle of zero area.
  TriMesh sphere = uv_sphere(12, 24), plate = disk(4, 16);
  TriMesh both;
  both.positions.resize(sphere.num_vertices() + plate.num_vertices(), 3);
  both.positions << sphere.positions, (plate.positions.rowwise() + Eigen::RowVector3d(3, 0, 0.25));
  both.triangles.resize(sphere.num_faces() + plate.num_faces(), 3);
  both.triangles << sphere.triangles, (plate.triangles.array() + sphere.num_vertices()).matrix();
  SegmentOptions o;
  o.field.axis = Eigen::Vector3d(0, 0, 1);
  o.boundary = BoundaryMode::Exact;
  const Segmentation seg = segment_mesh(both, o);
  EXPECT_TRUE(check_segmentation(seg).empty());
  int flat_faces = 0;
  for (int f = 0; f < seg.mesh.num_faces(); ++f) {
    const Eigen::Vector3d a = seg.mesh.positions.row(seg.mesh.triangles(f, 0)), b = seg.mesh.positions.row(seg.mesh.triangles(f, 1)),
                          c = seg.mesh.positions.row(seg.mesh.triangles(f, 2));
    flat_faces += !((b - a).cross(c - a).norm() > 0);
  }
  EXPECT_EQ(flat_faces, 0);
  EXPECT_GT(seg.mesh.num_vertices(), both.num_vertices()) << "the sphere's contours are inserted";
}

}  // namespace
}  // namespace paragraph
