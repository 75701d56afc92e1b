// Farthest-point sampling by heat-method geodesic distance, and the integral geodesic field
// of Hilaga et al. (paper, Section 2.2).
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

#include <Eigen/Dense>

#include "paragraph/errors.h"
#include "paragraph/fields/fields.h"
#include "paragraph/mesh/geometry.h"

namespace paragraph::fields {

namespace {

// Vertex farthest (Euclidean) from the area-weighted barycenter of the faces with mask[f] set;
// ties go to the lowest index. -1 if no face is selected.
int farthest_from_barycenter(const TriMesh& mesh, const std::vector<char>& face_mask) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double area = 0.0;
  std::vector<char> used(mesh.num_vertices(), 0);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    if (!face_mask[f]) continue;
    const double w = triangle_area(mesh, f);
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (int c = 0; c < 3; ++c) {
      used[mesh.triangles(f, c)] = 1;
      centroid += mesh.positions.row(mesh.triangles(f, c)).transpose() / 3.0;
    }
    sum += w * centroid;
    area += w;
  }
  const Eigen::Vector3d center = area > 0.0 ? Eigen::Vector3d(sum / area) : Eigen::Vector3d::Zero();
  int best = -1;
  double best_d = -1.0;
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    if (!used[v]) continue;
    const double d = (mesh.positions.row(v).transpose() - center).squaredNorm();
    if (d > best_d) {
      best_d = d;
      best = v;
    }
  }
  return best;
}

// Farthest-point sampling over the vertices with allowed[v] set. Calls visit(sample, distance)
// for every sample with its geodesic distance field. Vertices at +inf (other components) are
// never picked unless allowed, in which case they are picked first (that spreads the samples
// over components).
template <typename Visit>
std::vector<int> sample(const HeatGeodesicSolver& solver, const std::vector<char>& allowed,
                        int count, int first, Visit&& visit) {
  std::vector<int> samples;
  const int nv = static_cast<int>(allowed.size());
  Eigen::VectorXd nearest = Eigen::VectorXd::Constant(nv, std::numeric_limits<double>::infinity());
  int next = first;
  while (static_cast<int>(samples.size()) < count && next >= 0) {
    samples.push_back(next);
    const Eigen::VectorXd d = solver.distance({next});
    visit(next, d);
    nearest = nearest.cwiseMin(d);
    for (int s : samples) nearest[s] = 0.0;  // exact: never pick a sample twice
    next = -1;
    double best = 0.0;
    for (int v = 0; v < nv; ++v)
      if (allowed[v] && nearest[v] > best) {
        best = nearest[v];
        next = v;
      }
  }
  return samples;
}

}  // namespace

std::vector<int> farthest_point_samples(const TriMesh& mesh, const HeatGeodesicSolver& solver,
                                        int count, int first) {
  const int nv = mesh.num_vertices();
  if (count < 0) throw InvalidInputError("farthest_point_samples: count must be >= 0");
  std::vector<char> allowed(nv, 0);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int c = 0; c < 3; ++c) allowed[mesh.triangles(f, c)] = 1;
  if (first >= 0) {
    if (first >= nv || !allowed[first]) {
      std::ostringstream msg;
      msg << "farthest_point_samples: first vertex " << first
          << " is out of range or not referenced by any face";
      throw InvalidInputError(msg.str());
    }
  } else if (first < -1) {
    throw InvalidInputError("farthest_point_samples: first must be a vertex index or -1");
  } else {
    first = farthest_from_barycenter(mesh, std::vector<char>(mesh.num_faces(), 1));
  }
  if (count == 0 || first < 0) return {};
  return sample(solver, allowed, count, first, [](int, const Eigen::VectorXd&) {});
}

Eigen::VectorXd integral_geodesic_field(const TriMesh& mesh, const Topology& topology,
                                        const IntegralGeodesicOptions& options) {
  const int nv = mesh.num_vertices();
  const int nf = mesh.num_faces();
  if (options.base_points < 1)
    throw InvalidInputError("integral_geodesic_field: base_points must be >= 1");
  const HeatGeodesicSolver solver(mesh, topology, options.heat);

  const FaceComponents fc = face_components(topology);
  std::vector<int> vertex_component(nv, -1);
  std::vector<double> star_area(nv, 0.0);  // area of the 1-star of each vertex
  std::vector<double> component_area(fc.count, 0.0);
  for (int f = 0; f < nf; ++f) {
    const double a = triangle_area(mesh, f);
    component_area[fc.component_of_face[f]] += a;
    for (int c = 0; c < 3; ++c) {
      vertex_component[mesh.triangles(f, c)] = fc.component_of_face[f];
      star_area[mesh.triangles(f, c)] += a;
    }
  }
  double total_area = 0.0;
  for (double a : component_area) total_area += a;

  Eigen::VectorXd f = Eigen::VectorXd::Zero(nv);
  for (int comp = 0; comp < fc.count; ++comp) {
    // Base points spread over components by area, at least one each.
    const double share = total_area > 0.0 ? component_area[comp] / total_area : 1.0 / fc.count;
    const int count = std::max(1, static_cast<int>(std::lround(options.base_points * share)));
    std::vector<char> face_mask(nf, 0), allowed(nv, 0);
    for (int g = 0; g < nf; ++g) face_mask[g] = fc.component_of_face[g] == comp;
    for (int v = 0; v < nv; ++v) allowed[v] = vertex_component[v] == comp;
    const int first = farthest_from_barycenter(mesh, face_mask);
    if (first < 0) continue;
    sample(solver, allowed, count, first, [&](int b, const Eigen::VectorXd& d) {
      for (int v = 0; v < nv; ++v)
        if (allowed[v]) f[v] += d[v] * star_area[b];
    });
    // Normalize per component to [0, 1] so that ranges are comparable between components.
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (int v = 0; v < nv; ++v)
      if (allowed[v]) {
        lo = std::min(lo, f[v]);
        hi = std::max(hi, f[v]);
      }
    const double range = hi - lo;
    for (int v = 0; v < nv; ++v)
      if (allowed[v]) f[v] = range > 0.0 ? (f[v] - lo) / range : 0.0;
  }
  return f;
}

}  // namespace paragraph::fields
