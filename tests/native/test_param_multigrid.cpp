// Tests of the algebraic multigrid and its Krylov solvers: agreement with a direct solve on
// symmetric and non-symmetric mesh systems, a cost per solve that does not grow with the mesh
// (the property a broken coarse correction loses first), descent from an early stop, and
// refusal of matrices it cannot treat.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseLU>

#include "param/multigrid.h"
#include "paragraph/errors.h"
#include "paragraph/mesh/shapes.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/param/barycentric.h"

namespace paragraph::param::detail {
namespace {

// The barycentric system of a mesh disk with its boundary fixed: rows of free vertices,
// (sum w) u_i - sum w_ij u_j = sum over fixed neighbours. Floater's shape-preserving weights make
// it non-symmetric; symmetric = true averages w_ij and w_ji into a symmetric positive definite
// system with the same graph.
struct System {
  RowMatrix a;
  Block b;
};

System disk_system(int rings, int segments, bool symmetric) {
  TriMesh mesh = disk(rings, segments);
  // Bend it so the weights are not the flat grid's.
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    const double x = mesh.positions(v, 0), y = mesh.positions(v, 1);
    mesh.positions(v, 2) = 0.3 * std::sin(3 * x) * std::cos(2 * y);
  }
  const Topology topology = build_topology(mesh);
  const WeightMatrix weights = barycentric_weights(mesh, topology, WeightKind::ShapePreserving);
  const int nv = mesh.num_vertices();
  std::vector<char> on_boundary(nv, 0);
  for (const auto& loop : mesh_boundary_loops(topology))
    for (int v : loop) on_boundary[v] = 1;
  std::vector<int> index(nv, -1);
  int n = 0;
  for (int v = 0; v < nv; ++v)
    if (!on_boundary[v]) index[v] = n++;
  Eigen::SparseMatrix<double> weight_matrix(nv, nv);
  std::vector<Eigen::Triplet<double>> entries;
  for (int i = 0; i < nv; ++i)
    for (const auto& [j, value] : weights.rows[i])
      if (j != i) entries.emplace_back(i, j, value);
  weight_matrix.setFromTriplets(entries.begin(), entries.end());
  if (symmetric) weight_matrix = Eigen::SparseMatrix<double>(0.5 * (weight_matrix + Eigen::SparseMatrix<double>(weight_matrix.transpose())));
  System s;
  s.b = Block::Zero(n, 2);
  std::vector<Eigen::Triplet<double>> rows;
  const Eigen::SparseMatrix<double, Eigen::RowMajor> by_row = weight_matrix;
  for (int i = 0; i < nv; ++i) {
    if (index[i] < 0) continue;
    double diag = 0;
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(by_row, i); it; ++it) {
      const int j = static_cast<int>(it.col());
      diag += it.value();
      if (index[j] >= 0) rows.emplace_back(index[i], index[j], -it.value());
      else s.b.row(index[i]) += it.value() * Eigen::RowVector2d(mesh.positions(j, 0), mesh.positions(j, 1));
    }
    rows.emplace_back(index[i], index[i], diag);
  }
  s.a.resize(n, n);
  s.a.setFromTriplets(rows.begin(), rows.end());
  s.a.makeCompressed();
  return s;
}

double relative_error(const Block& x, const Block& reference) { return (x - reference).norm() / reference.norm(); }

TEST(Multigrid, ConjugateGradientsMatchACholeskySolve) {
  const System s = disk_system(60, 90, true);
  const Multigrid m(s.a);
  EXPECT_GT(m.num_levels(), 2);
  Block x;
  const KrylovResult r = solve_cg(s.a, m, s.b, x, 1e-11, 200);
  ASSERT_TRUE(r.converged) << r.relative_residual;
  const Eigen::SparseMatrix<double> column_major = s.a;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(column_major);
  const Block reference = ldlt.solve(s.b);
  EXPECT_LT(relative_error(x, reference), 1e-9);
}

// At the size and tolerance solve_barycentric uses it (from 20,000 free vertices, 1e-13).
TEST(Multigrid, BiCgStabMatchesAnLuSolveOnFloaterWeights) {
  const System s = disk_system(150, 160, false);
  ASSERT_GT(s.a.rows(), 20000);
  const Eigen::SparseMatrix<double> column_major = s.a;
  ASSERT_GT((column_major - Eigen::SparseMatrix<double>(column_major.transpose())).norm(), 1e-3)
      << "the test needs a non-symmetric system";
  const Multigrid m(s.a);
  Block x;
  const KrylovResult r = solve_bicgstab(s.a, m, s.b, x, 1e-13, 300);
  ASSERT_TRUE(r.converged) << r.relative_residual;
  Eigen::SparseLU<Eigen::SparseMatrix<double>> lu(column_major);
  const Block reference = lu.solve(s.b);
  EXPECT_LT(relative_error(x, reference), 1e-9);
}

// A one-level method (Gauss-Seidel alone, or a coarse correction that does not correct) needs
// iterations in proportion to the mesh's diameter; multigrid needs about as many on a mesh 16
// times larger.
TEST(Multigrid, IterationsDoNotGrowWithTheMesh) {
  int iterations[2];
  const int sizes[2][2] = {{25, 40}, {100, 160}};
  for (int k = 0; k < 2; ++k) {
    const System s = disk_system(sizes[k][0], sizes[k][1], true);
    const Multigrid m(s.a);
    Block x;
    const KrylovResult r = solve_cg(s.a, m, s.b, x, 1e-10, 500);
    ASSERT_TRUE(r.converged);
    iterations[k] = r.iterations;
  }
  EXPECT_LE(iterations[1], iterations[0] + 8) << iterations[0] << " vs " << iterations[1];
  EXPECT_LT(iterations[1], 40);
}

// Stopped after one iteration, conjugate gradients from zero still give a direction along which
// the quadratic 1/2 x'Ax - b'x decreases (what the relaxation relies on).
TEST(Multigrid, AnEarlyStopIsStillADescentDirection) {
  const System s = disk_system(40, 60, true);
  const Multigrid m(s.a);
  for (int cap : {1, 2, 5}) {
    Block x = Block::Zero(s.b.rows(), s.b.cols());
    solve_cg(s.a, m, s.b, x, 1e-14, cap);
    for (int c = 0; c < 2; ++c) {
      const double quadratic = 0.5 * x.col(c).dot(s.a * x.col(c)) - s.b.col(c).dot(x.col(c));
      EXPECT_LT(quadratic, 0) << "cap " << cap << " column " << c;
    }
  }
}

// A non-finite right-hand side never converges (a NaN residual must not pass as small).
TEST(Multigrid, NonFiniteRightHandSidesDoNotConverge) {
  const System s = disk_system(20, 30, true);
  const Multigrid m(s.a);
  Block b = s.b;
  b(3, 1) = std::numeric_limits<double>::quiet_NaN();
  Block x;
  EXPECT_FALSE(solve_cg(s.a, m, b, x, 1e-8, 50).converged);
  Block y;
  EXPECT_FALSE(solve_bicgstab(s.a, m, b, y, 1e-8, 50).converged);
}

TEST(Multigrid, RefusesANonPositiveDiagonal) {
  System s = disk_system(20, 30, true);
  s.a.coeffRef(7, 7) = 0;
  try {
    Multigrid m(s.a);
    FAIL() << "expected SolverError";
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("diagonal entry 7"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Multigrid(RowMatrix(3, 4)), SolverError);
}

}  // namespace
}  // namespace paragraph::param::detail
