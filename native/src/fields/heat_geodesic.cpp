// Heat method for geodesic distance (Crane, Weischedel, Wardetzky 2013), with the factorizations
// of the heat step and of the Poisson step computed once per mesh.
//
// Discretization: piecewise-linear finite elements. L is the (positive semi-definite) cotangent
// Laplacian, M the lumped (barycentric) mass matrix. Boundaries: Neumann conditions only (the
// natural condition of the cotangent Laplacian); the paper's average of Neumann and Dirichlet
// heat solutions is not used, which keeps one factorization per step. Unreferenced vertices get
// identity rows in both systems and value 0 in every result.
#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <sstream>
#include <thread>

#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "paragraph/errors.h"
#include "paragraph/fields/fields.h"

namespace paragraph::fields {

namespace {

using SparseMatrix = Eigen::SparseMatrix<double>;
using Triplet = Eigen::Triplet<double>;
using Solver = Eigen::SimplicialLDLT<SparseMatrix>;

}  // namespace

struct HeatGeodesicSolver::Impl {
  int num_vertices = 0;
  int num_faces = 0;
  Triangles triangles;
  // Per corner (3F): A_f * grad(phi_i) on face f = 0.5 * n_f x e_i, e_i the opposite edge.
  std::vector<Eigen::Vector3d> area_gradients;
  std::vector<int> vertex_component;  // -1 for unreferenced vertices
  int num_components = 0;
  std::vector<int> pinned;  // one vertex per component, fixed to 0 in the Poisson solve
  Solver heat;
  Solver poisson;
};

HeatGeodesicSolver::HeatGeodesicSolver(const TriMesh& mesh, const Topology& topology,
                                       const HeatOptions& options)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  const int nv = mesh.num_vertices();
  const int nf = mesh.num_faces();
  if (nf == 0) throw InvalidInputError("HeatGeodesicSolver: the mesh has no faces");
  if (topology.num_vertices != nv || topology.num_faces != nf)
    throw InvalidInputError("HeatGeodesicSolver: topology does not match the mesh");
  if (!(options.time_scale > 0.0) || !std::isfinite(options.time_scale))
    throw InvalidInputError("HeatGeodesicSolver: time_scale must be positive and finite");
  s.num_vertices = nv;
  s.num_faces = nf;
  s.triangles = mesh.triangles;

  // Components per vertex from face components.
  const FaceComponents fc = face_components(topology);
  s.num_components = fc.count;
  s.vertex_component.assign(nv, -1);
  for (int f = 0; f < nf; ++f)
    for (int c = 0; c < 3; ++c) s.vertex_component[mesh.triangles(f, c)] = fc.component_of_face[f];
  s.pinned.assign(fc.count, -1);
  for (int v = 0; v < nv; ++v) {
    const int c = s.vertex_component[v];
    if (c >= 0 && s.pinned[c] < 0) s.pinned[c] = v;
  }
  std::vector<char> is_pinned(nv, 0);
  for (int p : s.pinned) is_pinned[p] = 1;

  // Geometry: hat-function gradients, cotangent weights, lumped masses, mean edge length.
  s.area_gradients.assign(3 * static_cast<size_t>(nf), Eigen::Vector3d::Zero());
  Eigen::VectorXd mass = Eigen::VectorXd::Zero(nv);
  std::vector<Triplet> lap;  // off-diagonal weights w_ij (L_ij = -w_ij) and their diagonals
  lap.reserve(12 * static_cast<size_t>(nf));
  Eigen::VectorXd diag = Eigen::VectorXd::Zero(nv);
  double edge_sum = 0.0;
  double area_sum = 0.0;
  for (int f = 0; f < nf; ++f) {
    const int idx[3] = {mesh.triangles(f, 0), mesh.triangles(f, 1), mesh.triangles(f, 2)};
    Eigen::Vector3d p[3];
    for (int c = 0; c < 3; ++c) p[c] = mesh.positions.row(idx[c]).transpose();
    Eigen::Vector3d e[3];  // e[c] is opposite corner c, running ccw
    for (int c = 0; c < 3; ++c) e[c] = p[(c + 2) % 3] - p[(c + 1) % 3];
    const Eigen::Vector3d cross = e[2].cross(-e[1]);  // (p1 - p0) x (p2 - p0)
    const double cross_norm = cross.norm();
    const double area = 0.5 * cross_norm;
    area_sum += area;
    for (int c = 0; c < 3; ++c) {
      edge_sum += e[c].norm();
      mass[idx[c]] += area / 3.0;
    }
    const double scale = e[0].squaredNorm() + e[1].squaredNorm() + e[2].squaredNorm();
    if (cross_norm > 1e-14 * scale) {
      const Eigen::Vector3d n = cross / cross_norm;
      for (int c = 0; c < 3; ++c) s.area_gradients[3 * f + c] = 0.5 * n.cross(e[c]);
    }
    // Guarded cotangent: the denominator never drops below a tiny fraction of the face scale.
    const double denom = std::max(cross_norm, 1e-12 * scale);
    for (int c = 0; c < 3; ++c) {
      // Angle at corner c lies between -e[(c+1)%3] and e[(c+2)%3].
      const double cot = -e[(c + 1) % 3].dot(e[(c + 2) % 3]) / denom;
      const double w = 0.5 * cot;
      const int i = idx[(c + 1) % 3], j = idx[(c + 2) % 3];
      lap.emplace_back(i, j, w);
      diag[i] += w;
      diag[j] += w;
    }
  }
  const double mean_edge = edge_sum / (3.0 * nf);
  const double mean_area = area_sum / nf;
  if (!std::isfinite(mean_edge) || !(mean_edge > 0.0))
    throw InvalidInputError("HeatGeodesicSolver: zero or non-finite mean edge length");
  const double t = options.time_scale * mean_edge * mean_edge;
  const double min_mass = 1e-10 * std::max(mean_area, std::numeric_limits<double>::min());

  std::vector<Triplet> heat_t, poisson_t;
  heat_t.reserve(2 * lap.size() + nv);
  poisson_t.reserve(2 * lap.size() + nv);
  for (const Triplet& w : lap) {
    const int i = w.row(), j = w.col();
    heat_t.emplace_back(i, j, -t * w.value());
    heat_t.emplace_back(j, i, -t * w.value());
    if (!is_pinned[i] && !is_pinned[j]) {
      poisson_t.emplace_back(i, j, -w.value());
      poisson_t.emplace_back(j, i, -w.value());
    }
  }
  for (int v = 0; v < nv; ++v) {
    if (s.vertex_component[v] < 0) {
      heat_t.emplace_back(v, v, 1.0);
      poisson_t.emplace_back(v, v, 1.0);
      continue;
    }
    heat_t.emplace_back(v, v, std::max(mass[v], min_mass) + t * diag[v]);
    poisson_t.emplace_back(v, v, is_pinned[v] ? 1.0 : diag[v]);
  }
  SparseMatrix heat_matrix(nv, nv), poisson_matrix(nv, nv);
  heat_matrix.setFromTriplets(heat_t.begin(), heat_t.end());
  poisson_matrix.setFromTriplets(poisson_t.begin(), poisson_t.end());
  if (!heat_matrix.coeffs().allFinite() || !poisson_matrix.coeffs().allFinite())
    throw SolverError("HeatGeodesicSolver: non-finite entries in the Laplacian");

  // The two factorizations are independent: run them side by side.
  std::exception_ptr failure;
  std::thread worker([&] {
    try {
      s.poisson.compute(poisson_matrix);
    } catch (...) {
      failure = std::current_exception();
    }
  });
  try {
    s.heat.compute(heat_matrix);
  } catch (...) {
    worker.join();
    throw SolverError("HeatGeodesicSolver: heat factorization failed (out of memory?)");
  }
  worker.join();
  if (failure)
    throw SolverError("HeatGeodesicSolver: Poisson factorization failed (out of memory?)");
  if (s.heat.info() != Eigen::Success)
    throw SolverError("HeatGeodesicSolver: factorization of M + tL failed");
  if (s.poisson.info() != Eigen::Success)
    throw SolverError("HeatGeodesicSolver: factorization of the pinned Laplacian failed");
  // SimplicialLDLT does not flag every indefinite matrix; both systems are positive definite, so
  // a non-positive pivot means a broken factorization.
  if (!(s.heat.vectorD().array() > 0.0).all())
    throw SolverError("HeatGeodesicSolver: M + tL is not positive definite");
  if (!(s.poisson.vectorD().array() > 0.0).all())
    throw SolverError("HeatGeodesicSolver: the pinned Laplacian is singular (isolated vertex?)");
}

HeatGeodesicSolver::~HeatGeodesicSolver() = default;
HeatGeodesicSolver::HeatGeodesicSolver(HeatGeodesicSolver&&) noexcept = default;
HeatGeodesicSolver& HeatGeodesicSolver::operator=(HeatGeodesicSolver&&) noexcept = default;

Eigen::VectorXd HeatGeodesicSolver::distance(const std::vector<int>& sources) const {
  if (!impl_) throw InvalidInputError("HeatGeodesicSolver: used after being moved from");
  const Impl& s = *impl_;
  const int nv = s.num_vertices;
  if (sources.empty()) throw InvalidInputError("HeatGeodesicSolver::distance: no source vertices");
  std::vector<char> has_source(s.num_components, 0);
  Eigen::VectorXd u0 = Eigen::VectorXd::Zero(nv);
  for (int v : sources) {
    if (v < 0 || v >= nv) {
      std::ostringstream msg;
      msg << "HeatGeodesicSolver::distance: source " << v << " out of range [0, " << nv << ")";
      throw InvalidInputError(msg.str());
    }
    if (s.vertex_component[v] < 0) {
      std::ostringstream msg;
      msg << "HeatGeodesicSolver::distance: source " << v << " is an unreferenced vertex";
      throw InvalidInputError(msg.str());
    }
    u0[v] = 1.0;
    has_source[s.vertex_component[v]] = 1;
  }

  const Eigen::VectorXd u = s.heat.solve(u0);
  if (!u.allFinite()) throw SolverError("HeatGeodesicSolver::distance: heat solve is not finite");

  // Normalized gradient field X = -grad u / |grad u| per face, integrated against the hat
  // gradients: b_i = sum_f A_f X_f . grad(phi_i).
  Eigen::VectorXd b = Eigen::VectorXd::Zero(nv);
  for (int f = 0; f < s.num_faces; ++f) {
    const int i0 = s.triangles(f, 0), i1 = s.triangles(f, 1), i2 = s.triangles(f, 2);
    // Rescale before forming the gradient: far from the sources u underflows towards 0.
    const double m = std::max({std::abs(u[i0]), std::abs(u[i1]), std::abs(u[i2])});
    if (!(m > 0.0)) continue;
    const Eigen::Vector3d g = (u[i0] / m) * s.area_gradients[3 * f] +
                              (u[i1] / m) * s.area_gradients[3 * f + 1] +
                              (u[i2] / m) * s.area_gradients[3 * f + 2];
    const double gn = g.norm();
    if (!(gn > 0.0)) continue;
    const Eigen::Vector3d x = -g / gn;
    b[i0] += x.dot(s.area_gradients[3 * f]);
    b[i1] += x.dot(s.area_gradients[3 * f + 1]);
    b[i2] += x.dot(s.area_gradients[3 * f + 2]);
  }
  for (int p : s.pinned) b[p] = 0.0;
  for (int v = 0; v < nv; ++v)
    if (s.vertex_component[v] < 0) b[v] = 0.0;

  Eigen::VectorXd phi = s.poisson.solve(b);
  if (!phi.allFinite())
    throw SolverError("HeatGeodesicSolver::distance: Poisson solve is not finite");

  // Shift so that the smallest value over the sources of each component is 0.
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> shift(s.num_components, inf);
  for (int v : sources) {
    const int c = s.vertex_component[v];
    shift[c] = std::min(shift[c], phi[v]);
  }
  for (int v = 0; v < nv; ++v) {
    const int c = s.vertex_component[v];
    if (c < 0)
      phi[v] = 0.0;
    else if (!has_source[c])
      phi[v] = inf;
    else
      phi[v] = std::max(0.0, phi[v] - shift[c]);
  }
  for (int v : sources) phi[v] = 0.0;
  return phi;
}

Eigen::VectorXd geodesic_field(const TriMesh& mesh, const Topology& topology,
                               const std::vector<int>& sources, const HeatOptions& options) {
  return HeatGeodesicSolver(mesh, topology, options).distance(sources);
}

}  // namespace paragraph::fields
