#pragma once
// Algebraic multigrid for the large sparse systems of the charts (the barycentric system and the
// relaxation's proxy). A sparse factorization of a 300k-vertex chart costs seconds and grows
// faster than the chart (fill-in); a multigrid cycle costs a few sweeps over the matrix, so a
// Krylov solve preconditioned by it stays linear in the chart's size.
//
// Smoothed aggregation (Vanek, Mandel and Brezina 1996): vertices strongly coupled to a root are
// aggregated with it, the piecewise-constant prolongator is smoothed by one damped Jacobi step,
// and the coarse matrix is the Galerkin product R A P with R = P^T. The smoother is Gauss-Seidel,
// forward before the coarse correction and backward after it, so that the cycle is a symmetric
// preconditioner for a symmetric matrix. Mesh Laplacians (symmetric or not, as Floater's weights
// are) are M-matrices, on which this coarsening is robust.
#include <optional>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Sparse>

namespace paragraph::param::detail {

using RowMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;

// From this many unknowns on, the charts' systems are solved by multigrid-preconditioned Krylov
// methods rather than factorized: a factorization's fill-in grows faster than the chart. (At
// 20,000, a chart of 20.5k vertices, the 40k-face torus relaxed at full size, spent 225 ms in
// its conformal start and 445 ms relaxing through the multigrid; factorized, the whole unwrap
// went from 0.91 to 0.57-0.67 s, the 590k-face torus's atlas unchanged.)
constexpr int kMultigridUnknowns = 40000;
using Block = Eigen::MatrixXd;  // one column per right-hand side

class Multigrid {
 public:
  // a: square with a positive diagonal, else SolverError (the caller then factorizes instead).
  explicit Multigrid(RowMatrix a);

  // One V-cycle from zero: an approximation of a^-1 r, column by column.
  Block apply(const Block& r) const;

  const RowMatrix& matrix() const { return levels_.front().a; }
  int num_levels() const { return static_cast<int>(levels_.size()); }

 private:
  struct Level {
    RowMatrix a;
    RowMatrix p, r;  // prolongation from the next coarser level, and its transpose
    Eigen::VectorXd diag, inv_diag;
  };
  void cycle(size_t level, const Block& b, Block& x) const;

  std::vector<Level> levels_;
  Eigen::FullPivLU<Eigen::MatrixXd> coarsest_;
};

struct KrylovResult {
  int iterations = 0;
  double relative_residual = 0;  // the largest over the columns, |b - a x| / |b|
  bool converged = false;
};

// Preconditioned conjugate gradients for a symmetric positive definite matrix, one per column in
// lockstep. x is the start and receives the result; stops when every column's residual is within
// tolerance of its right-hand side's norm, or after max_iterations. Started from zero, every
// iterate is a descent direction of the quadratic, however early it stops.
// m may have been built for an earlier matrix of the same graph: it only preconditions.
KrylovResult solve_cg(const RowMatrix& a, const Multigrid& m, const Block& b, Block& x, double tolerance,
                      int max_iterations);

// Preconditioned BiCGSTAB (van der Vorst 1992) for a non-symmetric matrix, column by column.
KrylovResult solve_bicgstab(const RowMatrix& a, const Multigrid& m, const Block& b, Block& x, double tolerance,
                            int max_iterations);

enum class Krylov { ConjugateGradients, BiCGSTAB };

// b solved for x by the method, preconditioned by a multigrid of a, from zero; empty if the
// multigrid cannot coarsen a, or the method stopped short of the tolerance, or the result is
// not finite (the caller then factorizes).
std::optional<Block> solve_multigrid(const Eigen::SparseMatrix<double>& a, const Block& b, Krylov method,
                                     double tolerance, int max_iterations);

}  // namespace paragraph::param::detail
