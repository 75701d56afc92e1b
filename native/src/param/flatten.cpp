#include "flatten.h"

#include <array>
#include <cmath>
#include <memory>
#include <numeric>
#include <sstream>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include "chart_detail.h"
#include "multigrid.h"
#include "paragraph/errors.h"
#include "paragraph/param/metrics.h"

namespace paragraph::param::detail {
namespace {

using Factorization = Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>;

// Solves the Dirichlet Laplacian a x = b (symmetric positive definite), a column of x per column
// of b: factorized when small, multigrid-preconditioned conjugate gradients when large. False if
// neither got there. kept, if given, receives the factorization when there was one.
bool solve_dirichlet(const Eigen::SparseMatrix<double>& a, const Eigen::MatrixXd& b, Eigen::MatrixXd& x,
                     double tolerance, std::unique_ptr<Factorization>* kept = nullptr) {
  if (a.rows() >= kMultigridUnknowns) {
    if (std::optional<Block> solution = solve_multigrid(a, b, Krylov::ConjugateGradients, tolerance, 200)) {
      x = std::move(*solution);
      return true;
    }
  }
  auto ldlt = std::make_unique<Factorization>(a);
  if (ldlt->info() != Eigen::Success) return false;
  x = ldlt->solve(b);
  if (!(ldlt->info() == Eigen::Success && x.allFinite())) return false;
  if (kept) *kept = std::move(ldlt);
  return true;
}

// An edge of the cotangent Laplacian between an unknown and a vertex that is not one.
struct Coupling {
  int unknown = -1, other = -1;
  double weight = 0;
};

// The cotangent Laplacian (positive semi-definite) over the n unknowns (unknown[v] >= 0), and
// in face order the weight of every edge between an unknown and another vertex. A triangle
// without area has no conformal structure: its cotangents are 0 and it adds nothing.
Eigen::SparseMatrix<double> cotangent_laplacian(const TriMesh& mesh, const std::vector<std::array<double, 3>>& cotangent,
                                                const std::vector<int>& unknown, int n, std::vector<Coupling>& couplings) {
  std::vector<Eigen::Triplet<double>> entries;
  couplings.clear();
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int c = 0; c < 3; ++c) {
      if (cotangent[f][c] == 0) continue;
      const int i = mesh.triangles(f, (c + 1) % 3), j = mesh.triangles(f, (c + 2) % 3);
      const double w = 0.5 * cotangent[f][c];
      const int ui = unknown[i], uj = unknown[j];
      if (ui >= 0 && uj >= 0) {
        entries.emplace_back(ui, uj, -w);
        entries.emplace_back(uj, ui, -w);
      }
      if (ui >= 0) entries.emplace_back(ui, ui, w);
      if (uj >= 0) entries.emplace_back(uj, uj, w);
      if (ui < 0 && uj >= 0) couplings.push_back({uj, i, w});
      if (uj < 0 && ui >= 0) couplings.push_back({ui, j, w});
    }
  Eigen::SparseMatrix<double> a(n, n);
  a.setFromTriplets(entries.begin(), entries.end());
  return a;
}

// The right-hand side of the interior's Dirichlet problem, one row per unknown (and `extra` zero
// columns after the two of uv): each coupling pulls its unknown towards its fixed vertex's corner.
Eigen::MatrixXd coupled_rhs(const std::vector<Coupling>& couplings, const std::vector<int>& fixed,
                            const Eigen::Matrix<double, Eigen::Dynamic, 2>& corners, int unknowns, int extra = 0) {
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(unknowns, 2 + extra);
  for (const Coupling& c : couplings) rhs.row(c.unknown).head<2>() += c.weight * corners.row(fixed[c.other]);
  return rhs;
}

// A Laplacian factorized already: rows are vertices (unknown[v], or -1), couplings its edges to
// the vertices without a row.
struct FactorizedLaplacian {
  const Factorization* factorization = nullptr;
  const std::vector<int>* unknown = nullptr;
  const std::vector<Coupling>* couplings = nullptr;
};

// The harmonic interior through the Poisson solve's factorized Laplacian, whose unknowns are the
// interior's and the slit tips, which the interior map holds on the polygon instead. Each held
// tip gets an unknown load on its row, found from the k x k block of the inverse at the tips (a
// capacitance matrix: k + 2 solves with the factorization instead of a new one). Empty if the
// factorization does not cover the interior, or holds too many tips to pay off.
std::optional<UVs> harmonic_interior(const FactorizedLaplacian& system, const std::vector<int>& fixed,
                                     const Eigen::Matrix<double, Eigen::Dynamic, 2>& corners) {
  constexpr int kMostHeld = 16;
  const std::vector<int>& row = *system.unknown;
  const int nv = static_cast<int>(row.size()), n = static_cast<int>(system.factorization->rows());
  std::vector<int> held;
  for (int v = 0; v < nv; ++v) {
    if (fixed[v] < 0 && row[v] < 0) return std::nullopt;
    if (fixed[v] >= 0 && row[v] >= 0) held.push_back(v);
  }
  const int k = static_cast<int>(held.size());
  if (k > kMostHeld) return std::nullopt;
  Eigen::MatrixXd rhs = coupled_rhs(*system.couplings, fixed, corners, n, k);
  for (int i = 0; i < k; ++i) rhs(row[held[i]], 2 + i) = 1;
  const Eigen::MatrixXd z = system.factorization->solve(rhs);
  if (system.factorization->info() != Eigen::Success || !z.allFinite()) return std::nullopt;
  Eigen::MatrixXd x = z.leftCols<2>();
  if (k > 0) {
    Eigen::MatrixXd inverse_at_tips(k, k), gap(k, 2);
    for (int i = 0; i < k; ++i) {
      for (int j = 0; j < k; ++j) inverse_at_tips(i, j) = z(row[held[i]], 2 + j);
      gap.row(i) = corners.row(fixed[held[i]]) - z.row(row[held[i]]).head<2>();
    }
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(inverse_at_tips);
    if (lu.rank() < k) return std::nullopt;
    x += z.middleCols(2, k) * lu.solve(gap);
  }
  UVs uv(nv, 2);
  for (int v = 0; v < nv; ++v) {
    if (fixed[v] >= 0) uv.row(v) = corners.row(fixed[v]);
    else uv.row(v) = x.row(row[v]);
  }
  return uv;
}

// The harmonic extension of the boundary polygon with the cotangent weights: the conformal map
// itself (boundary-first flattening's own interior). Empty if a solve fails; it may fold where
// obtuse triangles give negative weights (the caller checks).
std::optional<UVs> harmonic_interior(const TriMesh& mesh, const std::vector<std::array<double, 3>>& cotangent,
                                     const std::vector<int>& fixed, const Eigen::Matrix<double, Eigen::Dynamic, 2>& corners) {
  const int nv = mesh.num_vertices();
  std::vector<int> unknown(nv, -1);
  int ni = 0;
  for (int v = 0; v < nv; ++v)
    if (fixed[v] < 0) unknown[v] = ni++;
  UVs uv(nv, 2);
  for (int v = 0; v < nv; ++v)
    if (fixed[v] >= 0) uv.row(v) = corners.row(fixed[v]);
  if (ni == 0) return uv;
  std::vector<Coupling> couplings;
  const Eigen::SparseMatrix<double> a = cotangent_laplacian(mesh, cotangent, unknown, ni, couplings);
  const Eigen::MatrixXd rhs = coupled_rhs(couplings, fixed, corners, ni);
  Eigen::MatrixXd x;
  if (!solve_dirichlet(a, rhs, x, 1e-10)) return std::nullopt;
  for (int v = 0; v < nv; ++v)
    if (unknown[v] >= 0) uv.row(v) = x.row(unknown[v]);
  return uv;
}

}  // namespace

FlattenResult flatten_boundary_first(const TriMesh& mesh, const Topology& topology, const std::vector<int>& loop,
                                     const FlattenOptions& options) {
  FlattenResult result;
  const int nv = mesh.num_vertices(), nf = mesh.num_faces();
  const int m = static_cast<int>(loop.size());
  if (m < 3 || nf == 0) {
    result.refused = "a boundary of fewer than three vertices";
    return result;
  }
  // Corner angles and cotangents. A triangle with no area has no conformal structure: its
  // angles still count towards the curvature, its stiffness does not.
  std::vector<double> angle_sum(nv, 0.0);
  std::vector<std::array<double, 3>> cotangent(nf, {0.0, 0.0, 0.0});
  for (int f = 0; f < nf; ++f) {
    const int v[3] = {mesh.triangles(f, 0), mesh.triangles(f, 1), mesh.triangles(f, 2)};
    double scale = 0;
    for (int c = 0; c < 3; ++c) scale = std::max(scale, (point(mesh, v[(c + 1) % 3]) - point(mesh, v[c])).squaredNorm());
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3d e1 = point(mesh, v[(c + 1) % 3]) - point(mesh, v[c]);
      const Eigen::Vector3d e2 = point(mesh, v[(c + 2) % 3]) - point(mesh, v[c]);
      const double cross = e1.cross(e2).norm(), dot = e1.dot(e2);
      angle_sum[v[c]] += std::atan2(cross, dot);
      if (cross > 1e-12 * scale) cotangent[f][c] = dot / cross;
    }
  }
  // Unknowns of u: the interior vertices, and the tips of slits. Kept at its own angle (about
  // 2 pi), a tip would leave the slit's two sides on top of each other; it opens flat instead,
  // the sides continuing each other, its scale free (a Neumann condition). The rest of the
  // boundary keeps u = 0.
  constexpr double kTipAngle = M_PI;
  std::vector<int> unknown(nv, 0);
  std::vector<char> tip(nv, 0);
  for (int v : loop) {
    if (v < 0 || v >= nv) throw InvalidInputError("flatten_boundary_first: boundary vertex " + std::to_string(v) + " out of range");
    unknown[v] = -1;
  }
  for (int v : options.tips)
    if (v >= 0 && v < nv && unknown[v] < 0 && angle_sum[v] > kTipAngle) {
      tip[v] = 1;
      unknown[v] = 0;
    }
  int ni = 0;
  for (int v = 0; v < nv; ++v)
    if (unknown[v] >= 0) unknown[v] = ni++;
  // The cotangent Laplacian A on the unknowns, and its couplings to the rest of the boundary.
  std::vector<Coupling> couplings;
  const Eigen::SparseMatrix<double> a = cotangent_laplacian(mesh, cotangent, unknown, ni, couplings);

  // Flat interior: -(A u)_i = Omega_i, the angle defect. At a tip the boundary turns by
  // pi - kTipAngle instead of its own pi - angle: (A u)_t is the difference.
  Eigen::VectorXd u = Eigen::VectorXd::Zero(ni);
  std::unique_ptr<Factorization> factorization;
  if (ni > 0) {
    Eigen::VectorXd rhs(ni);
    for (int v = 0; v < nv; ++v)
      if (unknown[v] >= 0) rhs[unknown[v]] = tip[v] ? angle_sum[v] - kTipAngle : angle_sum[v] - 2 * M_PI;
    // The scale factor only shapes the boundary polygon: a few digits are plenty.
    Eigen::MatrixXd solution;
    if (!solve_dirichlet(a, rhs, solution, 1e-8, &factorization)) {
      result.refused = "the Poisson solve for the conformal scale failed";
      return result;
    }
    u = solution.col(0);
  }
  // Boundary turning angles: the geodesic curvature plus the flux of u through the boundary
  // (the boundary rows of A against u).
  std::vector<double> flux(nv, 0.0);
  for (const Coupling& c : couplings) flux[c.other] += -c.weight * u[c.unknown];
  std::vector<double> turning(m);
  double total = 0;
  for (int i = 0; i < m; ++i) {
    const int v = loop[i];
    turning[i] = tip[v] ? M_PI - kTipAngle : M_PI - angle_sum[v] + flux[v];
    total += turning[i];
  }
  // Gauss-Bonnet: the turning of a flat disk's boundary is 2 pi. Anything else is not one disk
  // (another hole, a handle) or a solve that went wrong.
  if (!(std::abs(total - 2 * M_PI) < 1e-4 * 2 * M_PI)) {
    result.refused = "the boundary turns by " + std::to_string(total) + " rather than 2 pi";
    return result;
  }
  // Edge i runs from loop[i] to loop[i + 1], its direction turned by the angles so far. Kept at
  // its 3D length (u = 0 on the boundary), then closed by the least weighted change of lengths.
  std::vector<double> length(m);
  double perimeter = 0;
  for (int i = 0; i < m; ++i) {
    const int a = loop[i], b = loop[(i + 1) % m];
    const double scale = (tip[a] ? u[unknown[a]] : 0.0) + (tip[b] ? u[unknown[b]] : 0.0);
    length[i] = std::exp(0.5 * scale) * (point(mesh, b) - point(mesh, a)).norm();
    perimeter += length[i];
  }
  // The polygon whose turning angles are `blend` times the conformal ones plus the rest of those
  // of a circle by chord length (at vertex i, pi times its two edges' share of the perimeter),
  // closed into corners. No interior map inside a polygon that crosses itself is injective: that
  // is found before either interior is solved (on the subdivided fertility, 144k faces as one
  // chart, the two solves at full size cost about 1 s for a start that was refused anyway).
  enum class Closing { Simple, Collapsed, Crossed };
  Eigen::Matrix<double, Eigen::Dynamic, 2> corners(m, 2);
  int collapsed_edge = -1;
  auto close_polygon = [&](double blend) {
    std::vector<Eigen::Vector2d> direction(m);
    double heading = 0;
    Eigen::Matrix2d normal = Eigen::Matrix2d::Zero();
    Eigen::Vector2d gap = Eigen::Vector2d::Zero();
    for (int i = 0; i < m; ++i) {
      if (i > 0) {
        const double circle = M_PI * (length[i - 1] + length[i]) / perimeter;
        heading += blend == 1 ? turning[i] : blend * turning[i] + (1 - blend) * circle;
      }
      direction[i] = Eigen::Vector2d(std::cos(heading), std::sin(heading));
      normal += length[i] * direction[i] * direction[i].transpose();
      gap += length[i] * direction[i];
    }
    const Eigen::Vector2d lambda = -normal.fullPivLu().solve(gap);
    Eigen::Vector2d at = Eigen::Vector2d::Zero();
    for (int i = 0; i < m; ++i) {
      corners.row(i) = at.transpose();
      const double factor = 1 + direction[i].dot(lambda);
      if (!(factor > 0.1)) {
        collapsed_edge = i;
        return Closing::Collapsed;
      }
      at += factor * length[i] * direction[i];
    }
    std::vector<int> polygon(m);
    std::iota(polygon.begin(), polygon.end(), 0);
    return check_injective(Triangles(0, 3), corners, polygon).boundary_simple ? Closing::Simple : Closing::Crossed;
  };
  // Where the conformal polygon crosses itself (a long tree of cuts, as on fertility as one
  // chart; a slit kept closed) its curvature is blended with the circle's, less and less of it,
  // until the polygon is simple: a start that keeps the boundary's lengths and part of its shape
  // is still far nearer the relaxed map than the circle (fertility subdivided three times as one
  // chart, 576k faces: L2 1.087 -> 1.038, 2.9 -> 2.2 s).
  Closing closing = close_polygon(1);
  result.polygon_crossed = closing == Closing::Crossed;
  if (result.polygon_crossed)
    for (const double blend : {0.75, 0.5, 0.25}) {
      result.blend = blend;
      if ((closing = close_polygon(blend)) == Closing::Simple) break;
    }
  if (closing != Closing::Simple) {
    result.refused = result.polygon_crossed ? std::string("the boundary polygon is not simple")
                                            : "closing the boundary polygon would collapse edge " + std::to_string(collapsed_edge);
    return result;
  }

  // The interior: the conformal map's own (harmonic with the cotangent weights), or where that
  // folds a barycentric map inside the polygon, whose positive weights fold less readily (at
  // obtuse angles the cotangent weights are negative); either mirrored if the loop ran clockwise.
  std::vector<int> fixed(nv, -1);
  for (int i = 0; i < m; ++i) fixed[loop[i]] = i;
  auto oriented = [&](UVs& uv) {
    double signed_area = 0;
    for (int f = 0; f < nf; ++f) {
      const Eigen::Vector2d a = uv.row(mesh.triangles(f, 0)), b = uv.row(mesh.triangles(f, 1)),
                            c = uv.row(mesh.triangles(f, 2));
      signed_area += (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    }
    if (signed_area < 0) uv.col(1) = -uv.col(1);
    return check_injective(mesh.triangles, uv, loop);
  };
  if (options.harmonic) {
    // The Poisson solve's factorization serves again where it was one (on the 590k-face torus's
    // coarse chart a factorization of 15k unknowns less).
    std::optional<UVs> harmonic;
    if (factorization)
      harmonic = harmonic_interior(FactorizedLaplacian{factorization.get(), &unknown, &couplings}, fixed, corners);
    if (!harmonic) harmonic = harmonic_interior(mesh, cotangent, fixed, corners);
    if (harmonic && oriented(*harmonic).injective()) {
      result.uv = std::move(*harmonic);
      return result;
    }
    result.harmonic_folded = true;
  }
  UVs uv;
  try {
    uv = solve_barycentric(barycentric_weights(mesh, topology, options.weights), fixed, corners);
  } catch (const SolverError& e) {
    result.refused = std::string("the interior map failed: ") + e.what();
    return result;
  }
  const InjectivityReport check = oriented(uv);
  if (!check.injective()) {
    std::ostringstream why;
    if (result.polygon_crossed)
      why << "the boundary polygon is not simple, and inside the one with " << result.blend << " of its curvature ";
    why << "the interior map folds (" << check.flipped << " flipped, " << check.degenerate << " degenerate"
        << (check.boundary_simple ? "" : ", the boundary crossing itself") << ")";
    result.refused = why.str();
    return result;
  }
  result.uv = std::move(uv);
  return result;
}

}  // namespace paragraph::param::detail
