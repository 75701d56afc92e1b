#include "multigrid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "paragraph/errors.h"
#include "paragraph/parallel.h"

namespace paragraph::param::detail {
namespace {

// Below this many unknowns the coarsest level is solved densely.
constexpr int kCoarsest = 256;
// A coupling is strong when |a_ij| >= theta sqrt(a_ii a_jj): the usual choice for 2D problems.
constexpr double kStrength = 0.08;
// Coarsening that keeps more than this fraction of the unknowns has stalled.
constexpr double kStall = 0.7;

// Aggregates of the strong-coupling graph (the three passes of Vanek et al.); returns the
// aggregate of every row and sets count.
std::vector<int> aggregate(const RowMatrix& a, const Eigen::VectorXd& diag, int& count) {
  const int n = static_cast<int>(a.rows());
  const int* outer = a.outerIndexPtr();
  const int* inner = a.innerIndexPtr();
  const double* value = a.valuePtr();
  auto strong = [&](int i, int k) {
    const int j = inner[k];
    return j != i && std::abs(value[k]) >= kStrength * std::sqrt(diag[i] * diag[j]);
  };
  std::vector<int> agg(n, -1);
  count = 0;
  // 1. A row whose strong neighbours are all free roots a new aggregate with them.
  for (int i = 0; i < n; ++i) {
    if (agg[i] >= 0) continue;
    bool free = true, any = false;
    for (int k = outer[i]; k < outer[i + 1] && free; ++k)
      if (strong(i, k)) {
        any = true;
        free = agg[inner[k]] < 0;
      }
    if (!any || !free) continue;
    agg[i] = count;
    for (int k = outer[i]; k < outer[i + 1]; ++k)
      if (strong(i, k)) agg[inner[k]] = count;
    ++count;
  }
  // 2. A free row joins the aggregate of its strongest aggregated neighbour (from pass 1 only,
  // so that aggregates do not grow in chains).
  const std::vector<int> first = agg;
  for (int i = 0; i < n; ++i) {
    if (agg[i] >= 0) continue;
    double best = 0;
    for (int k = outer[i]; k < outer[i + 1]; ++k)
      if (strong(i, k) && first[inner[k]] >= 0 && std::abs(value[k]) > best) {
        best = std::abs(value[k]);
        agg[i] = first[inner[k]];
      }
  }
  // 3. What is left (rows without strong couplings, or surrounded by later rows) roots its own
  // aggregate with its free strong neighbours.
  for (int i = 0; i < n; ++i) {
    if (agg[i] >= 0) continue;
    agg[i] = count;
    for (int k = outer[i]; k < outer[i + 1]; ++k)
      if (strong(i, k) && agg[inner[k]] < 0) agg[inner[k]] = count;
    ++count;
  }
  return agg;
}

Eigen::VectorXd diagonal_of(const RowMatrix& a, int level) {
  const int n = static_cast<int>(a.rows());
  Eigen::VectorXd diag = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < n; ++i)
    for (RowMatrix::InnerIterator it(a, i); it; ++it)
      if (it.col() == i) diag[i] += it.value();
  for (int i = 0; i < n; ++i)
    if (!(diag[i] > 0) || !std::isfinite(diag[i]))
      throw SolverError("multigrid: diagonal entry " + std::to_string(i) + " of level " + std::to_string(level) +
                        " is " + std::to_string(diag[i]) + ", not positive");
  return diag;
}

// One Gauss-Seidel sweep over the rows, forward or backward.
void gauss_seidel(const RowMatrix& a, const Eigen::VectorXd& diag, const Eigen::VectorXd& inv_diag, const Block& b,
                  Block& x, bool forward) {
  const int n = static_cast<int>(a.rows());
  const int* outer = a.outerIndexPtr();
  const int* inner = a.innerIndexPtr();
  const double* value = a.valuePtr();
  const Eigen::Index columns = b.cols();
  if (columns == 2) {  // u and v together: one pass over each row
    double* x0 = x.col(0).data();
    double* x1 = x.col(1).data();
    for (int s = 0; s < n; ++s) {
      const int i = forward ? s : n - 1 - s;
      double sum0 = b(i, 0), sum1 = b(i, 1);
      for (int k = outer[i]; k < outer[i + 1]; ++k) {
        sum0 -= value[k] * x0[inner[k]];
        sum1 -= value[k] * x1[inner[k]];
      }
      // The loop subtracted a_ii x_i too; add it back rather than branch on every entry.
      x0[i] = (sum0 + diag[i] * x0[i]) * inv_diag[i];
      x1[i] = (sum1 + diag[i] * x1[i]) * inv_diag[i];
    }
    return;
  }
  for (int s = 0; s < n; ++s) {
    const int i = forward ? s : n - 1 - s;
    for (Eigen::Index c = 0; c < columns; ++c) {
      const double* xc = x.col(c).data();
      double sum = b(i, c);
      for (int k = outer[i]; k < outer[i + 1]; ++k)
        if (inner[k] != i) sum -= value[k] * xc[inner[k]];
      x(i, c) = sum * inv_diag[i];
    }
  }
}

Eigen::RowVectorXd column_dots(const Block& u, const Block& v) { return u.cwiseProduct(v).colwise().sum(); }

}  // namespace

Multigrid::Multigrid(RowMatrix a) {
  if (a.rows() != a.cols() || a.rows() == 0)
    throw SolverError("multigrid: expected a non-empty square matrix, got " + std::to_string(a.rows()) + " x " +
                      std::to_string(a.cols()));
  a.makeCompressed();
  levels_.reserve(32);  // Eigen's sparse matrices are copied, not moved, when a vector grows
  levels_.push_back(Level{std::move(a), {}, {}, {}, {}});
  while (levels_.size() < levels_.capacity()) {
    Level& fine = levels_.back();
    const int level = static_cast<int>(levels_.size()) - 1;
    fine.diag = diagonal_of(fine.a, level);
    fine.inv_diag = fine.diag.cwiseInverse();
    const Eigen::VectorXd& diag = fine.diag;
    const int n = static_cast<int>(fine.a.rows());
    if (n <= kCoarsest) break;
    int count = 0;
    const std::vector<int> agg = aggregate(fine.a, diag, count);
    if (count > kStall * n) break;
    // Tentative prolongator: the constant on each aggregate (the near kernel of a Laplacian),
    // smoothed by a damped Jacobi step with omega = 4 / (3 rho), rho bounded by Gershgorin.
    RowMatrix tentative(n, count);
    tentative.reserve(Eigen::VectorXi::Ones(n));
    for (int i = 0; i < n; ++i) tentative.insert(i, agg[i]) = 1.0;
    tentative.makeCompressed();
    double rho = 0;
    for (int i = 0; i < n; ++i) {
      double row = 0;
      for (RowMatrix::InnerIterator it(fine.a, i); it; ++it) row += std::abs(it.value());
      rho = std::max(rho, row * fine.inv_diag[i]);
    }
    const double omega = 4.0 / (3.0 * rho);
    const RowMatrix smoothed = fine.inv_diag.asDiagonal() * (fine.a * tentative);
    RowMatrix p = tentative - omega * smoothed;
    p.prune(0.0);
    RowMatrix r = p.transpose();
    RowMatrix coarse = r * (fine.a * p);
    coarse.prune(0.0);
    fine.p = std::move(p);
    fine.r = std::move(r);
    levels_.push_back(Level{std::move(coarse), {}, {}, {}, {}});
  }
  const RowMatrix& last = levels_.back().a;
  if (last.rows() > 4 * kCoarsest)
    throw SolverError("multigrid: coarsening stalled at " + std::to_string(last.rows()) + " unknowns");
  coarsest_.compute(Eigen::MatrixXd(last.toDense()));
}

void Multigrid::cycle(size_t level, const Block& b, Block& x) const {
  if (level + 1 == levels_.size()) {
    x = coarsest_.solve(b);
    return;
  }
  const Level& l = levels_[level];
  x.setZero(b.rows(), b.cols());
  gauss_seidel(l.a, l.diag, l.inv_diag, b, x, true);
  const Block residual = b - l.a * x;
  const Block coarse_b = l.r * residual;
  Block coarse_x;
  cycle(level + 1, coarse_b, coarse_x);
  x += l.p * coarse_x;
  gauss_seidel(l.a, l.diag, l.inv_diag, b, x, false);
}

Block Multigrid::apply(const Block& r) const {
  Block x;
  cycle(0, r, x);
  return x;
}

KrylovResult solve_cg(const RowMatrix& a, const Multigrid& m, const Block& b, Block& x, double tolerance,
                      int max_iterations) {
  if (a.rows() != m.matrix().rows() || a.cols() != a.rows() || b.rows() != a.rows())
    throw SolverError("solve_cg: sizes do not match");
  const Eigen::RowVectorXd b_norm = b.colwise().norm();
  KrylovResult result;
  if (x.rows() != b.rows() || x.cols() != b.cols()) x.setZero(b.rows(), b.cols());
  Block r = b - a * x;
  auto worst = [&]() {
    double w = 0;
    for (Eigen::Index c = 0; c < b.cols(); ++c) {
      const double rc = b_norm[c] > 0 ? r.col(c).norm() / b_norm[c] : r.col(c).norm();
      if (!std::isfinite(rc)) return std::numeric_limits<double>::infinity();  // max() would drop a NaN
      w = std::max(w, rc);
    }
    return w;
  };
  result.relative_residual = worst();
  if (result.relative_residual <= tolerance) {
    result.converged = true;
    return result;
  }
  Block z = m.apply(r);
  Block p = z;
  Eigen::RowVectorXd rz = column_dots(r, z);
  for (int it = 0; it < max_iterations; ++it) {
    const Block q = a * p;
    const Eigen::RowVectorXd pq = column_dots(p, q);
    Eigen::RowVectorXd alpha(b.cols());
    for (Eigen::Index c = 0; c < b.cols(); ++c) alpha[c] = pq[c] > 0 && rz[c] > 0 ? rz[c] / pq[c] : 0.0;
    x += p * alpha.asDiagonal();
    r -= q * alpha.asDiagonal();
    result.iterations = it + 1;
    result.relative_residual = worst();
    if (result.relative_residual <= tolerance) {
      result.converged = true;
      return result;
    }
    z = m.apply(r);
    const Eigen::RowVectorXd rz_next = column_dots(r, z);
    Eigen::RowVectorXd beta(b.cols());
    for (Eigen::Index c = 0; c < b.cols(); ++c) beta[c] = rz[c] > 0 ? rz_next[c] / rz[c] : 0.0;
    p = z + p * beta.asDiagonal();
    rz = rz_next;
  }
  return result;
}

KrylovResult solve_bicgstab(const RowMatrix& a, const Multigrid& m, const Block& b, Block& x, double tolerance,
                            int max_iterations) {
  if (a.rows() != m.matrix().rows() || a.cols() != a.rows() || b.rows() != a.rows())
    throw SolverError("solve_bicgstab: sizes do not match");
  if (x.rows() != b.rows() || x.cols() != b.cols()) x.setZero(b.rows(), b.cols());
  // Columns are independent: on a large system the second runs on the other core.
  std::vector<KrylovResult> column_result(b.cols());
  auto solve_column = [&](Eigen::Index c) {
    KrylovResult& result = column_result[c];
    const Eigen::VectorXd bc = b.col(c);
    const double b_norm = bc.norm();
    const double target = tolerance * (b_norm > 0 ? b_norm : 1.0);
    Eigen::VectorXd xc = x.col(c);
    Eigen::VectorXd r = bc - a * xc;
    Eigen::VectorXd r_hat = r, p = Eigen::VectorXd::Zero(r.size()), v = p;
    double rho = 1, alpha = 1, omega = 1;
    int it = 0;
    bool done = r.norm() <= target;
    for (; it < max_iterations && !done; ++it) {
      double rho_next = r_hat.dot(r);
      if (std::abs(rho_next) < 1e-30 * r_hat.squaredNorm()) {  // breakdown: restart from here
        r_hat = r;
        p.setZero();
        v.setZero();
        rho = alpha = omega = 1;
        rho_next = r.squaredNorm();
      }
      const double beta = (rho_next / rho) * (alpha / omega);
      p = r + beta * (p - omega * v);
      const Eigen::VectorXd y = m.apply(p);
      v = a * y;
      const double denominator = r_hat.dot(v);
      if (denominator == 0) break;
      alpha = rho_next / denominator;
      xc += alpha * y;
      const Eigen::VectorXd s = r - alpha * v;
      if (s.norm() <= target) {
        r = s;
        done = true;
        ++it;
        break;
      }
      const Eigen::VectorXd z = m.apply(s);
      const Eigen::VectorXd t = a * z;
      const double tt = t.squaredNorm();
      omega = tt > 0 ? t.dot(s) / tt : 0.0;
      if (omega == 0) break;
      xc += omega * z;
      r = s - omega * t;
      rho = rho_next;
      done = r.norm() <= target;
    }
    // The recursive residual drifts from the true one over many iterations: report the true one.
    const double true_residual = (bc - a * xc).norm() / (b_norm > 0 ? b_norm : 1.0);
    x.col(c) = xc;
    result.iterations = it;
    result.relative_residual = true_residual;
    result.converged = true_residual <= tolerance * 10;
  };
  if (b.cols() == 2 && a.rows() >= kMultigridUnknowns) {
    // Out of memory on either thread is rethrown on this one, once both have stopped.
    run_both([&]() { solve_column(0); }, [&]() { solve_column(1); });
  } else {
    for (Eigen::Index c = 0; c < b.cols(); ++c) solve_column(c);
  }
  KrylovResult result;
  result.converged = true;
  for (const KrylovResult& column : column_result) {
    result.iterations = std::max(result.iterations, column.iterations);
    result.relative_residual = std::max(result.relative_residual, column.relative_residual);
    result.converged = result.converged && column.converged;
  }
  return result;
}

std::optional<Block> solve_multigrid(const Eigen::SparseMatrix<double>& a, const Block& b, Krylov method,
                                     double tolerance, int max_iterations) {
  try {
    const RowMatrix rows = a;
    const Multigrid multigrid(rows);
    Block x = Block::Zero(b.rows(), b.cols());
    const KrylovResult result = method == Krylov::ConjugateGradients
                                    ? solve_cg(rows, multigrid, b, x, tolerance, max_iterations)
                                    : solve_bicgstab(rows, multigrid, b, x, tolerance, max_iterations);
    if (result.converged && x.allFinite()) return x;
  } catch (const SolverError&) {
    // a matrix the multigrid cannot coarsen
  }
  return std::nullopt;
}

}  // namespace paragraph::param::detail
