#include "paragraph/param/relax.h"

#include <cmath>
#include <limits>
#include <memory>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include "paragraph/errors.h"

namespace paragraph::param {
namespace {

struct Triangle {
  int v[3];
  double area;
  Eigen::Matrix2d inverse_rest;  // inverse of the 3D edge matrix in a local frame
};

// The optimization variables: one uv per original vertex; periodic copies follow.
struct Variables {
  std::vector<int> slot;  // vertex -> variable, -1 for a fixed vertex (at shift)
  std::vector<Eigen::Vector2d> shift;
  int count = 0;
};

double triangle_energy(const Triangle& t, const Eigen::Matrix2d& ds) {
  const Eigen::Matrix2d j = ds * t.inverse_rest;
  const double d = j.determinant();
  if (!(d > 0)) return std::numeric_limits<double>::infinity();
  return t.area * j.squaredNorm() * (1 + 1 / (d * d));
}

Eigen::Matrix2d edge_matrix(const UVs& uv, const Triangle& t) {
  Eigen::Matrix2d ds;
  ds.col(0) = (uv.row(t.v[1]) - uv.row(t.v[0])).transpose();
  ds.col(1) = (uv.row(t.v[2]) - uv.row(t.v[0])).transpose();
  return ds;
}

UVs expand(const Eigen::VectorXd& x, const Variables& vars) {
  UVs uv(static_cast<Eigen::Index>(vars.slot.size()), 2);
  for (size_t v = 0; v < vars.slot.size(); ++v) {
    const int s = vars.slot[v];
    uv.row(v) = (s < 0 ? vars.shift[v] : Eigen::Vector2d(x[2 * s], x[2 * s + 1]) + vars.shift[v]).transpose();
  }
  return uv;
}

double energy(const std::vector<Triangle>& tris, const Eigen::VectorXd& x, const Variables& vars) {
  const UVs uv = expand(x, vars);
  double e = 0;
  for (const Triangle& t : tris) {
    const double et = triangle_energy(t, edge_matrix(uv, t));
    if (!std::isfinite(et)) return et;
    e += et;
  }
  return e;
}

// Largest step along d that keeps every triangle's uv area positive (times 0.8).
double max_step(const std::vector<Triangle>& tris, const Eigen::VectorXd& x, const Eigen::VectorXd& d,
                const Variables& vars) {
  const UVs uv = expand(x, vars);
  Variables dir_vars = vars;
  for (auto& s : dir_vars.shift) s.setZero();
  const UVs du = expand(d, dir_vars);
  double step = std::numeric_limits<double>::infinity();
  for (const Triangle& t : tris) {
    const Eigen::Matrix2d a = edge_matrix(uv, t), b = edge_matrix(du, t);
    // det(a + s b) = det a + s c1 + s^2 det b
    const double c0 = a.determinant(), c2 = b.determinant();
    const double c1 = a(0, 0) * b(1, 1) + b(0, 0) * a(1, 1) - a(0, 1) * b(1, 0) - b(0, 1) * a(1, 0);
    double root = std::numeric_limits<double>::infinity();
    if (std::abs(c2) < 1e-300) {
      if (c1 < 0) root = -c0 / c1;
    } else {
      const double disc = c1 * c1 - 4 * c2 * c0;
      if (disc >= 0) {
        const double sq = std::sqrt(disc);
        for (double r : {(-c1 - sq) / (2 * c2), (-c1 + sq) / (2 * c2)})
          if (r > 0) root = std::min(root, r);
      }
    }
    step = std::min(step, root);
  }
  return 0.8 * step;
}

// One local/global step of Scalable Locally Injective Mappings (Rabinovich, Poranne, Panozzo,
// Sorkine-Hornung 2017) for the symmetric Dirichlet energy: per triangle, the closest rotation
// R and weights W from the singular values of J; globally, the least-squares uv minimizing
// sum_t A_t |W_t (J_t - R_t)|^2. SLIM's W is a 2x2 matrix that couples u and v; its isotropic
// mean keeps them apart, so one factorization of a Laplacian-sized matrix serves both
// coordinates, several times cheaper per step. The relaxation takes isotropic steps while they
// descend and coupled ones after. The pattern never changes: it is assembled and analysed once,
// each step refills and refactors.
class SlimSystem {
 public:
  // coupled: one unknown per (variable, coordinate); else one per variable, two right sides.
  SlimSystem(const std::vector<Triangle>& tris, const Variables& vars, bool coupled)
      : tris_(tris), vars_(vars), dofs_(coupled ? 2 : 1), n_(vars.count * dofs_) {
    const int block = 3 * dofs_;
    std::vector<Eigen::Triplet<double>> entries;
    for (const Triangle& t : tris)
      for (int r = 0; r < block; ++r)
        for (int c = 0; c < block; ++c) {
          const int i = index(t, r), j = index(t, c);
          if (i >= 0 && j >= 0) entries.emplace_back(i, j, 1.0);
        }
    for (int k = 0; k < n_; ++k) entries.emplace_back(k, k, 1.0);
    a_.resize(n_, n_);
    a_.setFromTriplets(entries.begin(), entries.end());
    a_.makeCompressed();
    for (const Triangle& t : tris)
      for (int r = 0; r < block; ++r)
        for (int c = 0; c < block; ++c) {
          const int i = index(t, r), j = index(t, c);
          slot_.push_back(i >= 0 && j >= 0 ? static_cast<int>(&a_.coeffRef(i, j) - a_.valuePtr()) : -1);
        }
    for (int k = 0; k < n_; ++k) diagonal_.push_back(static_cast<int>(&a_.coeffRef(k, k) - a_.valuePtr()));
    solver_.analyzePattern(a_);
  }

  // The global step's minimizer from x ((u, v) interleaved per variable), or x if it fails.
  Eigen::VectorXd target(const Eigen::VectorXd& x) {
    const UVs uv = expand(x, vars_);
    std::fill(a_.valuePtr(), a_.valuePtr() + a_.nonZeros(), 0.0);
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n_, 3 - dofs_);  // 2 columns, or 1 if coupled
    Eigen::Matrix<double, 3, 2> corner_gradient;
    corner_gradient << -1, -1, 1, 0, 0, 1;
    const int block = 3 * dofs_;
    size_t cursor = 0;
    for (const Triangle& t : tris_) {
      const int* slots = &slot_[cursor];
      cursor += block * block;
      if (!(t.area > 0)) continue;
      const Eigen::Matrix2d j = edge_matrix(uv, t) * t.inverse_rest;
      Eigen::JacobiSVD<Eigen::Matrix2d> svd(j, Eigen::ComputeFullU | Eigen::ComputeFullV);
      Eigen::Matrix2d u = svd.matrixU();
      const Eigen::Matrix2d v = svd.matrixV();
      const Eigen::Vector2d sigma = svd.singularValues();
      if (u.determinant() * v.determinant() < 0) u.col(1) *= -1;  // a rotation, not a reflection
      Eigen::Vector2d w2;  // squared SLIM weights of the two singular directions
      for (int k = 0; k < 2; ++k) {
        const double sg = std::max(sigma[k], 1e-8);
        w2[k] = std::abs(sg - 1) < 1e-8 ? 4.0 : (sg - std::pow(sg, -3)) / (sg - 1);
      }
      const Eigen::Matrix2d rotation = u * v.transpose();
      const Eigen::Matrix<double, 3, 2> g = corner_gradient * t.inverse_rest;  // J = X G
      Eigen::Matrix<double, 6, 1> constant;  // fixed corners and shifted copies
      for (int c = 0; c < 3; ++c) constant.segment<2>(2 * c) = vars_.shift[t.v[c]];
      if (dofs_ == 1) {
        // |J - R|^2 weighted by the mean squared weight: normal matrix G G^T per coordinate.
        const double w = t.area * 0.5 * (w2[0] + w2[1]);
        const Eigen::Matrix3d ggt = w * g * g.transpose();
        Eigen::Matrix<double, 3, 2> fixed_part;
        for (int c = 0; c < 3; ++c) fixed_part.row(c) = constant.segment<2>(2 * c).transpose();
        const Eigen::Matrix<double, 3, 2> local = w * g * rotation.transpose() - ggt * fixed_part;
        for (int r = 0; r < 3; ++r) {
          const int i = index(t, r);
          if (i < 0) continue;
          rhs.row(i) += local.row(r);
          for (int c = 0; c < 3; ++c)
            if (slots[3 * r + c] >= 0) a_.valuePtr()[slots[3 * r + c]] += ggt(r, c);
        }
      } else {
        // vec(W X G) = (G^T kron W) vec(X): a 4 x 6 block over the corners' (u, v).
        const Eigen::Matrix2d weight = u * w2.cwiseSqrt().asDiagonal() * u.transpose();
        const Eigen::Matrix2d wr = weight * rotation;
        Eigen::Matrix<double, 4, 6> m;
        for (int a = 0; a < 2; ++a)
          for (int b = 0; b < 3; ++b) m.block<2, 2>(2 * a, 2 * b) = g(b, a) * weight;
        Eigen::Vector4d bt;
        bt << wr(0, 0), wr(1, 0), wr(0, 1), wr(1, 1);
        const Eigen::Matrix<double, 6, 6> mtm = t.area * m.transpose() * m;
        const Eigen::Matrix<double, 6, 1> mtb = t.area * m.transpose() * (bt - m * constant);
        for (int r = 0; r < 6; ++r) {
          const int i = index(t, r);
          if (i < 0) continue;
          rhs(i, 0) += mtb[r];
          for (int c = 0; c < 6; ++c)
            if (slots[6 * r + c] >= 0) a_.valuePtr()[slots[6 * r + c]] += mtm(r, c);
        }
      }
    }
    // A small pull toward the current point removes the translation left free when nothing
    // is fixed (a cylinder tied only to itself) and keeps the factorization definite.
    double trace = 0;
    for (int k : diagonal_) trace += a_.valuePtr()[k];
    const double tiny = 1e-9 * (trace > 0 ? trace / n_ : 1.0);
    for (int k = 0; k < n_; ++k) {
      a_.valuePtr()[diagonal_[k]] += tiny;
      for (int c = 0; c < rhs.cols(); ++c) rhs(k, c) += tiny * x[k * rhs.cols() + c];
    }
    solver_.factorize(a_);
    if (solver_.info() != Eigen::Success) return x;
    const Eigen::MatrixXd solved = solver_.solve(rhs);
    if (!solved.allFinite()) return x;
    // Row-major flattening gives (u, v) interleaved in both layouts.
    Eigen::VectorXd out(x.size());
    for (int k = 0; k < n_; ++k)
      for (int c = 0; c < solved.cols(); ++c) out[k * solved.cols() + c] = solved(k, c);
    return out;
  }

 private:
  int index(const Triangle& t, int r) const {
    const int s = vars_.slot[t.v[r / dofs_]];
    return s < 0 ? -1 : dofs_ * s + r % dofs_;
  }

  const std::vector<Triangle>& tris_;
  const Variables& vars_;
  int dofs_, n_;
  Eigen::SparseMatrix<double> a_;
  std::vector<int> slot_, diagonal_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver_;
};

}  // namespace

RelaxResult relax_chart(const TriMesh& mesh, const UVs& uv0, const std::vector<int>& boundary,
                        const std::vector<PeriodicPair>& periodic, const RelaxOptions& options,
                        const Scaffold& scaffold) {
  const int nv = mesh.num_vertices();
  if (uv0.rows() != nv) throw InvalidInputError("relax_chart: expected one uv per vertex");
  std::vector<Triangle> tris;
  double area_3d = 0, area_uv = 0;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    Triangle t;
    for (int k = 0; k < 3; ++k) t.v[k] = mesh.triangles(f, k);
    const Eigen::Vector3d q0 = mesh.positions.row(t.v[0]), q1 = mesh.positions.row(t.v[1]), q2 = mesh.positions.row(t.v[2]);
    const Eigen::Vector3d e1 = q1 - q0, e2 = q2 - q0;
    const double l1 = e1.norm(), twice_area = e1.cross(e2).norm();
    if (l1 > 0 && twice_area > 0) {
      Eigen::Matrix2d rest;
      rest << l1, e1.dot(e2) / l1, 0, twice_area / l1;
      t.area = 0.5 * twice_area;
      t.inverse_rest = rest.inverse();
    } else {  // no 3D shape to preserve, but it must not flip either
      t.area = 0;
      t.inverse_rest.setIdentity();
    }
    const double weight = scaffold.face_weight.empty() ? 1.0 : scaffold.face_weight[f];
    if (weight >= 0.5) {  // the chart's own triangles set the scale
      area_3d += t.area;
      area_uv += 0.5 * edge_matrix(uv0, t).determinant();
    }
    t.area *= weight;
    tris.push_back(t);
  }
  RelaxResult result;
  if (tris.empty() || !(area_uv > 0)) {
    result.uv = uv0;
    result.kept_initial = true;
    return result;
  }
  // Variables, with periodic copies tied to their originals.
  Variables vars;
  vars.slot.assign(nv, -1);
  vars.shift.assign(nv, Eigen::Vector2d::Zero());
  const double scale = std::sqrt(area_3d / area_uv);
  std::vector<int> copy_of(nv, -1);
  for (const auto& p : periodic) copy_of[p.copy] = static_cast<int>(&p - periodic.data());
  for (int v = 0; v < nv; ++v)
    if (copy_of[v] < 0 && !(scaffold.fixed.size() && scaffold.fixed[v])) vars.slot[v] = vars.count++;
  for (int v = 0; v < nv; ++v)
    if (vars.slot[v] < 0 && copy_of[v] < 0) vars.shift[v] = scale * uv0.row(v).transpose();
  for (const auto& p : periodic) {
    vars.slot[p.copy] = vars.slot[p.original];
    vars.shift[p.copy] = scale * p.offset;
  }
  Eigen::VectorXd x(2 * vars.count);
  for (int v = 0; v < nv; ++v)
    if (vars.slot[v] >= 0 && copy_of[v] < 0) {
      x[2 * vars.slot[v]] = scale * uv0(v, 0);
      x[2 * vars.slot[v] + 1] = scale * uv0(v, 1);
    }
  double e = energy(tris, x, vars);
  result.energy_before = e / area_3d;
  if (!std::isfinite(e)) {
    result.uv = uv0;
    result.kept_initial = true;
    return result;
  }
  Eigen::VectorXd checkpoint = x;
  bool improved = false;
  SlimSystem isotropic(tris, vars, false);
  std::unique_ptr<SlimSystem> coupled;
  int it = 0;
  for (; it < options.max_iterations; ++it) {
    double e_new = 0;
    Eigen::VectorXd x_new;
    bool accepted = false;
    // Isotropic steps while they make progress, then coupled ones.
    for (int attempt = 0; attempt < 2 && !accepted; ++attempt) {
      SlimSystem* system = coupled ? coupled.get() : &isotropic;
      const Eigen::VectorXd d = system->target(x) - x;
      double step = std::min(1.0, max_step(tris, x, d, vars));
      for (int tries = 0; tries < 40; ++tries, step *= 0.5) {
        x_new = x + step * d;
        e_new = energy(tris, x_new, vars);
        if (std::isfinite(e_new) && e_new < e) {
          accepted = true;
          break;
        }
      }
      const bool stalled = !accepted || (e - e_new) / e < 10 * options.tolerance;
      if (stalled && !coupled) {
        coupled = std::make_unique<SlimSystem>(tris, vars, true);
        if (accepted) break;
      } else if (!accepted) {
        break;
      }
    }
    if (!accepted) break;
    const double decrease = (e - e_new) / e;
    x = std::move(x_new);
    e = e_new;
    if ((it + 1) % options.check_every == 0) {
      if (!check_injective(mesh.triangles, expand(x, vars), boundary).injective()) {
        // The boundary ran into itself since the last checkpoint: keep the farthest
        // overlap-free point on the way there, then stop.
        double lo = 0, hi = 1;
        for (int b = 0; b < 8; ++b) {
          const double mid = 0.5 * (lo + hi);
          const Eigen::VectorXd trial = checkpoint + mid * (x - checkpoint);
          if (check_injective(mesh.triangles, expand(trial, vars), boundary).injective()) lo = mid;
          else hi = mid;
        }
        if (lo > 0) {
          checkpoint = checkpoint + lo * (x - checkpoint);
          improved = true;
        }
        x = checkpoint;
        break;
      }
      checkpoint = x;
      improved = true;
    }
    if (decrease < options.tolerance) {
      ++it;
      break;
    }
  }
  if (checkpoint.data() != x.data() && check_injective(mesh.triangles, expand(x, vars), boundary).injective()) {
    checkpoint = x;
    improved = true;
  }
  result.iterations = it;
  result.uv = expand(checkpoint, vars);
  result.energy_after = energy(tris, checkpoint, vars) / area_3d;
  result.kept_initial = !improved;
  return result;
}

}  // namespace paragraph::param
