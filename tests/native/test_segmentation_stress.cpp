// Robustness regression tests of the segmentation guarantees: every field kind, boundary mode
// and a range of contour levels on the test meshes, synthetic genus-g surfaces and tori, rigid
// rotations, small noise, meshes opened by deleting faces, polygon integrity in AlongEdges mode,
// determinism, and split_primitive on fresh segmentations.
#include <gtest/gtest.h>

#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "paragraph/errors.h"
#include "paragraph/mesh/io.h"
#include "paragraph/mesh/shapes.h"
#include "paragraph/segment/segmentation.h"

using namespace paragraph;

namespace {

TriMesh load(const std::string& name) { return read_mesh(std::string(PARAGRAPH_TEST_DATA) + "/" + name); }

std::string describe(const std::string& mesh, const SegmentOptions& o) {
  return mesh + " field=" + to_string(o.field.kind) + " levels=" + std::to_string(o.levels) +
         (o.boundary == BoundaryMode::Exact ? " exact" : " edges") + " depth=" + std::to_string(o.max_refinement_depth);
}

// All guarantees: check_segmentation, Reeb cycles == genus on closed components, the face map,
// and in AlongEdges mode an untouched mesh whose polygons each lie in one primitive.
void expect_guarantees(const TriMesh& input, const Segmentation& seg, const SegmentOptions& o, const std::string& what) {
  for (const auto& p : check_segmentation(seg)) ADD_FAILURE() << what << ": " << p;
  for (const auto& comp : seg.components)
    if (comp.boundary_loops == 0) EXPECT_EQ(comp.reeb.cycles, comp.genus) << what << " component " << comp.component;
  ASSERT_EQ(static_cast<int>(seg.primitive_of_face.size()), seg.mesh.num_faces()) << what;
  if (o.boundary == BoundaryMode::AlongEdges) {
    ASSERT_EQ(seg.mesh.num_faces(), input.num_faces()) << what;
    std::vector<int> primitive_of_polygon;
    int split_faces = 0;
    for (int f = 0; f < seg.mesh.num_faces(); ++f) {
      const int poly = input.polygon_of(seg.source_face.empty() ? f : seg.source_face[f]);
      if (poly >= static_cast<int>(primitive_of_polygon.size())) primitive_of_polygon.resize(poly + 1, -1);
      int& p = primitive_of_polygon[poly];
      if (p < 0) p = seg.primitive_of_face[f];
      else if (p != seg.primitive_of_face[f]) ++split_faces;
    }
    EXPECT_EQ(split_faces, 0) << what << ": faces of a polygon in different primitives";
  }
}

void segment_and_check(const TriMesh& mesh, const SegmentOptions& o, const std::string& name) {
  const std::string what = describe(name, o);
  try {
    const Segmentation seg = segment_mesh(mesh, o);
    expect_guarantees(mesh, seg, o, what);
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": threw " << e.what();
  }
}

SegmentOptions options(FieldKind kind, int levels, BoundaryMode mode = BoundaryMode::AlongEdges) {
  SegmentOptions o;
  o.field.kind = kind;
  o.levels = levels;
  o.boundary = mode;
  return o;
}

const std::vector<std::string> kValidMeshes = {
    "eight.off", "torus.off", "fertility.off", "3holes.off", "kitten.nf20k.off", "bob_tri.obj",
    "spot.obj", "decimated-knight.off", "eight.open.off", "eight.hole.off", "hemisphere.off",
    "halftunnel.off", "camelhead.off", "horse_quad.obj", "suzanne.obj"};

TriMesh rotated(TriMesh m, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<> n;
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  const Eigen::Matrix3d r = q.toRotationMatrix();
  for (int i = 0; i < m.num_vertices(); ++i) m.positions.row(i) = (r * m.positions.row(i).transpose()).transpose();
  return m;
}

TriMesh perturbed(TriMesh m, unsigned seed, double fraction_of_edge) {
  double total = 0;
  for (int f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k)
      total += (m.positions.row(m.triangles(f, k)) - m.positions.row(m.triangles(f, (k + 1) % 3))).norm();
  const double h = fraction_of_edge * total / (3.0 * m.num_faces());
  std::mt19937 rng(seed);
  std::normal_distribution<> n(0.0, h);
  for (int i = 0; i < m.num_vertices(); ++i)
    for (int k = 0; k < 3; ++k) m.positions(i, k) += n(rng);
  return m;
}

// Deletes every polygon touching one of `count` random vertices (their stars): each deletion
// opens a disk-shaped hole and keeps the mesh manifold (vertices are far apart on large meshes).
TriMesh with_holes(const TriMesh& m, unsigned seed, int count) {
  std::mt19937 rng(seed);
  std::set<int> polys;
  for (int d = 0; d < count; ++d) {
    const int v = m.triangles(std::uniform_int_distribution<>(0, m.num_faces() - 1)(rng), 0);
    for (int f = 0; f < m.num_faces(); ++f)
      for (int k = 0; k < 3; ++k)
        if (m.triangles(f, k) == v) polys.insert(m.polygon_of(f));
  }
  std::vector<int> keep;
  for (int f = 0; f < m.num_faces(); ++f)
    if (!polys.count(m.polygon_of(f))) keep.push_back(f);
  TriMesh out;
  out.positions = m.positions;
  out.triangles.resize(static_cast<Eigen::Index>(keep.size()), 3);
  if (m.polygon_ids.size()) out.polygon_ids.resize(static_cast<Eigen::Index>(keep.size()));
  for (size_t i = 0; i < keep.size(); ++i) {
    out.triangles.row(i) = m.triangles.row(keep[i]);
    if (m.polygon_ids.size()) out.polygon_ids[i] = m.polygon_ids[keep[i]];
  }
  return out;
}

}  // namespace

TEST(SegmentationStress, TestMeshesEveryFieldAlongEdges) {
  for (const auto& name : kValidMeshes) {
    const TriMesh mesh = load(name);
    for (FieldKind kind : {FieldKind::Height, FieldKind::Distance, FieldKind::Geodesic,
                           FieldKind::IntegralGeodesic, FieldKind::CurvatureExtrema})
      for (int levels : {1, 16}) segment_and_check(mesh, options(kind, levels), name);
  }
}

TEST(SegmentationStress, TestMeshesExactBoundaries) {
  for (const auto& name : kValidMeshes) {
    const TriMesh mesh = load(name);
    for (FieldKind kind : {FieldKind::Height, FieldKind::Geodesic})
      segment_and_check(mesh, options(kind, 8, BoundaryMode::Exact), name);
  }
}

TEST(SegmentationStress, LevelSweep) {
  const TriMesh eight = load("eight.off");
  const TriMesh open = load("eight.open.off");
  for (int levels : {0, 1, 2, 3, 5, 8, 16, 33, 64, 200})
    for (BoundaryMode mode : {BoundaryMode::AlongEdges, BoundaryMode::Exact})
      for (int depth : {0, 5}) {
        SegmentOptions o = options(FieldKind::Height, levels, mode);
        o.max_refinement_depth = depth;
        segment_and_check(eight, o, "eight.off");
        segment_and_check(open, o, "eight.open.off");
      }
}

TEST(SegmentationStress, ConstantCustomField) {
  for (const std::string name : {"eight.off", "torus.off", "hemisphere.off", "suzanne.obj", "horse_quad.obj"}) {
    const TriMesh mesh = load(name);
    SegmentOptions o = options(FieldKind::Custom, 16);
    o.field.values = Eigen::VectorXd::Constant(mesh.num_vertices(), 3.0);
    segment_and_check(mesh, o, name);
    o.boundary = BoundaryMode::Exact;
    segment_and_check(mesh, o, name);
  }
}

TEST(SegmentationStress, PolygonsStayWholeUnderRandomFields) {
  // Quad and mixed meshes under a noisy field: many small primitives, no polygon split.
  for (const std::string name : {"horse_quad.obj", "halftunnel.off", "suzanne.obj"}) {
    const TriMesh mesh = load(name);
    std::mt19937 rng(11);
    std::uniform_real_distribution<> u(0.0, 1.0);
    SegmentOptions o = options(FieldKind::Custom, 8);
    o.field.values.resize(mesh.num_vertices());
    for (int i = 0; i < mesh.num_vertices(); ++i) o.field.values[i] = u(rng);
    for (int levels : {1, 8, 33}) {
      o.levels = levels;
      segment_and_check(mesh, o, name);
    }
  }
}

TEST(SegmentationStress, GenusSurfaces) {
  for (int g = 1; g <= 6; ++g) {
    const TriMesh mesh = genus_surface(g, 16);
    const std::string name = "genus_surface(" + std::to_string(g) + ", 16)";
    for (int levels : {1, 16}) {
      segment_and_check(mesh, options(FieldKind::Height, levels), name);
      SegmentOptions o = options(FieldKind::Height, levels);
      o.field.axis = Eigen::Vector3d(0, 0, 1);
      segment_and_check(mesh, o, name + " z");
    }
    segment_and_check(mesh, options(FieldKind::Geodesic, 16), name);
    segment_and_check(mesh, options(FieldKind::Height, 16, BoundaryMode::Exact), name);
  }
}

TEST(SegmentationStress, SubdividedTori) {
  for (int level = 0; level <= 3; ++level) {
    const TriMesh mesh = subdivided_torus(level);
    const std::string name = "subdivided_torus(" + std::to_string(level) + ")";
    for (int levels : {0, 3, 33})
      for (BoundaryMode mode : {BoundaryMode::AlongEdges, BoundaryMode::Exact}) {
        SegmentOptions o = options(FieldKind::Height, levels, mode);
        o.field.axis = Eigen::Vector3d(0, 0, 1);
        segment_and_check(mesh, o, name + " z");
        segment_and_check(mesh, options(FieldKind::Height, levels, mode), name);
      }
  }
}

// Coarse tori seen along random directions: an edge-path contour near a saddle often runs
// through one vertex twice, so that a band's loops touch there and the band is no disk with
// holes once glued back. Before such pinches were repaired, 63 of these 1,260 cases failed the
// chi check (two "cones" making a torus, no Reeb cycle). Every other direction sees the torus
// as quads (each a polygon of two triangles), which a repair must keep whole.
TEST(SegmentationStress, CoarseToriAlongRandomDirections) {
  std::mt19937 rng(1), noise_rng(2);
  std::normal_distribution<double> normal;
  for (int nu = 3; nu < 10; ++nu)
    for (int nv = 3; nv < 9; ++nv) {
      const TriMesh triangles = torus(1, 0.5, nu, nv);
      TriMesh quads = triangles;
      quads.polygon_ids.resize(quads.num_faces());
      for (int f = 0; f < quads.num_faces(); ++f) quads.polygon_ids[f] = f / 2;
      // The noisy tori draw from their own generator, so the other cases stay the same.
      TriMesh noisy = triangles;
      for (int v = 0; v < noisy.num_vertices(); ++v)
        for (int c = 0; c < 3; ++c) noisy.positions(v, c) += 0.05 * normal(noise_rng);
      for (int k = 0; k < 9; ++k) {
        const TriMesh& mesh = k >= 6 ? noisy : k % 2 ? quads : triangles;
        std::mt19937& directions = k >= 6 ? noise_rng : rng;
        SegmentOptions o = options(FieldKind::Height, 2);
        o.field.axis = Eigen::Vector3d(normal(directions), normal(directions), normal(directions)).normalized();
        for (int levels : {2, 3, 4, 8, 16}) {
          o.levels = levels;
          std::ostringstream name;
          name << "torus(1, 0.5, " << nu << ", " << nv << ")" << (k >= 6 ? " with noise" : k % 2 ? " as quads" : "")
               << " along " << o.field.axis->transpose();
          for (BoundaryMode mode : {BoundaryMode::AlongEdges, BoundaryMode::Exact}) {
            o.boundary = mode;
            segment_and_check(mesh, o, name.str());
          }
        }
      }
    }
}

// A 6 x 3 torus with vertex noise on which two pinched bands, repaired in the same round, once
// moved a fan into a region that had just changed: the move did nothing, used up the faces'
// one move, and the chi check failed at 3 and 4 levels.
TEST(SegmentationStress, PinchRepairsOfOneRoundDoNotCollide) {
  TriMesh mesh = torus(1, 0.5, 6, 3);
  const double noisy[18][3] = {
      {0.022841776821583143, 1.4263207369651703, -0.0060965564536868463},
      {0.39438266374665271, 0.71097097079219307, 0.0066175527859193952},
      {-0.41336377372962152, 0.7627730159534365, -0.01382859443754739},
      {-0.038190419804827076, 0.77794566703639079, 1.3527755174638818},
      {0.46865462545507752, 0.414016026212912, 0.58891765758068126},
      {-0.48144009895199102, 0.30117983475636634, 0.72351328399021964},
      {0.0037475222710095278, -0.77513765127996614, 1.3230042039433463},
      {0.46110197855885338, -0.35998653426109589, 0.66855745808369449},
      {-0.36580865716317085, -0.34282861052464231, 0.64053056266999997},
      {-0.018707701290327887, -1.4647726110134938, 0.010751933502113953},
      {0.43843060468884754, -0.71942072308611982, -0.065688480389693202},
      {-0.54650369002406918, -0.79578612040086816, -0.059200851985457638},
      {0.043930358225858633, -0.71381280626345334, -1.2516659228992881},
      {0.45015035285312355, -0.43889915031612026, -0.61275352185690934},
      {-0.51395915953168747, -0.40905545664339404, -0.59572234712153316},
      {-0.013785126216392527, 0.68667227745965054, -1.2712004480522885},
      {0.40283414915580101, 0.39236160803057263, -0.73307870449425006},
      {-0.42007010406648315, 0.36421357831554624, -0.66759114287973331}};
  ASSERT_EQ(mesh.num_vertices(), 18);
  for (int v = 0; v < 18; ++v) mesh.positions.row(v) << noisy[v][0], noisy[v][1], noisy[v][2];
  SegmentOptions o = options(FieldKind::Height, 3);
  o.field.axis = Eigen::Vector3d(-0.93837357527905418, 0.13258329396772439, -0.31918130173723064);
  for (int levels : {2, 3, 4, 8})
    for (BoundaryMode mode : {BoundaryMode::AlongEdges, BoundaryMode::Exact}) {
      o.levels = levels;
      o.boundary = mode;
      segment_and_check(mesh, o, "noisy torus(1, 0.5, 6, 3)");
    }
}

TEST(SegmentationStress, RotatedAndPerturbedMeshes) {
  for (const std::string name : {"eight.off", "torus.off", "3holes.off", "eight.hole.off", "horse_quad.obj"}) {
    const TriMesh mesh = load(name);
    for (unsigned seed : {1u, 2u, 3u}) {
      const TriMesh r = rotated(mesh, seed), n = perturbed(mesh, seed, 0.02);
      for (BoundaryMode mode : {BoundaryMode::AlongEdges, BoundaryMode::Exact}) {
        segment_and_check(r, options(FieldKind::Height, 16, mode), name + " rotated " + std::to_string(seed));
        segment_and_check(n, options(FieldKind::Height, 16, mode), name + " noisy " + std::to_string(seed));
      }
      segment_and_check(r, options(FieldKind::Geodesic, 8), name + " rotated " + std::to_string(seed));
    }
  }
}

TEST(SegmentationStress, MeshesOpenedByDeletingFaces) {
  for (const std::string name : {"eight.off", "torus.off", "kitten.nf20k.off", "horse_quad.obj"}) {
    const TriMesh mesh = load(name);
    for (int holes : {1, 3}) {
      const TriMesh open = with_holes(mesh, 7, holes);
      const std::string what = name + " with " + std::to_string(holes) + " holes";
      for (BoundaryMode mode : {BoundaryMode::AlongEdges, BoundaryMode::Exact}) {
        segment_and_check(open, options(FieldKind::Height, 16, mode), what);
        segment_and_check(open, options(FieldKind::Geodesic, 8, mode), what);
      }
    }
  }
}

TEST(SegmentationStress, Deterministic) {
  for (const std::string name : {"eight.off", "fertility.off", "horse_quad.obj"})
    for (BoundaryMode mode : {BoundaryMode::AlongEdges, BoundaryMode::Exact})
      for (FieldKind kind : {FieldKind::Height, FieldKind::Geodesic, FieldKind::IntegralGeodesic}) {
        const TriMesh mesh = load(name);
        const SegmentOptions o = options(kind, 16, mode);
        const Segmentation a = segment_mesh(mesh, o), b = segment_mesh(mesh, o);
        EXPECT_EQ(a.primitive_of_face, b.primitive_of_face) << describe(name, o);
        EXPECT_EQ(a.mesh.num_faces(), b.mesh.num_faces()) << describe(name, o);
      }
}

TEST(SegmentationStress, SplitEveryTorusPrimitiveAtItsMidValue) {
  // A split either keeps every guarantee or is refused with InvalidInputError.
  for (BoundaryMode mode : {BoundaryMode::AlongEdges, BoundaryMode::Exact}) {
    SegmentOptions o = options(FieldKind::Height, 16, mode);
    o.field.axis = Eigen::Vector3d(0, 0, 1);
    const Segmentation base = segment_mesh(torus(1.0, 0.4, 48, 24), o);
    int done = 0;
    for (int id = 0; id < static_cast<int>(base.primitives.size()); ++id) {
      Segmentation seg = base;
      double lo = 1e300, hi = -1e300;
      for (int f : seg.primitives[id].faces)
        for (int k = 0; k < 3; ++k) {
          lo = std::min(lo, seg.field[seg.mesh.triangles(f, k)]);
          hi = std::max(hi, seg.field[seg.mesh.triangles(f, k)]);
        }
      try {
        const std::vector<int> pieces = split_primitive(seg, id, 0.5 * (lo + hi));
        EXPECT_GE(pieces.size(), 2u);
        for (const auto& p : check_segmentation(seg)) ADD_FAILURE() << "split " << id << ": " << p;
        ++done;
      } catch (const InvalidInputError&) {
      }
    }
    EXPECT_GE(done, 4) << (mode == BoundaryMode::Exact ? "exact" : "edges");
  }
}
