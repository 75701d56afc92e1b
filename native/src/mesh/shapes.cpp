#include "paragraph/mesh/shapes.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Geometry>

#include "paragraph/errors.h"

namespace paragraph {
namespace {

constexpr double kPi = 3.14159265358979323846;

void require(bool ok, const char* shape, const std::string& what) {
  if (!ok) throw InvalidInputError(std::string(shape) + ": " + what);
}

// Assembles a TriMesh from growable lists.
struct Builder {
  std::vector<std::array<double, 3>> points;
  std::vector<std::array<int, 3>> faces;

  int add_point(double x, double y, double z) {
    points.push_back({x, y, z});
    return static_cast<int>(points.size()) - 1;
  }
  void add_face(int a, int b, int c) { faces.push_back({a, b, c}); }
  // Quad a-b-c-d in counter-clockwise order, split along a-c.
  void add_quad(int a, int b, int c, int d) {
    add_face(a, b, c);
    add_face(a, c, d);
  }
  TriMesh build() const {
    TriMesh m;
    m.positions.resize(static_cast<Eigen::Index>(points.size()), 3);
    for (size_t i = 0; i < points.size(); ++i)
      for (int k = 0; k < 3; ++k) m.positions(static_cast<Eigen::Index>(i), k) = points[i][k];
    m.triangles.resize(static_cast<Eigen::Index>(faces.size()), 3);
    for (size_t i = 0; i < faces.size(); ++i)
      for (int k = 0; k < 3; ++k) m.triangles(static_cast<Eigen::Index>(i), k) = faces[i][k];
    return m;
  }
};

// Closed cone: apex, a ring of `segments` base vertices at distance `height` along direction
// sign (+1 / -1 along z), and a base centre; normals outward. Appends to b.
void add_closed_cone(Builder& b, int apex, double sign, int segments) {
  std::vector<int> ring(segments);
  for (int j = 0; j < segments; ++j) {
    const double a = 2 * kPi * j / segments;
    ring[j] = b.add_point(std::cos(a), std::sin(a), sign * 1.0);
  }
  const int centre = b.add_point(0, 0, sign * 1.0);
  for (int j = 0; j < segments; ++j) {
    const int p = ring[j], q = ring[(j + 1) % segments];
    if (sign > 0) {
      // Apex below the base: side normals point outward/down, cap normal +z.
      b.add_face(apex, q, p);
      b.add_face(centre, p, q);
    } else {
      b.add_face(apex, p, q);
      b.add_face(centre, q, p);
    }
  }
}

}  // namespace

TriMesh uv_sphere(int rings, int segments, double radius) {
  require(rings >= 2, "uv_sphere", "rings must be >= 2");
  require(segments >= 3, "uv_sphere", "segments must be >= 3");
  require(std::isfinite(radius) && radius > 0, "uv_sphere", "radius must be positive");
  Builder b;
  const int north = b.add_point(0, 0, radius);
  for (int i = 1; i < rings; ++i) {
    const double theta = kPi * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double phi = 2 * kPi * j / segments;
      b.add_point(radius * std::sin(theta) * std::cos(phi), radius * std::sin(theta) * std::sin(phi),
                  radius * std::cos(theta));
    }
  }
  const int south = b.add_point(0, 0, -radius);
  auto at = [&](int i, int j) { return 1 + (i - 1) * segments + (j % segments); };
  for (int j = 0; j < segments; ++j) b.add_face(north, at(1, j), at(1, j + 1));
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j) b.add_quad(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
  for (int j = 0; j < segments; ++j) b.add_face(south, at(rings - 1, j + 1), at(rings - 1, j));
  return b.build();
}

TriMesh torus(double R, double r, int nu, int nv) {
  require(nu >= 3 && nv >= 3, "torus", "nu and nv must be >= 3");
  require(std::isfinite(R) && std::isfinite(r) && r > 0 && r < R, "torus", "need 0 < r < R");
  Builder b;
  b.points.reserve(static_cast<size_t>(nu) * nv);
  b.faces.reserve(2 * static_cast<size_t>(nu) * nv);
  for (int i = 0; i < nu; ++i) {
    const double u = 2 * kPi * i / nu;
    for (int j = 0; j < nv; ++j) {
      const double v = 2 * kPi * j / nv;
      const double rho = R + r * std::cos(v);
      // Axis of revolution x; the centre circle lies in the yz plane.
      b.add_point(r * std::sin(v), rho * std::cos(u), rho * std::sin(u));
    }
  }
  auto at = [&](int i, int j) { return (i % nu) * nv + (j % nv); };
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) b.add_quad(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
  return b.build();
}

TriMesh subdivided_torus(int level) {
  require(level >= 0 && level <= 7, "subdivided_torus", "level must be in [0, 7]");
  return torus(1.0, 0.4, 16 << level, 8 << level);
}

TriMesh genus_surface(int genus, int resolution) {
  require(genus >= 1 && genus <= 32, "genus_surface", "genus must be in [1, 32]");
  require(resolution >= 16 && resolution <= 1024, "genus_surface", "resolution must be in [16, 1024]");
  const double R = 1.0, r = 0.35, blend = 0.1;
  std::vector<double> centres(genus);
  for (int i = 0; i < genus; ++i) centres[i] = 2 * R * (i - 0.5 * (genus - 1));
  auto sdf = [&](double x, double y, double z) {
    double d = 0;
    for (int i = 0; i < genus; ++i) {
      const double q = std::hypot(x - centres[i], y) - R;
      const double t = std::hypot(q, z) - r;
      if (i == 0) {
        d = t;
      } else {  // polynomial smooth minimum
        const double h = std::max(blend - std::abs(d - t), 0.0) / blend;
        d = std::min(d, t) - h * h * blend * 0.25;
      }
    }
    return d;
  };
  const double h = 2 * (R + r) / resolution;
  const double margin = 2.5 * h;
  // A small irrational shift keeps the symmetry planes off the grid.
  const double x0 = centres.front() - (R + r) - margin + 0.1234567 * h;
  const double y0 = -(R + r) - margin + 0.0765432 * h;
  const double z0 = -r - margin + 0.0456789 * h;
  const int nx = static_cast<int>(std::ceil((centres.back() + R + r + margin - x0) / h)) + 1;
  const int ny = static_cast<int>(std::ceil((R + r + margin - y0) / h)) + 1;
  const int nz = static_cast<int>(std::ceil((r + margin - z0) / h)) + 1;
  // Grid points: (nx+1) x (ny+1) x (nz+1).
  const int px = nx + 1, py = ny + 1, pz = nz + 1;
  auto gid = [&](int i, int j, int k) { return (static_cast<int64_t>(i) * py + j) * pz + k; };
  const int64_t npoints = static_cast<int64_t>(px) * py * pz;
  std::vector<double> value(static_cast<size_t>(npoints));
  for (int i = 0; i < px; ++i)
    for (int j = 0; j < py; ++j)
      for (int k = 0; k < pz; ++k) {
        double f = sdf(x0 + i * h, y0 + j * h, z0 + k * h);
        if (std::abs(f) < 1e-9) f = 1e-9;  // no grid value exactly on the surface
        value[static_cast<size_t>(gid(i, j, k))] = f;
      }
  auto point_of = [&](int64_t id) {
    const int k = static_cast<int>(id % pz);
    const int j = static_cast<int>((id / pz) % py);
    const int i = static_cast<int>(id / (static_cast<int64_t>(pz) * py));
    return Eigen::Vector3d(x0 + i * h, y0 + j * h, z0 + k * h);
  };

  Builder b;
  std::unordered_map<uint64_t, int> edge_vertex;
  auto vertex_on = [&](int64_t a, int64_t c) {
    if (a > c) std::swap(a, c);
    const uint64_t key = static_cast<uint64_t>(a) * static_cast<uint64_t>(npoints) + static_cast<uint64_t>(c);
    auto it = edge_vertex.find(key);
    if (it != edge_vertex.end()) return it->second;
    const double fa = value[static_cast<size_t>(a)], fc = value[static_cast<size_t>(c)];
    // Clamped away from the grid points so that no triangle collapses.
    const double t = std::clamp(fa / (fa - fc), 0.02, 0.98);
    const Eigen::Vector3d p = (1 - t) * point_of(a) + t * point_of(c);
    const int v = b.add_point(p.x(), p.y(), p.z());
    edge_vertex.emplace(key, v);
    return v;
  };
  auto emit = [&](int p, int q, int s, const Eigen::Vector3d& outward) {
    const Eigen::Vector3d a(b.points[p][0], b.points[p][1], b.points[p][2]);
    const Eigen::Vector3d c(b.points[q][0], b.points[q][1], b.points[q][2]);
    const Eigen::Vector3d d(b.points[s][0], b.points[s][1], b.points[s][2]);
    if ((c - a).cross(d - a).dot(outward) >= 0)
      b.add_face(p, q, s);
    else
      b.add_face(p, s, q);
  };
  // Freudenthal (Kuhn) split of each cube into 6 tetrahedra along the main diagonal; it is
  // conforming across cubes, so the welded zero set is a closed manifold.
  static const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k) {
        for (const auto& perm : perms) {
          std::array<int64_t, 4> tet;
          int off[3] = {0, 0, 0};
          tet[0] = gid(i, j, k);
          for (int s = 0; s < 3; ++s) {
            off[perm[s]] = 1;
            tet[s + 1] = gid(i + off[0], j + off[1], k + off[2]);
          }
          std::array<int, 4> in, out;
          int n_in = 0, n_out = 0;
          for (int s = 0; s < 4; ++s) {
            if (value[static_cast<size_t>(tet[s])] < 0)
              in[n_in++] = s;
            else
              out[n_out++] = s;
          }
          if (n_in == 0 || n_out == 0) continue;
          Eigen::Vector3d outward = Eigen::Vector3d::Zero();
          for (int s = 0; s < n_out; ++s) outward += point_of(tet[out[s]]) / n_out;
          for (int s = 0; s < n_in; ++s) outward -= point_of(tet[in[s]]) / n_in;
          if (n_in == 1 || n_out == 1) {
            const bool lone_in = n_in == 1;
            const int lone = lone_in ? in[0] : out[0];
            const auto& others = lone_in ? out : in;
            emit(vertex_on(tet[lone], tet[others[0]]), vertex_on(tet[lone], tet[others[1]]),
                 vertex_on(tet[lone], tet[others[2]]), outward);
          } else {
            const int a = vertex_on(tet[in[0]], tet[out[0]]);
            const int c = vertex_on(tet[in[0]], tet[out[1]]);
            const int d = vertex_on(tet[in[1]], tet[out[1]]);
            const int e = vertex_on(tet[in[1]], tet[out[0]]);
            emit(a, c, d, outward);
            emit(a, d, e, outward);
          }
        }
      }
  return b.build();
}

TriMesh double_torus(int resolution) { return genus_surface(2, resolution); }

TriMesh open_cylinder(int rings, int segments) {
  require(rings >= 1, "open_cylinder", "rings must be >= 1");
  require(segments >= 3, "open_cylinder", "segments must be >= 3");
  Builder b;
  for (int i = 0; i <= rings; ++i)
    for (int j = 0; j < segments; ++j) {
      const double a = 2 * kPi * j / segments;
      b.add_point(std::cos(a), std::sin(a), 2.0 * i / rings);
    }
  auto at = [&](int i, int j) { return i * segments + (j % segments); };
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < segments; ++j) b.add_quad(at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j));
  return b.build();
}

TriMesh disk(int rings, int segments) {
  require(rings >= 1, "disk", "rings must be >= 1");
  require(segments >= 3, "disk", "segments must be >= 3");
  Builder b;
  const int centre = b.add_point(0, 0, 0);
  for (int i = 1; i <= rings; ++i)
    for (int j = 0; j < segments; ++j) {
      const double a = 2 * kPi * j / segments;
      const double rho = static_cast<double>(i) / rings;
      b.add_point(rho * std::cos(a), rho * std::sin(a), 0);
    }
  auto at = [&](int i, int j) { return 1 + (i - 1) * segments + (j % segments); };
  for (int j = 0; j < segments; ++j) b.add_face(centre, at(1, j), at(1, j + 1));
  for (int i = 1; i < rings; ++i)
    for (int j = 0; j < segments; ++j) b.add_quad(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
  return b.build();
}

TriMesh two_spheres() {
  const TriMesh s = uv_sphere(8, 12);
  TriMesh m;
  const int nv = s.num_vertices(), nf = s.num_faces();
  m.positions.resize(2 * nv, 3);
  m.triangles.resize(2 * nf, 3);
  m.positions.topRows(nv) = s.positions;
  m.positions.bottomRows(nv) = s.positions;
  m.positions.col(0).head(nv).array() -= 1.5;
  m.positions.col(0).tail(nv).array() += 1.5;
  m.triangles.topRows(nf) = s.triangles;
  m.triangles.bottomRows(nf) = s.triangles.array() + nv;
  return m;
}

TriMesh pinched_cones() {
  Builder b;
  const int apex = b.add_point(0, 0, 0);
  add_closed_cone(b, apex, +1.0, 8);
  add_closed_cone(b, apex, -1.0, 8);
  return b.build();
}

TriMesh with_degenerate_face() {
  Builder b;
  b.add_point(0, 0, 0);   // 0
  b.add_point(1, 0, 0);   // 1: on the segment 0-2
  b.add_point(2, 0, 0);   // 2
  b.add_point(1, 1, 0);   // 3
  b.add_point(1, -1, 0);  // 4
  b.add_face(0, 1, 3);
  b.add_face(1, 2, 3);
  b.add_face(0, 2, 1);  // zero area
  b.add_face(0, 4, 2);
  return b.build();
}

TriMesh with_non_manifold_edge() {
  Builder b;
  b.add_point(0, 0, 0);
  b.add_point(1, 0, 0);
  b.add_point(0.5, 1, 0);
  b.add_point(0.5, -1, 0);
  b.add_point(0.5, 0, 1);
  b.add_face(0, 1, 2);
  b.add_face(1, 0, 3);
  b.add_face(0, 1, 4);
  return b.build();
}

TriMesh mobius_strip() {
  const int n = 24;
  Builder b;
  for (int i = 0; i < n; ++i) {
    const double u = 2 * kPi * i / n;
    for (int s = 0; s < 2; ++s) {
      const double t = s == 0 ? -0.3 : 0.3;
      const double rho = 1 + t * std::cos(u / 2);
      b.add_point(rho * std::cos(u), rho * std::sin(u), t * std::sin(u / 2));
    }
  }
  // a_i = 2i (t = -0.3), b_i = 2i + 1; after a full turn a and b swap.
  for (int i = 0; i + 1 < n; ++i) b.add_quad(2 * i, 2 * (i + 1), 2 * (i + 1) + 1, 2 * i + 1);
  b.add_quad(2 * (n - 1), 1, 0, 2 * (n - 1) + 1);
  return b.build();
}

}  // namespace paragraph
