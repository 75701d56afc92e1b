// Tests of the mesh stage: synthetic shapes, topology, file IO and validation.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <cstring>
#include <cstdint>
#include <algorithm>
#include <sstream>
#include <string>

#include "mesh_from_lists.h"
#include "paragraph/errors.h"
#include "paragraph/mesh/io.h"
#include "paragraph/mesh/shapes.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/mesh/triangulate.h"
#include "paragraph/mesh/validate.h"

namespace paragraph {
namespace {

namespace fs = std::filesystem;

std::string data(const std::string& name) { return std::string(PARAGRAPH_TEST_DATA) + "/" + name; }

double signed_volume(const TriMesh& m) {
  double v = 0;
  for (int f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector3d a = m.positions.row(m.triangles(f, 0)), b = m.positions.row(m.triangles(f, 1)),
                          c = m.positions.row(m.triangles(f, 2));
    v += a.dot(b.cross(c)) / 6;
  }
  return v;
}

int genus_of(const ValidMesh& v) {
  return (2 * v.report.components - euler_characteristic(v.topology) - v.report.boundary_loops) / 2;
}

// Writes text to a fresh file under the temp directory and returns its path.
std::string temp_file(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / ("paragraph_test_mesh_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()));
  fs::create_directories(dir);
  const fs::path p = dir / name;
  std::ofstream(p, std::ios::binary) << text;
  return p.string();
}

// The IOError read_mesh gives for a file of this name and text ("no error" if none).
std::string read_error(const std::string& name, const std::string& text) {
  try {
    read_mesh(temp_file(name, text));
  } catch (const IOError& e) {
    return e.what();
  }
  return "no error";
}

void expect_has(const std::string& what, const std::string& part) {
  EXPECT_NE(what.find(part), std::string::npos) << what;
}

// The signed area of face f seen from +z (positive when counter-clockwise).
double area_seen_from_z(const TriMesh& m, int f) {
  const Eigen::Vector3d a = m.positions.row(m.triangles(f, 0)), b = m.positions.row(m.triangles(f, 1)),
                        c = m.positions.row(m.triangles(f, 2));
  return (b - a).cross(c - a).z() / 2;
}

std::string error_of(const TriMesh& m) {
  try {
    validate_mesh(m);
  } catch (const InvalidInputError& e) {
    return e.what();
  }
  return "";
}

void expect_topology_invariants(const Topology& t) {
  const int nh = 3 * t.num_faces;
  for (int h = 0; h < nh; ++h) {
    const int o = t.twin[h];
    if (o < 0) continue;
    ASSERT_EQ(t.twin[o], h);
    ASSERT_EQ(t.tail[o], he_head(t, h));
    ASSERT_EQ(he_head(t, o), t.tail[h]);
  }
  // Rotating clockwise from vertex_halfedge sweeps every outgoing half-edge of the vertex (on the
  // boundary it is the outgoing half-edge whose previous half-edge is a boundary one).
  std::vector<int> out_degree(t.num_vertices, 0);
  for (int h = 0; h < nh; ++h) ++out_degree[t.tail[h]];
  for (int v = 0; v < t.num_vertices; ++v) {
    const int h0 = t.vertex_halfedge[v];
    if (out_degree[v] == 0) {
      ASSERT_EQ(h0, -1);
      continue;
    }
    ASSERT_EQ(t.tail[h0], v);
    int count = 0;
    for (int h = h0; h >= 0 && count <= out_degree[v];) {
      ++count;
      h = he_rotate_cw(t, h);
      if (h == h0) break;
    }
    ASSERT_EQ(count, out_degree[v]) << "vertex " << v;
  }
}

// ---------------------------------------------------------------- shapes

struct ShapeCase {
  const char* name;
  TriMesh mesh;
  int chi, components, loops;
  bool closed;
};

TEST(Shapes, EulerCharacteristicComponentsLoopsAndOrientation) {
  std::vector<ShapeCase> cases = {
      {"uv_sphere", uv_sphere(10, 16), 2, 1, 0, true},
      {"torus", torus(1.0, 0.3, 24, 12), 0, 1, 0, true},
      {"subdivided_torus", subdivided_torus(1), 0, 1, 0, true},
      {"double_torus", double_torus(20), -2, 1, 0, true},
      {"genus_surface1", genus_surface(1, 16), 0, 1, 0, true},
      {"genus_surface3", genus_surface(3, 20), -4, 1, 0, true},
      {"genus_surface5", genus_surface(5, 16), -8, 1, 0, true},
      {"open_cylinder", open_cylinder(4, 12), 0, 1, 2, false},
      {"disk", disk(3, 10), 1, 1, 1, false},
      {"two_spheres", two_spheres(), 4, 2, 0, true},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const ValidMesh v = validate_mesh(c.mesh);
    EXPECT_EQ(euler_characteristic(v.topology), c.chi);
    EXPECT_EQ(v.report.components, c.components);
    EXPECT_EQ(v.report.boundary_loops, c.loops);
    EXPECT_EQ(v.report.reoriented_faces, 0);  // built consistently oriented
    EXPECT_EQ(v.report.unreferenced_vertices, 0);
    if (c.closed) EXPECT_GT(signed_volume(c.mesh), 0) << "normals must point outward";
    expect_topology_invariants(v.topology);
  }
}

TEST(Shapes, Sizes) {
  EXPECT_EQ(uv_sphere(4, 6).num_vertices(), 3 * 6 + 2);
  EXPECT_EQ(uv_sphere(4, 6).num_faces(), 2 * 3 * 6);
  EXPECT_EQ(torus(2, 1, 5, 4).num_faces(), 40);
  EXPECT_EQ(subdivided_torus(0).num_faces(), 256);
  EXPECT_EQ(subdivided_torus(6).num_faces(), 1048576);
  EXPECT_THROW(uv_sphere(1, 6), InvalidInputError);
  EXPECT_THROW(torus(1, 2, 8, 8), InvalidInputError);
  EXPECT_THROW(genus_surface(0, 32), InvalidInputError);
}

TEST(Shapes, TorusStandsUpWithFourHeightCriticalPoints) {
  const TriMesh m = torus(1.0, 0.3, 30, 16);
  const Eigen::Vector3d lo = m.positions.colwise().minCoeff(), hi = m.positions.colwise().maxCoeff();
  EXPECT_NEAR(hi.x() - lo.x(), 0.6, 1e-9);  // the axis of revolution is x
  EXPECT_GT(hi.z() - lo.z(), 2.5);
  // Classify vertices of the height z (ties broken by index) by sign changes around the ring.
  const Topology t = validate_mesh(m).topology;
  auto above = [&](int a, int b) {
    return m.positions(a, 2) > m.positions(b, 2) || (m.positions(a, 2) == m.positions(b, 2) && a > b);
  };
  int minima = 0, maxima = 0, saddles = 0;
  for (int v = 0; v < m.num_vertices(); ++v) {
    std::vector<int> ring;
    const int h0 = t.vertex_halfedge[v];
    int h = h0;
    do {
      ring.push_back(he_head(t, h));
      h = he_rotate_ccw(t, h);
    } while (h != h0);
    int changes = 0, ups = 0;
    for (size_t i = 0; i < ring.size(); ++i) {
      ups += above(ring[i], v);
      changes += above(ring[i], v) != above(ring[(i + 1) % ring.size()], v);
    }
    if (changes == 0) (ups ? minima : maxima)++;
    if (changes == 4) ++saddles;
    EXPECT_LE(changes, 4);
  }
  EXPECT_EQ(minima, 1);
  EXPECT_EQ(maxima, 1);
  EXPECT_EQ(saddles, 2);
}

TEST(Shapes, GenusSurfaceHasGenus) {
  for (int g = 1; g <= 4; ++g) {
    const ValidMesh v = validate_mesh(genus_surface(g, 18));
    EXPECT_EQ(euler_characteristic(v.topology), 2 - 2 * g) << "genus " << g;
    EXPECT_EQ(genus_of(v), g);
  }
}

// ---------------------------------------------------------------- topology

TEST(Topology, BoundaryLoopsAndBoundaryHalfedges) {
  const TriMesh m = open_cylinder(3, 10);
  const Topology t = build_topology(m);
  expect_topology_invariants(t);
  const auto loops = mesh_boundary_loops(t);
  ASSERT_EQ(loops.size(), 2u);
  EXPECT_EQ(loops[0].size(), 10u);
  EXPECT_EQ(loops[1].size(), 10u);
  for (const auto& loop : loops)
    for (int v : loop) EXPECT_LT(t.twin[he_prev(t.vertex_halfedge[v])], 0) << "boundary vertex " << v;
  EXPECT_EQ(face_components(t).count, 1);
  EXPECT_EQ(face_components(build_topology(two_spheres())).count, 2);
  EXPECT_THROW(build_topology(with_non_manifold_edge()), InvalidInputError);
}

TEST(Topology, BoundaryLoopsOfBrokenTwinsThrowInsteadOfTurningForever) {
  // Two faces whose twins are inconsistent: from half-edge 0 (on the boundary) the turn toward
  // the next boundary half-edge enters face 1 and keeps landing on half-edge 4.
  Topology t;
  t.num_vertices = 4;
  t.num_faces = 2;
  t.tail = {0, 1, 2, 1, 3, 2};
  t.twin = {-1, 3, -1, 1, 3, -1};
  t.vertex_halfedge = {0, 1, 2, 4};
  try {
    mesh_boundary_loops(t);
    FAIL() << "no error";
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find("never reach the boundary"), std::string::npos) << e.what();
  }
}

// ---------------------------------------------------------------- io

TEST(ReadMesh, ObjQuadsAndNonConvexPolygonsAreTriangulated) {
  // A square, a triangle, a non-convex dart (quad) and a non-convex pentagon; both non-convex
  // ones start at a convex corner from which a fan would fold over outside the polygon.
  const std::string path = temp_file("polys.obj",
                                     "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                                     "v 3 0 0\nv 4 2 0\nv 3 1 0\nv 2 2 0\n"
                                     "f 1 2 3 4\nf 2 5 3\nf 8 5 6 7\n"
                                     "v 10 0 0\nv 14 0 0\nv 14 4 0\nv 12 1 0\nv 10 4 0\n"
                                     "f 13 9 10 11 12\n");
  const TriMesh m = read_mesh(path);
  EXPECT_EQ(m.num_vertices(), 13);
  ASSERT_EQ(m.num_faces(), 2 + 1 + 2 + 3);
  ASSERT_EQ(m.polygon_ids.size(), m.num_faces());
  std::vector<int> expected_ids = {0, 0, 1, 2, 2, 3, 3, 3};
  for (int f = 0; f < m.num_faces(); ++f) EXPECT_EQ(m.polygon_ids[f], expected_ids[f]);
  // Every triangle is counter-clockwise seen from +z and the areas add up to each polygon's.
  std::vector<double> area(4, 0);
  for (int f = 0; f < m.num_faces(); ++f) {
    const double z = area_seen_from_z(m, f);
    EXPECT_GT(z, 0) << "face " << f;
    area[m.polygon_ids[f]] += z;
  }
  EXPECT_NEAR(area[0], 1.0, 1e-12);
  EXPECT_NEAR(area[1], 1.0, 1e-12);
  EXPECT_NEAR(area[2], 1.0, 1e-12);   // dart (3,0) (4,2) (3,1) (2,2)
  EXPECT_NEAR(area[3], 10.0, 1e-12);  // pentagon (10,0) (14,0) (14,4) (12,1) (10,4)
}

TEST(ReadMesh, OffPlyStlTetrahedron) {
  const std::string verts = "0 0 0\n1 0 0\n0 1 0\n0 0 1\n";
  const std::string faces_off = "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  const std::string off = temp_file("tet.off", "OFF\n4 4 6\n" + verts + faces_off);
  const std::string ply = temp_file("tet.ply",
                                    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty "
                                    "float y\nproperty float z\nelement face 4\nproperty list uchar int "
                                    "vertex_indices\nend_header\n" +
                                        verts + faces_off);
  const double p[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const int f[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  std::string stl_text = "solid tet\n";
  for (const auto& face : f) {
    stl_text += "facet normal 0 0 0\nouter loop\n";
    for (int c : face)
      stl_text += "vertex " + std::to_string(p[c][0]) + " " + std::to_string(p[c][1]) + " " + std::to_string(p[c][2]) + "\n";
    stl_text += "endloop\nendfacet\n";
  }
  stl_text += "endsolid tet\n";
  const std::string stl = temp_file("tet.stl", stl_text);
  for (const std::string& path : {off, ply, stl}) {
    SCOPED_TRACE(path);
    const TriMesh m = read_mesh(path);
    EXPECT_EQ(m.num_vertices(), 4);  // STL corners welded
    EXPECT_EQ(m.num_faces(), 4);
    const ValidMesh v = validate_mesh(m);
    EXPECT_EQ(euler_characteristic(v.topology), 2);
    EXPECT_EQ(v.report.reoriented_faces, 0);
    EXPECT_GT(signed_volume(m), 0);
  }
}

// Standard lines OpenMesh's readers skip (a PLY obj_info header line, an OBJ material library
// that is not there) load silently: the reader's notes are not the user's business.
TEST(ReadMesh, SkippedHeaderLinesPrintNothing) {
  const std::string verts = "0 0 0\n1 0 0\n0 1 0\n0 0 1\n";
  const std::string faces = "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  const std::string ply = temp_file("info.ply",
                                    "ply\nformat ascii 1.0\nobj_info vtkPolyData points and polygons: vtk4.0\n"
                                    "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
                                    "element face 4\nproperty list uchar int vertex_indices\nend_header\n" +
                                        verts + faces);
  const std::string obj = temp_file("material.obj", "mtllib no_such_library.mtl\nusemtl skin\n"
                                                    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
                                                    "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  for (const std::string& path : {ply, obj}) {
    ::testing::internal::CaptureStderr();
    ::testing::internal::CaptureStdout();
    const TriMesh m = read_mesh(path);
    const std::string out = ::testing::internal::GetCapturedStdout();
    const std::string err = ::testing::internal::GetCapturedStderr();
    EXPECT_EQ(m.num_faces(), 4) << path;
    EXPECT_EQ(err, "") << path;
    EXPECT_EQ(out, "") << path;
  }
}

// OFF as CGAL, MeshLab and Geomview write it: comments before the keyword and between the
// records, colors after the coordinates and the corners, the counts on the keyword's line or no
// keyword at all, homogeneous and n-dimensional vertices. OpenMesh's reader refused the first
// and read comment lines as numbers (NaN coordinates, out-of-range corners).
TEST(ReadMesh, OffCommentsColorsAndKeywordVariants) {
  const std::string faces = "3 0 2 1\n3 0 1 3 # a comment\n3 0 3 2  0.9 0 0 1\n\n3 1 2 3 255 0 0\n";
  const std::string variants[] = {
      "# written by a tool\n#CBP\n\nOFF\n4 4 0\n# vertices\n0 0 0\n1 0 0 # x\n0 1 0\n0 0 1\n# facets\n" + faces,
      "COFF\n4 4 6\n0 0 0 0.5 0.5 0.5 1\n1 0 0 1 0 0 1\n0 1 0 0 1 0 1\n0 0 1 0 0 1 1\n" + faces,
      "OFF 4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n" + faces,
      "4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n" + faces,
      "NOFF\n4 4 6\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n0 0 1 0 0 1\n" + faces,
      "4OFF\n4 4 6\n0 0 0 2\n4 0 0 4\n0 1 0 1\n0 0 3 3\n" + faces,
      "nOFF 3\n4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n" + faces,
      "\xEF\xBB\xBFoff\r\n4 4 0\r\n0 0 0\r\n1 0 0\r\n0 1 0\r\n0 0 1\r\n" + faces,  // BOM, lower case, CR LF
      "OFF\r4 4 0\r0\t0 0\r1 0 0\r0 1 0\r0 0 1\r3 0 2 1\r3 0 1 3\r3 0 3 2\r3 1 2 3\r",     // CR alone, a tab
  };
  int i = 0;
  for (const std::string& text : variants) {
    SCOPED_TRACE(text.substr(0, 24));
    const TriMesh m = read_mesh(temp_file("variant" + std::to_string(i++) + ".off", text));
    ASSERT_EQ(m.num_vertices(), 4);
    ASSERT_EQ(m.num_faces(), 4);
    EXPECT_TRUE(m.positions.allFinite());
    EXPECT_NEAR(m.positions.rowwise().norm().sum(), 3.0, 1e-12);  // the unit tetrahedron
    const ValidMesh v = validate_mesh(m);
    EXPECT_EQ(euler_characteristic(v.topology), 2);
    EXPECT_GT(signed_volume(m), 0);
  }
  // A malformed record names its line and what is wrong.
  const std::pair<std::string, std::string> bad[] = {
      {"OFF\n4 4 0\n0 0 0\n1 0 0\n0 1\n0 0 1\n" + faces, "OFF line 5: vertex 2 has 2 numbers, expected 3"},
      {"OFF\n4 4 0\n0 0 0\n1 0 x\n0 1 0\n0 0 1\n" + faces, "OFF line 4: expected a number for vertex 1, got 'x'"},
      {"OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n4 0 1 3\n", "OFF line 8: face 1 lists 3 of its 4 corners"},
      {"OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n", "OFF line 7: the file ends at face 1 of 4"},
      {"OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n2 0 1\n", "OFF line 8: face 1 has 2 corners (at least 3 expected)"},
      {"# only a comment\nOFF\n", "OFF line 2: missing the vertex and face counts"},
      {"XOFF\n4 4 0\n", "OFF line 1: unknown OFF keyword 'XOFF'"},
      {"OFF\n-4 4 0\n", "OFF line 2: expected a non-negative integer for the vertex count, got '-4'"},
      {"OFF\n99999999999 4 0\n", "OFF line 2: a number too large (above 2147483647) for the vertex count, got '99999999999'"},
      {"OFF\n4 4 0\n0 0 1e400\n", "OFF line 3: a number out of range for vertex 0: '1e400'"},
      {"OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 x\n", "OFF line 7: expected a non-negative integer for a corner of face 0, got 'x'"},
  };
  for (const auto& [text, message] : bad) {
    const std::string path = temp_file("bad_record.off", text);
    try {
      read_mesh(path);
      ADD_FAILURE() << "no exception for " << message;
    } catch (const IOError& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  }
}

// Blender splits a quad (a, b, c, d) into (a, b, c) and (a, c, d) even when a, b and c are in a
// line (CGAL's mpi.off in Blender: "degenerate face"); mending ear-clips such a polygon again.
TEST(Triangulate, FlatTrianglesOfAPolygonAreMended) {
  TriMesh m = mesh_from_lists({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {1, 1, 0}, {3, 0, 0}, {4, 0, 0}, {5, 0, 0}},
                              {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}});
  m.polygon_ids.resize(3);
  m.polygon_ids << 0, 0, 1;  // the quad, and a triangle that is flat itself (nothing to choose)
  const double tolerance = ValidationOptions{}.degenerate_tolerance;
  ASSERT_TRUE(is_flat_triangle(m.positions, 0, 1, 2, tolerance));
  const Triangles before = m.triangles;
  EXPECT_EQ(mend_flat_polygons(m, tolerance), std::vector<int>{0});
  std::multiset<int> corners_before, corners_after;
  for (int f = 0; f < 2; ++f) {
    EXPECT_FALSE(is_flat_triangle(m.positions, m.triangles(f, 0), m.triangles(f, 1), m.triangles(f, 2), tolerance));
    const Eigen::Vector3d a = m.positions.row(m.triangles(f, 0)), b = m.positions.row(m.triangles(f, 1)),
                          c = m.positions.row(m.triangles(f, 2));
    EXPECT_GT((b - a).cross(c - a).z(), 0) << "the quad's orientation kept";
    for (int k = 0; k < 3; ++k) {
      corners_before.insert(before(f, k));
      corners_after.insert(m.triangles(f, k));
    }
  }
  EXPECT_EQ(std::set<int>(corners_after.begin(), corners_after.end()), (std::set<int>{0, 1, 2, 3}));
  EXPECT_EQ(m.triangles.row(2), before.row(2));
  m.triangles.conservativeResize(2, 3);
  m.polygon_ids.conservativeResize(2);
  EXPECT_EQ(error_of(m), "");
  // Three corners in a line up to rounding (a rotated quad, from a review), the outline
  // starting at the middle one: that corner is flat by validation's test though not exactly,
  // and must not become an ear.
  Positions rotated(4, 3);
  rotated << 0.9053558666731177, 0.4463745723640113, -0.5369532353602852,  //
      0.516053570125718, 0.30889198238625665, -1.4477453408135157,          //
      0.12675127357831817, 0.171409392408502, -2.3585374462667463,          //
      1.0709140868204248, -0.515376608231682, -1.5604888441030615;
  ASSERT_TRUE(is_flat_triangle(rotated, 0, 1, 2, tolerance));
  std::vector<std::array<int, 3>> ears;
  triangulate_polygon({1, 2, 3, 0}, rotated, ears);
  ASSERT_EQ(ears.size(), 2u);
  for (const auto& e : ears) EXPECT_FALSE(is_flat_triangle(rotated, e[0], e[1], e[2], tolerance));
  // A triangle soup without polygons, and a mesh with nothing flat, are left alone.
  TriMesh plain = mesh_from_lists({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, {{0, 1, 2}});
  EXPECT_TRUE(mend_flat_polygons(plain, tolerance).empty());
}

TEST(ReadMesh, MissingUnsupportedAndMalformedFilesThrowIOErrorNamingThePath) {
  const std::string missing = (fs::temp_directory_path() / "paragraph_no_such_mesh.obj").string();
  try {
    read_mesh(missing);
    FAIL() << "no exception";
  } catch (const IOError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
  }
  const std::string txt = temp_file("mesh.txt", "v 0 0 0\n");
  EXPECT_THROW(read_mesh(txt), IOError);
  const std::string bad_off = temp_file("bad.off", "this is not an OFF file\n");
  EXPECT_THROW(read_mesh(bad_off), IOError);
}

TEST(ReadMesh, ObjPolygonWithAHoleBridgedByARepeatedEdgeKeepsAllOfItsArea) {
  // A 4 x 4 square with a 2 x 2 square hole, as one face whose outline goes round the outside,
  // in along a bridge (corners 1 and 5), round the hole and back out along the same bridge:
  // corners repeat a vertex. Every triangle must lie inside the ring, all of it covered.
  const std::string path = temp_file("keyhole.obj",
                                     "v 0 0 0\nv 4 0 0\nv 4 4 0\nv 0 4 0\n"
                                     "v 1 1 0\nv 1 3 0\nv 3 3 0\nv 3 1 0\n"
                                     "f 1 2 3 4 1 5 6 7 8 5\n");
  const TriMesh m = read_mesh(path);
  ASSERT_EQ(m.num_faces(), 8);  // 10 corners, 8 triangles
  double area = 0;
  for (int f = 0; f < m.num_faces(); ++f) {
    const double z = area_seen_from_z(m, f);
    EXPECT_GT(z, 0) << "face " << f;
    area += z;
  }
  EXPECT_NEAR(area, 16.0 - 4.0, 1e-12);
  const ValidMesh valid = validate_mesh(m);
  EXPECT_EQ(valid.report.boundary_loops, 2);
  EXPECT_EQ(genus_of(valid), 0);
}

TEST(ReadMesh, ObjStatementsIndicesAndContinuedLines) {
  // v/vt/vn corners, negative (relative) indices, a face before the vertices it uses, a line
  // continued by a backslash, CR LF endings, a comment after a record and statements to ignore.
  const std::string path = temp_file("forms.obj",
                                     "# comment\r\nmtllib x.mtl\r\no thing\r\nf 1/1/1 2/2/2 3/3/3\r\n"
                                     "v 0 0 0\r\nv 1 0 0 1.0\r\nv 0 1 0 0.5 0.5 0.5\r\nvt 0 0\r\nvn 0 0 1\r\n"
                                     "v 1 1 0 # the fourth\r\ng part\r\nusemtl m\r\ns off\r\nf -3//1 \\\r\n -2//1 -1//1\r\n"
                                     "l 1 2\r\n");
  const TriMesh m = read_mesh(path);
  EXPECT_EQ(m.num_vertices(), 4);
  ASSERT_EQ(m.num_faces(), 2);
  EXPECT_EQ(m.triangles(0, 0), 0);
  EXPECT_EQ(m.triangles(1, 0) + m.triangles(1, 1) + m.triangles(1, 2), 1 + 2 + 3);
  EXPECT_EQ(m.positions(3, 0), 1.0);
}

TEST(ReadMesh, MalformedObjFilesNameTheLine) {
  const std::string square = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";
  expect_has(read_error("zero.obj", square + "f 1 2 3\nf 0 3 4\n"), "OBJ line 6: corner 1 refers to vertex 0");
  expect_has(read_error("large.obj", square + "f 1 2 3\nf 1 3 9\nf 1 3 4\n"), "OBJ line 6: corner 3 refers to vertex 9, but the file has 4 vertices");
  expect_has(read_error("behind.obj", square + "f -1 -2 -5\n"), "OBJ line 5: corner 3 refers to vertex -5, but only 4 vertices come before it");
  expect_has(read_error("short.obj", square + "f 1 2\n"), "OBJ line 5: a face of 2 corners");
  expect_has(read_error("empty_f.obj", square + "f\n"), "OBJ line 5: a face of 0 corners");
  expect_has(read_error("word.obj", square + "f 1 2 x\n"), "OBJ line 5: expected a vertex index for corner 3, got 'x'");
  expect_has(read_error("coordinate.obj", "v 0 0 0\nv 1 zero 0\n"), "OBJ line 2: expected a number for vertex 2, got 'zero'");
  expect_has(read_error("two.obj", "v 0 0\n"), "OBJ line 1: vertex 1 has 2 coordinates");
  // UTF-16 (here little-endian with its byte order mark, and big-endian without one).
  std::string le = "\xFF\xFE", be;
  for (char c : square + "f 1 2 3\n") {
    le += c, le += '\0';
    be += '\0', be += c;
  }
  expect_has(read_error("le.obj", le), "the OBJ file is UTF-16 text");
  expect_has(read_error("be.obj", be), "the OBJ file is UTF-16 text");
  expect_has(read_error("be.off", be), "the OFF file is UTF-16 text");
}

TEST(ReadMesh, PlyAsciiAndBinaryOfBothByteOrdersWithPropertiesToReadPast) {
  // A quad and a triangle; the vertices carry a color and a list before z, the faces a flag,
  // and an element the reader knows nothing of comes first.
  const double positions[5][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5, 0.5, 1.0 / 3}};
  const std::string header_start = "ply\nformat ";
  const std::string header_end =
      " 1.0\ncomment made by hand\nCreated by an old exporter without the comment keyword\n"
      "element camera 1\nproperty float fov\n"
      "element vertex 5\nproperty double x\nproperty float y\nproperty uchar red\nproperty list uchar short nbrs\n"
      "property double z\nelement face 2\nproperty list uchar uint vertex_indices\nproperty int flag\nend_header\n";
  std::string ascii = header_start + "ascii" + header_end + "60\n";
  for (const auto& q : positions) {
    std::ostringstream line;
    line.precision(17);
    line << q[0] << ' ' << q[1] << " 255 2 7 8 " << q[2] << '\n';
    ascii += line.str();
  }
  ascii += "4 0 1 2 3 1\n3 0 1 4 0\n";
  auto binary = [&](bool big) {
    std::string out = header_start + (big ? "binary_big_endian" : "binary_little_endian") + header_end;
    auto put = [&](auto value) {
      char raw[sizeof value];
      std::memcpy(raw, &value, sizeof value);
      const uint16_t one = 1;
      unsigned char first = 0;
      std::memcpy(&first, &one, 1);
      if (big == (first == 1)) std::reverse(raw, raw + sizeof value);
      out.append(raw, sizeof value);
    };
    put(60.0f);
    for (const auto& q : positions) {
      put(q[0]), put(static_cast<float>(q[1])), put(uint8_t{255}), put(uint8_t{2}), put(int16_t{7}), put(int16_t{8});
      put(q[2]);
    }
    put(uint8_t{4}), put(0u), put(1u), put(2u), put(3u), put(int32_t{1});
    put(uint8_t{3}), put(0u), put(1u), put(4u), put(int32_t{0});
    return out;
  };
  const std::pair<std::string, std::string> files[] = {
      {"ascii.ply", ascii}, {"little.ply", binary(false)}, {"big.ply", binary(true)}};
  for (const auto& [name, text] : files) {
    const TriMesh m = read_mesh(temp_file(name, text));
    ASSERT_EQ(m.num_vertices(), 5) << name;
    ASSERT_EQ(m.num_faces(), 3) << name;  // the quad's two triangles and the triangle
    EXPECT_EQ(m.polygon_ids[2], 1) << name;
    for (int v = 0; v < 5; ++v)
      for (int k = 0; k < 3; ++k) EXPECT_EQ(m.positions(v, k), positions[v][k]) << name << " vertex " << v;  // doubles kept whole
  }
  // A header of lone CRs whose data starts with a byte 10 (an LF), and before the vertices an
  // element of no properties declared a trillion times.
  std::string cr = "ply\rformat binary_little_endian 1.0\relement nothing 1099511627776\relement vertex 3\r"
                   "property uchar x\rproperty uchar y\rproperty uchar z\relement face 1\r"
                   "property list uchar uchar vertex_indices\rend_header\r";
  for (const unsigned char byte : {10, 0, 0, 11, 0, 0, 10, 1, 0, 3, 0, 1, 2}) cr += static_cast<char>(byte);
  const TriMesh crs = read_mesh(temp_file("cr.ply", cr));
  ASSERT_EQ(crs.num_vertices(), 3);
  EXPECT_EQ(crs.positions(0, 0), 10);
  EXPECT_EQ(crs.positions(2, 1), 1);
  EXPECT_EQ(crs.num_faces(), 1);
  // The magic word in capitals and CRLF lines, as COMPAS writes them.
  const TriMesh capitals = read_mesh(temp_file(
      "capitals.ply", "PLY\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty float x\r\nproperty float y\r\n"
                      "property float z\r\nelement face 1\r\nproperty list uchar int vertex_indices\r\nend_header\r\n"
                      "0 0 0\r\n1 0 0\r\n0 1 0\r\n3 0 1 2\r\n"));
  EXPECT_EQ(capitals.num_vertices(), 3);
  EXPECT_EQ(capitals.num_faces(), 1);
}

TEST(ReadMesh, MalformedPlyFilesSayWhatAndWhere) {
  const std::string head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                           "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  expect_has(read_error("empty.ply", ""), "the PLY file is empty");
  expect_has(read_error("notply.ply", "solid x\n"), "not a PLY file");
  expect_has(read_error("noend.ply", "ply\nformat ascii 1.0\nelement vertex 3\n"), "the header has no end_header line");
  expect_has(read_error("type.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty real x\nend_header\n"),
             "PLY line 4: unknown property type 'real'");
  expect_has(read_error("noxyz.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n"),
             "the vertex element has no x, y and z properties");
  expect_has(read_error("word.ply", head + "0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n"), "PLY line 11: expected a number for y of vertex 1, got 'zero'");
  expect_has(read_error("short.ply", head + "0 0 0\n1 0 0\n0 1 0\n"), "the file ends in face 0 of 1");
  // One vertex missing: the face's line is read as the third vertex, and says so.
  expect_has(read_error("fewer.ply", head + "0 0 0\n1 0 0\n3 0 1 2\n"), "PLY line 12: vertex 2 has 4 numbers, more than");
  expect_has(read_error("list.ply", head + "0 0 0\n1 0 0\n0 1 0\n3 0 1\n"), "PLY line 13: face 0 has 3 numbers, fewer than");
  expect_has(read_error("count.ply", head + "0 0 0\n1 0 0\n0 1 0\n2.5 0 1 2\n"),
             "expected an integer for the count of vertex_indices of face 0, got 2.5");
  expect_has(read_error("late.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n"),
             "PLY line 5: the vertex element has no x, y and z properties");  // the end_header line
  // Binary: counts the bytes cannot hold are refused before any is read (a header that ends the
  // file, 2^40 vertices), and an element with no properties holds no data however many it has.
  const std::string binary_xyz = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                                 "property float y\nproperty float z\n";
  expect_has(read_error("header_only.ply", binary_xyz + "end_header"), "more than the 0 bytes after it can hold");
  std::string cut = "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                    "property float z\nend_header\n" + std::string(20, '\0');
  expect_has(read_error("cut.ply", cut), "PLY binary data: the header's element 'vertex' has 2, more than the 20 bytes");
  // A list longer than the bytes left: found where it happens.
  std::string list = binary_xyz + "element face 1\nproperty list uchar int vertex_indices\nend_header\n" +
                     std::string(36, '\0') + "\x03" + std::string(4, '\0');
  expect_has(read_error("list.ply", list), "PLY binary data: the file ends in face 0 of 1 (it is cut short)");
}

TEST(ReadMesh, StlBinaryAndAsciiWeldTheirCornersAndNameWhatIsWrong) {
  // Two facets sharing an edge, one corner at -0 where the other has +0: four vertices.
  const float corners[2][3][3] = {{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{1, 0, 0}, {1, 1, 0}, {-0.0f, 1, 0}}};
  auto binary = [&](const std::string& header) {
    std::string out = header;
    out.resize(80, ' ');
    const uint32_t count = 2;
    out.append(reinterpret_cast<const char*>(&count), 4);  // the test host is little-endian, as STL is
    for (const auto& facet : corners) {
      out.append(12, '\0');  // the normal
      out.append(reinterpret_cast<const char*>(facet), sizeof facet);
      out.append(2, '\0');
    }
    return out;
  };
  std::string ascii = "solid part one\n";
  for (int f = 0; f < 2; ++f) {
    ascii += "  facet normal 0 0 1\n    outer loop\n";
    for (const auto& q : corners[f]) {
      std::ostringstream line;
      line << "      vertex " << q[0] << ' ' << q[1] << ' ' << q[2] << '\n';
      ascii += line.str();
    }
    ascii += "    endloop\n  endfacet\n";
    if (f == 0) ascii += "endsolid part one\nsolid part two\n";  // two solids in one file
  }
  ascii += "endsolid\n";
  for (const auto& [name, text] : {std::pair<std::string, std::string>{"b.stl", binary("binary")},
                                   {"solid.stl", binary("solid but binary")}, {"a.stl", ascii}}) {
    const TriMesh m = read_mesh(temp_file(name, text));
    EXPECT_EQ(m.num_vertices(), 4) << name;
    ASSERT_EQ(m.num_faces(), 2) << name;
    EXPECT_EQ(m.triangles(1, 0), 1) << name;
    EXPECT_EQ(m.triangles(1, 2), 2) << name;  // -0 welded with +0
  }
  const std::string facet = "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n";
  expect_has(read_error("empty.stl", ""), "the STL file is empty");
  expect_has(read_error("word.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 blah\n"),
             "STL line 4: expected a number for a vertex of facet 0, got 'blah'");
  expect_has(read_error("control.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 \x10 0\n"), "got '\\x10'");
  expect_has(read_error("four.stl", "solid x\n" + facet + "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                                    "vertex 0 1 0\nvertex 1 1 0\nendloop\nendfacet\nendsolid\n"),
             "STL line 15: facet 1 has 4 vertices (3 expected)");
  expect_has(read_error("two.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\n"),
             "STL line 6: facet 0 has 2 vertices (3 expected)");
  expect_has(read_error("noend.stl", "solid x\n" + facet), "the file ends after facet 1 (no endsolid)");
  std::string cut = binary("binary");
  cut.resize(cut.size() - 10);
  expect_has(read_error("cut.stl", cut), "a binary STL of 2 facets needs 184 bytes, the file has 174");
  // Also where the header's bytes look like UTF-16 text.
  std::string odd = binary(std::string("a\0b\0", 4));
  odd.resize(odd.size() - 10);
  expect_has(read_error("odd.stl", odd), "a binary STL of 2 facets needs 184 bytes");
}

TEST(ReadMesh, NonManifoldInputIsKeptNotDropped) {
  // Three triangles on one edge: OpenMesh's own mesh builder would drop the third.
  const std::string path = temp_file("fin.obj", "v 0 0 0\nv 1 0 0\nv 0.5 1 0\nv 0.5 -1 0\nv 0.5 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n");
  const TriMesh m = read_mesh(path);
  EXPECT_EQ(m.num_faces(), 3);
  EXPECT_NE(error_of(m).find("non-manifold edge"), std::string::npos);
}

struct FileCase {
  const char* file;
  int vertices, polygons, triangles;
};

TEST(ReadMesh, RealFilesHaveTheFileCounts) {
  const FileCase cases[] = {
      {"eight.off", 766, 1536, 1536},       {"torus.off", 1200, 2400, 2400},
      {"fertility.off", 4494, 9000, 9000},  {"3holes.off", 3596, 7200, 7200},
      {"kitten.nf20k.off", 10000, 20000, 20000}, {"bob_tri.obj", 5344, 10688, 10688},
      {"spot.obj", 2930, 5856, 5856},       {"decimated-knight.off", 502, 1000, 1000},
      {"eight.open.off", 814, 1536, 1536},  {"eight.hole.off", 765, 1530, 1530},
      {"hemisphere.off", 1861, 3600, 3600}, {"halftunnel.off", 831, 784, 1568},
      {"camelhead.off", 11381, 22704, 22704}, {"horse_quad.obj", 2400, 2398, 4796},
      {"suzanne.obj", 507, 500, -1},        {"cow.obj", 2903, 5804, 5804},
      {"hourglass_ico.obj", 23, 40, 40},    {"beetle.obj", 1148, 2053, 2053},
      {"teapot.obj", 3644, 6320, 6320},     {"moebius.obj", 280, 224, 448},
      {"cube_poly.off", 8, 7, 12},          {"mesh_with_colors.off", 8, 4, 6},
      {"double-torus-3-holes.off", 228, 201, 428},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.file);
    const TriMesh m = read_mesh(data(c.file));
    EXPECT_EQ(m.num_vertices(), c.vertices);
    if (c.triangles >= 0) EXPECT_EQ(m.num_faces(), c.triangles);
    ASSERT_EQ(m.polygon_ids.size(), m.num_faces());
    // polygon ids run 0..P-1, non-decreasing, each polygon present.
    EXPECT_EQ(m.polygon_ids[0], 0);
    EXPECT_EQ(m.polygon_ids[m.num_faces() - 1], c.polygons - 1);
    for (int f = 1; f < m.num_faces(); ++f) ASSERT_LE(m.polygon_ids[f] - m.polygon_ids[f - 1], 1);
    for (int f = 1; f < m.num_faces(); ++f) ASSERT_GE(m.polygon_ids[f], m.polygon_ids[f - 1]);
  }
}

TEST(WriteMesh, ObjRoundTripColoredPlyAndAtomicWrite) {
  const TriMesh sphere = uv_sphere(6, 8, 2.5);
  const std::string obj = temp_file("out.obj", "old contents");
  write_obj(obj, sphere);
  const TriMesh back = read_mesh(obj);
  ASSERT_EQ(back.num_vertices(), sphere.num_vertices());
  ASSERT_EQ(back.num_faces(), sphere.num_faces());
  EXPECT_EQ(back.triangles, sphere.triangles);
  EXPECT_LT((back.positions - sphere.positions).cwiseAbs().maxCoeff(), 1e-6);  // OpenMesh reads floats

  std::vector<std::array<unsigned char, 3>> colors(sphere.num_faces(), {255, 0, 10});
  const std::string ply = temp_file("out.ply", "");
  write_colored_ply(ply, sphere, colors);
  std::ifstream in(ply);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("element face " + std::to_string(sphere.num_faces())), std::string::npos);
  EXPECT_NE(text.find("property uchar red"), std::string::npos);
  EXPECT_NE(text.find(" 255 0 10\n"), std::string::npos);
  const TriMesh ply_back = read_mesh(ply);
  EXPECT_EQ(ply_back.num_faces(), sphere.num_faces());
  EXPECT_EQ(ply_back.triangles, sphere.triangles);
  colors.pop_back();
  EXPECT_THROW(write_colored_ply(ply, sphere, colors), InvalidInputError);

  // No temporary file is left beside the target; a missing directory is an IOError.
  const fs::path dir = fs::path(obj).parent_path();
  write_file_atomic((dir / "atomic.txt").string(), "first");
  write_file_atomic((dir / "atomic.txt").string(), "second");
  std::ifstream a(dir / "atomic.txt");
  std::string got;
  a >> got;
  EXPECT_EQ(got, "second");
  for (const auto& entry : fs::directory_iterator(dir))
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << entry.path();
  EXPECT_THROW(write_file_atomic((dir / "no_such_dir" / "x.txt").string(), "x"), IOError);
}

// ---------------------------------------------------------------- validation

TEST(Validate, BrokenSyntheticShapesAreRejectedWithTheDefectAndAnIndex) {
  std::string e = error_of(pinched_cones());
  EXPECT_NE(e.find("non-manifold vertex: 1 vertex (first: 0)"), std::string::npos) << e;
  // Where it is, for files whose vertex numbers are the reader's (STL).
  std::ostringstream apex;
  apex.precision(9);
  apex << "the first at (" << pinched_cones().positions(0, 0) << ", " << pinched_cones().positions(0, 1) << ", "
       << pinched_cones().positions(0, 2) << ")";
  EXPECT_NE(e.find(apex.str()), std::string::npos) << e;
  // The fans are walked without assuming an orientation: with every other face reversed the
  // apex is still two fans (and nothing else is reported before it).
  TriMesh mixed = pinched_cones();
  for (int f = 0; f < mixed.num_faces(); f += 2) std::swap(mixed.triangles(f, 1), mixed.triangles(f, 2));
  e = error_of(mixed);
  EXPECT_NE(e.find("non-manifold vertex: 1 vertex (first: 0)"), std::string::npos) << e;
  e = error_of(with_degenerate_face());
  EXPECT_NE(e.find("degenerate face: 1 face (first: 2)"), std::string::npos) << e;
  e = error_of(with_non_manifold_edge());
  EXPECT_NE(e.find("non-manifold edge: 1 edge (first: (0, 1))"), std::string::npos) << e;
  EXPECT_NE(e.find("; the first from ("), std::string::npos) << e;
  e = error_of(mobius_strip());
  EXPECT_NE(e.find("non-orientable component: 1 component"), std::string::npos) << e;
}

TEST(Validate, NonManifoldVertexOnTheBoundary) {
  // Two triangles touching at vertex 2 only (a bow tie).
  TriMesh m;
  m.positions.resize(5, 3);
  m.positions << 0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0, 2, 0, 1, 2, 0;
  m.triangles.resize(2, 3);
  m.triangles << 0, 1, 2, 2, 4, 3;
  const std::string e = error_of(m);
  EXPECT_NE(e.find("non-manifold vertex: 1 vertex (first: 2)"), std::string::npos) << e;
}

TEST(Validate, RealBrokenMeshes) {
  const std::pair<const char*, const char*> cases[] = {
      {"cow.obj", "non-manifold vertex: 1 vertex (first: "},
      {"hourglass_ico.obj", "non-manifold vertex: 1 vertex (first: "},
      {"beetle.obj", "non-manifold edge: "},
      {"teapot.obj", "non-manifold vertex: 38 vertices (first: "},
      {"moebius.obj", "non-orientable component: 1 component (first: "},
  };
  for (const auto& [file, message] : cases) {
    const std::string e = error_of(read_mesh(data(file)));
    EXPECT_NE(e.find(message), std::string::npos) << file << ": " << e;
  }
}

struct ValidCase {
  const char* file;
  int genus, components, loops;
};

TEST(Validate, RealValidMeshesHaveTheirGenus) {
  const ValidCase cases[] = {
      {"eight.off", 2, 1, 0},        {"torus.off", 1, 1, 0},       {"fertility.off", 4, 1, 0},
      {"3holes.off", 3, 1, 0},       {"kitten.nf20k.off", 1, 1, 0}, {"bob_tri.obj", 1, 1, 0},
      {"spot.obj", 0, 1, 0},         {"decimated-knight.off", 0, 1, 0}, {"eight.open.off", 0, 1, 4},
      {"eight.hole.off", 2, 1, 1},   {"hemisphere.off", 0, 1, 1},  {"halftunnel.off", 0, 1, 3},
      {"camelhead.off", 0, 1, 1},    {"horse_quad.obj", 0, 1, 0},  {"suzanne.obj", 0, 3, 4},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.file);
    const TriMesh m = read_mesh(data(c.file));
    const ValidMesh v = validate_mesh(m);
    EXPECT_EQ(v.report.components, c.components);
    EXPECT_EQ(v.report.boundary_loops, c.loops);
    EXPECT_EQ(genus_of(v), c.genus);
    EXPECT_EQ(v.mesh.triangles, m.triangles);  // already consistently oriented: unchanged
    EXPECT_EQ(v.mesh.polygon_ids, m.polygon_ids);
    expect_topology_invariants(v.topology);
    // The components found while orienting are face_components' (suzanne has three).
    const FaceComponents fc = face_components(v.topology);
    EXPECT_EQ(v.components.count, fc.count);
    EXPECT_EQ(v.components.component_of_face, fc.component_of_face);
  }
  // Faces of two components interleaved, consistently oriented (nothing to flip: components
  // joined in index order) and with every third face of one reversed (oriented by a traversal,
  // the majority kept): numbered by their lowest face either way.
  for (const bool some_reversed : {false, true}) {
    SCOPED_TRACE(some_reversed ? "some reversed" : "consistent");
    TriMesh two = two_spheres();
    Triangles mixed(two.num_faces(), 3);
    const int half = two.num_faces() / 2;
    int reversed = 0;
    for (int i = 0; i < half; ++i) {
      mixed.row(2 * i) = two.triangles.row(half + i);
      const bool reverse = some_reversed && i % 3 == 0;
      mixed.row(2 * i + 1) = reverse ? two.triangles.row(i).reverse().eval() : two.triangles.row(i).eval();
      reversed += reverse;
    }
    two.triangles = mixed;
    const ValidMesh v = validate_mesh(two);
    const FaceComponents fc = face_components(v.topology);
    EXPECT_EQ(v.components.count, 2);
    EXPECT_EQ(v.components.component_of_face, fc.component_of_face);
    EXPECT_EQ(v.report.reoriented_faces, reversed);
  }
}

TEST(Validate, BasicDefectsBuiltInCode) {
  const TriMesh good = uv_sphere(6, 8);
  TriMesh m;
  EXPECT_NE(error_of(m).find("empty mesh"), std::string::npos);

  m = good;
  m.triangles(3, 1) = 9999;
  m.triangles(7, 2) = -1;
  std::string e = error_of(m);
  EXPECT_NE(e.find("out-of-range vertex index: 2 corners (first: face 3 corner 1 = 9999, face 7 corner 2 = -1)"),
            std::string::npos) << e;
  m.positions(0, 0) = std::numeric_limits<double>::quiet_NaN();  // range is reported first
  EXPECT_NE(error_of(m).find("out-of-range"), std::string::npos);

  m = good;
  m.positions(5, 1) = std::numeric_limits<double>::quiet_NaN();
  m.positions(9, 2) = std::numeric_limits<double>::infinity();
  e = error_of(m);
  EXPECT_NE(e.find("non-finite coordinates (NaN or inf): 2 vertices (first: 5, 9)"), std::string::npos) << e;

  // NaN on an unreferenced vertex is ignored, and the vertex is counted.
  m = good;
  m.positions.conservativeResize(good.num_vertices() + 1, 3);
  m.positions.row(good.num_vertices()).setConstant(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(validate_mesh(m).report.unreferenced_vertices, 1);

  m = good;
  m.polygon_ids = Eigen::VectorXi::Zero(good.num_faces() - 1);
  EXPECT_NE(error_of(m).find("polygon_ids"), std::string::npos);

  m = good;
  m.triangles(4, 2) = m.triangles(4, 0);
  e = error_of(m);
  EXPECT_NE(e.find("face repeating a vertex: 1 face (first: 4)"), std::string::npos) << e;

  // A face repeated (in reverse order) closes a second sheet on the same edges.
  m = good;
  m.triangles.conservativeResize(good.num_faces() + 1, 3);
  m.triangles.row(good.num_faces()) << good.triangles(10, 2), good.triangles(10, 1), good.triangles(10, 0);
  e = error_of(m);
  EXPECT_NE(e.find("repeated face: 1 face (first: " + std::to_string(good.num_faces()) + ")"), std::string::npos) << e;
  // Two copies of a lone triangle (edges not otherwise shared).
  TriMesh pair;
  pair.positions.resize(3, 3);
  pair.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  pair.triangles.resize(2, 3);
  pair.triangles << 0, 1, 2, 1, 0, 2;
  e = error_of(pair);
  EXPECT_NE(e.find("repeated face: 1 face (first: 1)"), std::string::npos) << e;
}

TEST(Validate, ReversedFacesAreReorientedInPlace) {
  const TriMesh good = uv_sphere(8, 12);
  TriMesh m = good;
  for (int f : {0, 5, 17, 40, 41}) std::swap(m.triangles(f, 1), m.triangles(f, 2));
  m.polygon_ids = Eigen::VectorXi::LinSpaced(m.num_faces(), 0, m.num_faces() - 1);
  const ValidMesh v = validate_mesh(m);
  EXPECT_EQ(v.report.reoriented_faces, 5);
  EXPECT_EQ(v.mesh.triangles, good.triangles);  // order and vertex indices kept, flips undone
  EXPECT_EQ(v.mesh.polygon_ids, m.polygon_ids);
  EXPECT_EQ(v.mesh.positions, m.positions);
  // The returned connectivity is exactly build_topology of the returned mesh.
  const Topology t = build_topology(v.mesh);
  EXPECT_EQ(v.topology.tail, t.tail);
  EXPECT_EQ(v.topology.twin, t.twin);
  EXPECT_EQ(v.topology.vertex_halfedge, t.vertex_halfedge);

  // An open mesh with a flipped majority keeps the majority: all but the flipped minority stay.
  TriMesh d = disk(2, 8);
  for (int f = 0; f < 3; ++f) std::swap(d.triangles(f, 1), d.triangles(f, 2));
  const ValidMesh vd = validate_mesh(d);
  EXPECT_EQ(vd.report.reoriented_faces, 3);
  EXPECT_EQ(vd.mesh.triangles, disk(2, 8).triangles);
  const Topology td = build_topology(vd.mesh);
  EXPECT_EQ(vd.topology.twin, td.twin);
  EXPECT_EQ(vd.topology.vertex_halfedge, td.vertex_halfedge);
}

TEST(Validate, MillionFaceTorus) {
  const ValidMesh v = validate_mesh(subdivided_torus(6));
  EXPECT_EQ(v.mesh.num_faces(), 1048576);
  EXPECT_EQ(euler_characteristic(v.topology), 0);
  EXPECT_EQ(v.report.reoriented_faces, 0);
}

}  // namespace
}  // namespace paragraph
