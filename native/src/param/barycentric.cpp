// Barycentric (Tutte / Floater) maps: weights, the sparse solve, and stretch reduction.
#include "paragraph/param/barycentric.h"

#include "chart_detail.h"

#include <Eigen/Geometry>
#include <Eigen/SparseCore>
#include <Eigen/SparseLU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <utility>

#include "multigrid.h"
#include "paragraph/errors.h"

namespace paragraph::param {

const char* to_string(WeightKind kind) {
  switch (kind) {
    case WeightKind::Uniform:
      return "uniform";
    case WeightKind::ShapePreserving:
      return "shape-preserving";
    case WeightKind::MeanValue:
      return "mean-value";
  }
  return "unknown";
}

namespace {

constexpr double kPi = 3.14159265358979323846;
// A ring edge shorter than this fraction of the ring's longest edge counts as degenerate.
constexpr double kDegenerateLength = 1e-12;
// No normalized weight is allowed below this: keeps every weight strictly positive even when
// a needle triangle makes an angle round to zero.
constexpr double kMinWeight = 1e-14;

using Row = std::vector<std::pair<int, double>>;

// The 1-ring of a vertex in clockwise order, and whether it is closed.
struct Ring {
  std::vector<int> neighbours;
  bool closed = false;
};

Ring vertex_ring(const Topology& t, int v) {
  Ring ring;
  const int h0 = t.vertex_halfedge[v];
  if (h0 < 0) return ring;
  // On the boundary vertex_halfedge is the one whose face has the incoming boundary half-edge:
  // the open ring starts with that half-edge's tail, then the heads of the cw sweep.
  if (t.twin[he_prev(h0)] < 0) ring.neighbours.push_back(t.tail[he_prev(h0)]);
  int h = h0;
  do {
    ring.neighbours.push_back(he_head(t, h));
    h = he_rotate_cw(t, h);
  } while (h >= 0 && h != h0 && static_cast<int>(ring.neighbours.size()) <= 3 * t.num_faces);
  ring.closed = h == h0;
  return ring;
}

// Normalizes a row of positive weights and floors tiny entries so that every one stays > 0.
void normalize(Row& row) {
  double sum = 0;
  for (const auto& e : row) sum += e.second;
  if (!(sum > 0) || !std::isfinite(sum)) {
    for (auto& e : row) e.second = 1.0;
    sum = static_cast<double>(row.size());
  }
  double sum2 = 0;
  for (auto& e : row) {
    e.second = std::max(e.second / sum, kMinWeight);
    sum2 += e.second;
  }
  for (auto& e : row) e.second /= sum2;
}

Row uniform_row(const std::vector<int>& nb) {
  Row row;
  for (int j : nb) row.emplace_back(j, 1.0);
  normalize(row);
  return row;
}

// w_j proportional to 1 / |x_j - x_i|, with zero-length edges clamped (they get the largest
// weight, which is the right limit: a coincident neighbour pulls hardest).
Row least_squares_row(const std::vector<Eigen::Vector3d>& d, const std::vector<int>& nb) {
  double max_len = 0;
  for (const auto& e : d) max_len = std::max(max_len, e.norm());
  if (!(max_len > 0) || !std::isfinite(max_len)) return uniform_row(nb);
  const double floor_len = kDegenerateLength * max_len;
  Row row;
  for (size_t k = 0; k < nb.size(); ++k) row.emplace_back(nb[k], 1.0 / std::max(d[k].norm(), floor_len));
  normalize(row);
  return row;
}

// Floater 2003: w_j = (tan(a_{j-1}/2) + tan(a_j/2)) / |x_j - x_i|, a_j the angle at x_i between
// neighbours j and j+1. Positive for any 3D star with non-degenerate triangles.
Row mean_value_row(const std::vector<Eigen::Vector3d>& d, const std::vector<int>& nb) {
  const int n = static_cast<int>(nb.size());
  std::vector<double> half_tan(n);
  for (int k = 0; k < n; ++k) {
    // tan(a/2) from sin and cos without forming the angle (which loses digits near pi):
    // s / (L + c) for acute corners, (L - c) / s for obtuse ones, L = |a||b|. A flat corner
    // (s = 0, c < 0) gets a large finite tangent instead of infinity.
    const Eigen::Vector3d& a = d[k];
    const Eigen::Vector3d& b = d[(k + 1) % n];
    const double s = a.cross(b).norm(), c = a.dot(b), l = a.norm() * b.norm();
    half_tan[k] = c >= 0 ? s / (l + c) : (l - c) / std::max(s, 1e-15 * l);
  }
  Row row;
  for (int k = 0; k < n; ++k) row.emplace_back(nb[k], (half_tan[(k + n - 1) % n] + half_tan[k]) / d[k].norm());
  normalize(row);
  return row;
}

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// Floater 1997: flatten the ring by the discrete geodesic polar map (lengths kept, angles
// scaled to sum 2 pi), then average over neighbours l the barycentric coordinates of the centre
// in the triangle (q_l, q_r, q_{r+1}) that contains it. Returns false when the flattened ring
// has a sector of angle >= pi (the centre is then outside some of those triangles).
bool shape_preserving_row(const std::vector<Eigen::Vector3d>& d, const std::vector<int>& nb, Row& row) {
  const int n = static_cast<int>(nb.size());
  if (n < 3) return false;
  std::vector<double> theta(n);
  double total = 0;
  for (int k = 0; k < n; ++k) {
    theta[k] = detail::angle_between(d[k], d[(k + 1) % n]);
    total += theta[k];
  }
  if (!(total > 0) || !std::isfinite(total)) return false;
  std::vector<double> phi(n + 1);  // phi[k] polar angle of q_k; phi[n] = 2 pi closes the ring
  phi[0] = 0;
  for (int k = 0; k < n; ++k) {
    const double sector = 2 * kPi * theta[k] / total;
    if (sector >= kPi * (1 - 1e-9)) return false;
    phi[k + 1] = phi[k] + sector;
  }
  phi[n] = 2 * kPi;
  std::vector<Eigen::Vector2d> q(n);
  for (int k = 0; k < n; ++k) {
    const double r = d[k].norm();
    q[k] = Eigen::Vector2d(r * std::cos(phi[k]), r * std::sin(phi[k]));
  }
  std::vector<double> lambda(n, 0.0);
  for (int l = 0; l < n; ++l) {
    double target = phi[l] + kPi;
    if (target >= 2 * kPi) target -= 2 * kPi;
    // Sector r with phi[r] <= target < phi[r + 1].
    int r = static_cast<int>(std::upper_bound(phi.begin(), phi.end(), target) - phi.begin()) - 1;
    r = std::clamp(r, 0, n - 1);
    const int s = (r + 1) % n;
    if (r == l || s == l) return false;  // cannot happen with all sectors < pi; be safe
    const Eigen::Vector2d &a = q[l], &b = q[r], &c = q[s];
    const double area = cross2(b - a, c - a);
    if (!(std::abs(area) > 0)) return false;
    // Barycentric coordinates of the origin; clamp rounding noise (the origin is inside).
    const double mu_a = std::max(0.0, cross2(b, c) / area);
    const double mu_b = std::max(0.0, cross2(c, a) / area);
    const double mu_c = std::max(0.0, cross2(a, b) / area);
    const double sum = mu_a + mu_b + mu_c;
    if (!(sum > 0) || !std::isfinite(sum)) return false;
    lambda[l] += mu_a / sum;
    lambda[r] += mu_b / sum;
    lambda[s] += mu_c / sum;
  }
  row.clear();
  for (int k = 0; k < n; ++k) row.emplace_back(nb[k], lambda[k] / n);
  normalize(row);
  return true;
}

void check_finite_uv(const UVs& uv, const char* what) {
  if (!uv.allFinite()) throw InvalidInputError(std::string(what) + " contains NaN or infinite values");
}

// The system (D - W) u = b over free vertices, with D the row sums of W, its factorization, and
// the right-hand sides from the fixed vertices. The sparsity pattern depends only on the weight
// graph, so re-solving with new weights of the same pattern (stretch reduction) refactors
// numerically without a new symbolic analysis.
class BarycentricSystem {
 public:
  BarycentricSystem(const WeightMatrix& weights, const std::vector<int>& fixed, const UVs& fixed_uv)
      : fixed_(fixed), fixed_uv_(fixed_uv) {
    const int n = static_cast<int>(weights.rows.size());
    if (static_cast<int>(fixed.size()) != n) {
      std::ostringstream msg;
      msg << "solve_barycentric: fixed has " << fixed.size() << " entries, the weight matrix " << n << " rows";
      throw InvalidInputError(msg.str());
    }
    check_finite_uv(fixed_uv, "solve_barycentric: fixed_uv");
    free_index_.assign(n, -1);
    for (int i = 0; i < n; ++i) {
      if (fixed[i] >= fixed_uv.rows()) {
        std::ostringstream msg;
        msg << "solve_barycentric: vertex " << i << " is pinned to row " << fixed[i] << " of fixed_uv, which has "
            << fixed_uv.rows() << " rows";
        throw InvalidInputError(msg.str());
      }
      if (fixed[i] < 0) free_index_[i] = num_free_++;
    }
    check_weights(weights);
    check_reachability(weights);
  }

  int num_free() const { return num_free_; }

  // Factors the system for these weights (same pattern as the first call) and solves for u, v.
  UVs solve(const WeightMatrix& weights) {
    const int n = static_cast<int>(weights.rows.size());
    UVs uv(n, 2);
    for (int i = 0; i < n; ++i)
      if (fixed_[i] >= 0) uv.row(i) = fixed_uv_.row(fixed_[i]);
    if (num_free_ == 0) return uv;

    std::vector<Eigen::Triplet<double>> triplets;
    Eigen::Matrix<double, Eigen::Dynamic, 2> rhs = Eigen::Matrix<double, Eigen::Dynamic, 2>::Zero(num_free_, 2);
    for (int i = 0; i < n; ++i) {
      const int fi = free_index_[i];
      if (fi < 0) continue;
      double diag = 0;
      for (const auto& [j, w] : weights.rows[i]) {
        if (j == i) continue;  // a self-weight cancels out of u_i = sum w_ij u_j / sum w_ij
        diag += w;
        const int fj = free_index_[j];
        if (fj >= 0)
          triplets.emplace_back(fi, fj, -w);
        else
          rhs.row(fi) += w * fixed_uv_.row(fixed_[j]);
      }
      triplets.emplace_back(fi, fi, diag);
    }
    Eigen::SparseMatrix<double> a(num_free_, num_free_);
    a.setFromTriplets(triplets.begin(), triplets.end());
    a.makeCompressed();

    Eigen::Matrix<double, Eigen::Dynamic, 2> x;
    if (num_free_ >= detail::kMultigridUnknowns && solve_iteratively(a, rhs, x)) {
      check_residual(a, rhs, x, "multigrid BiCGSTAB");
      for (int i = 0; i < n; ++i)
        if (free_index_[i] >= 0) uv.row(i) = x.row(free_index_[i]);
      return uv;
    }
    if (!analyzed_) {
      lu_.analyzePattern(a);
      analyzed_ = true;
    }
    lu_.factorize(a);
    if (lu_.info() != Eigen::Success)
      throw SolverError("solve_barycentric: sparse LU factorization failed (" + lu_.lastErrorMessage() + ") on " +
                        std::to_string(num_free_) + " free vertices");
    x = lu_.solve(rhs);
    // One step of iterative refinement with the same factors: rows with very unequal weights
    // (needle triangles) otherwise lose several digits.
    if (x.allFinite()) x += lu_.solve(rhs - a * x);
    if (lu_.info() != Eigen::Success || !x.allFinite())
      throw SolverError("solve_barycentric: the solution is not finite (" + std::to_string(num_free_) +
                        " free vertices): the system is singular or badly conditioned");
    // A nearly singular pivot can give a finite but meaningless answer: check the residual.
    check_residual(a, rhs, x, "sparse LU");
    for (int i = 0; i < n; ++i)
      if (free_index_[i] >= 0) uv.row(i) = x.row(free_index_[i]);
    return uv;
  }

 private:
  // BiCGSTAB to near machine precision (the map of a fine chart has triangles many orders of
  // magnitude smaller than the domain); false if it did not get there, and the LU solves.
  static bool solve_iteratively(const Eigen::SparseMatrix<double>& a, const Eigen::Matrix<double, Eigen::Dynamic, 2>& rhs,
                                Eigen::Matrix<double, Eigen::Dynamic, 2>& x) {
    const std::optional<detail::Block> solution = detail::solve_multigrid(a, rhs, detail::Krylov::BiCGSTAB, 1e-13, 300);
    if (solution) x = *solution;
    return solution.has_value();
  }

  void check_residual(const Eigen::SparseMatrix<double>& a, const Eigen::Matrix<double, Eigen::Dynamic, 2>& rhs,
                      const Eigen::Matrix<double, Eigen::Dynamic, 2>& x, const char* method) const {
    const double scale = std::max(1.0, rhs.cwiseAbs().maxCoeff());
    const double residual = (a * x - rhs).cwiseAbs().maxCoeff();
    if (!(residual <= 1e-6 * scale))
      throw SolverError("solve_barycentric: residual " + std::to_string(residual) + " after the " + method +
                        " solve on " + std::to_string(num_free_) + " free vertices: the system is numerically singular");
  }

  void check_weights(const WeightMatrix& weights) const {
    const int n = static_cast<int>(weights.rows.size());
    for (int i = 0; i < n; ++i) {
      for (const auto& [j, w] : weights.rows[i]) {
        if (j < 0 || j >= n) {
          std::ostringstream msg;
          msg << "solve_barycentric: row " << i << " references vertex " << j << " of " << n;
          throw InvalidInputError(msg.str());
        }
        if (!(w >= 0) || !std::isfinite(w)) {
          std::ostringstream msg;
          msg << "solve_barycentric: weight (" << i << ", " << j << ") = " << w << " is not a finite non-negative number";
          throw InvalidInputError(msg.str());
        }
      }
    }
  }

  // (D - W) restricted to free vertices is non-singular exactly when every free vertex has a
  // path of positive weights to a fixed vertex. Checked combinatorially, since a numerically
  // singular LU can pass with a tiny pivot.
  void check_reachability(const WeightMatrix& weights) const {
    const int n = static_cast<int>(weights.rows.size());
    std::vector<std::vector<int>> reverse(n);
    for (int i = 0; i < n; ++i)
      if (fixed_[i] < 0)
        for (const auto& [j, w] : weights.rows[i])
          if (w > 0 && j != i) reverse[j].push_back(i);
    std::vector<char> reached(n, 0);
    std::vector<int> stack;
    for (int i = 0; i < n; ++i)
      if (fixed_[i] >= 0) {
        reached[i] = 1;
        stack.push_back(i);
      }
    while (!stack.empty()) {
      const int j = stack.back();
      stack.pop_back();
      for (int i : reverse[j])
        if (!reached[i]) {
          reached[i] = 1;
          stack.push_back(i);
        }
    }
    int unreached = 0, first = -1;
    for (int i = 0; i < n; ++i)
      if (!reached[i]) {
        if (first < 0) first = i;
        ++unreached;
      }
    if (unreached > 0) {
      std::ostringstream msg;
      msg << "solve_barycentric: singular system: " << unreached << " free vertices (first: " << first
          << ") are not connected to any fixed vertex (a component without a pinned vertex, or an isolated "
             "vertex with no weights; pin such vertices)";
      throw SolverError(msg.str());
    }
  }

  const std::vector<int>& fixed_;
  const UVs& fixed_uv_;
  std::vector<int> free_index_;
  int num_free_ = 0;
  Eigen::SparseLU<Eigen::SparseMatrix<double>, Eigen::COLAMDOrdering<int>> lu_;
  bool analyzed_ = false;
};

}  // namespace

WeightMatrix barycentric_weights(const TriMesh& mesh, const Topology& topology, WeightKind kind) {
  const int nv = mesh.num_vertices();
  if (topology.num_vertices != nv || topology.num_faces != mesh.num_faces() ||
      static_cast<int>(topology.vertex_halfedge.size()) != nv)
    throw InvalidInputError("barycentric_weights: the topology was not built from this mesh");
  if (!mesh.positions.allFinite()) throw InvalidInputError("barycentric_weights: positions contain NaN or infinity");

  // Outgoing half-edges per vertex, to detect a star of several fans (non-manifold vertex),
  // which the rotation from vertex_halfedge would only partly sweep.
  std::vector<int> outgoing(nv, 0);
  for (int v : topology.tail) ++outgoing[v];

  WeightMatrix out;
  out.rows.resize(nv);
  std::vector<Eigen::Vector3d> d;
  for (int i = 0; i < nv; ++i) {
    const Ring ring = vertex_ring(topology, i);
    if (ring.neighbours.empty()) continue;  // unreferenced vertex: empty row
    const int swept = static_cast<int>(ring.neighbours.size()) - (ring.closed ? 0 : 1);
    if (swept != outgoing[i]) {
      std::ostringstream msg;
      msg << "barycentric_weights: vertex " << i << " is not manifold (its star is made of several fans)";
      throw InvalidInputError(msg.str());
    }
    const Eigen::Vector3d xi = mesh.positions.row(i);
    d.clear();
    double max_len = 0;
    for (int j : ring.neighbours) {
      d.push_back(Eigen::Vector3d(mesh.positions.row(j)) - xi);
      max_len = std::max(max_len, d.back().norm());
    }
    bool degenerate = !(max_len > 0);
    for (const auto& e : d) degenerate = degenerate || !(e.norm() > kDegenerateLength * max_len);

    Row& row = out.rows[i];
    if (kind == WeightKind::Uniform) {
      row = uniform_row(ring.neighbours);
    } else if (!ring.closed || degenerate) {
      row = least_squares_row(d, ring.neighbours);
    } else if (kind == WeightKind::MeanValue) {
      row = mean_value_row(d, ring.neighbours);
    } else if (!shape_preserving_row(d, ring.neighbours, row)) {
      // The flattened ring has a reflex sector (a very sharp or very unequal star): mean-value
      // weights are positive for any star and keep linear precision on planar rings.
      row = mean_value_row(d, ring.neighbours);
    }
  }
  return out;
}

UVs solve_barycentric(const WeightMatrix& weights, const std::vector<int>& fixed, const UVs& fixed_uv) {
  BarycentricSystem system(weights, fixed, fixed_uv);
  return system.solve(weights);
}

StretchReductionResult reduce_stretch(const TriMesh& mesh, const WeightMatrix& weights, const std::vector<int>& fixed,
                                      const UVs& fixed_uv, const StretchReductionOptions& options) {
  if (static_cast<int>(weights.rows.size()) != mesh.num_vertices()) {
    std::ostringstream msg;
    msg << "reduce_stretch: the weight matrix has " << weights.rows.size() << " rows, the mesh "
        << mesh.num_vertices() << " vertices";
    throw InvalidInputError(msg.str());
  }
  if (options.iterations < 0) throw InvalidInputError("reduce_stretch: iterations must be >= 0");
  if (!std::isfinite(options.power) || options.power < 0)
    throw InvalidInputError("reduce_stretch: power must be a finite number >= 0");

  BarycentricSystem system(weights, fixed, fixed_uv);
  StretchReductionResult result;
  result.uv = system.solve(weights);
  DistortionReport best = measure_distortion(mesh, result.uv, false);
  result.l2_per_iteration.push_back(best.l2);
  if (!std::isfinite(best.l2) || !(best.l2 > 0)) return result;  // degenerate start: nothing to improve

  WeightMatrix current = weights;
  const int nv = mesh.num_vertices();
  // A round that does not improve is retried from the best map with half the power (a damped
  // step); the reduction stops after three halvings in a row fail or the rounds run out.
  double power = options.power;
  int halvings = 0;
  for (int it = 0; it < options.iterations && power > 0; ++it) {
    const Eigen::VectorXd sigma = vertex_stretch(mesh, result.uv);
    if (sigma.size() != nv) throw SolverError("reduce_stretch: vertex_stretch returned the wrong number of values");
    // sigma_j / l2, clamped so that a degenerate or unreferenced vertex (sigma 0 or inf) keeps
    // every weight positive and finite.
    std::vector<double> scale(nv);
    for (int j = 0; j < nv; ++j) {
      double s = sigma[j] / best.l2;
      if (std::isnan(s) || !(s > 0)) s = 1.0;
      s = std::clamp(s, 1e-6, 1e6);
      scale[j] = std::pow(s, -power);
    }
    WeightMatrix next = current;
    for (auto& row : next.rows) {
      if (row.empty()) continue;
      for (auto& e : row) e.second *= scale[e.first];
      normalize(row);
    }
    const UVs uv = system.solve(next);
    const DistortionReport report = measure_distortion(mesh, uv, false);
    const bool valid = report.flipped + report.degenerate <= best.flipped + best.degenerate;
    if (!valid || !std::isfinite(report.l2) || !(report.l2 < best.l2)) {
      if (++halvings > 3) break;
      power *= 0.5;
      continue;
    }
    halvings = 0;
    best = report;
    result.uv = uv;
    result.l2_per_iteration.push_back(report.l2);
    current = std::move(next);
  }
  return result;
}

}  // namespace paragraph::param
