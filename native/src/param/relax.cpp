#include "paragraph/param/relax.h"

#include <cmath>
#include <deque>
#include <limits>

#include <Eigen/Dense>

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
  std::vector<int> slot;  // vertex -> variable
  std::vector<Eigen::Vector2d> shift;
  int count = 0;
};

double triangle_energy(const Triangle& t, const Eigen::Matrix2d& ds, Eigen::Matrix2d* grad_ds) {
  const Eigen::Matrix2d j = ds * t.inverse_rest;
  const double d = j.determinant();
  if (!(d > 0)) return std::numeric_limits<double>::infinity();
  const double frob = j.squaredNorm();
  const double e = t.area * frob * (1 + 1 / (d * d));
  if (grad_ds) {
    Eigen::Matrix2d cof;
    cof << j(1, 1), -j(1, 0), -j(0, 1), j(0, 0);
    const Eigen::Matrix2d gj = 2 * t.area * ((1 + 1 / (d * d)) * j - (frob / (d * d * d)) * cof);
    *grad_ds = gj * t.inverse_rest.transpose();
  }
  return e;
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
    uv.row(v) = (Eigen::Vector2d(x[2 * s], x[2 * s + 1]) + vars.shift[v]).transpose();
  }
  return uv;
}

double energy(const std::vector<Triangle>& tris, const Eigen::VectorXd& x, const Variables& vars,
              Eigen::VectorXd* grad) {
  const UVs uv = expand(x, vars);
  double e = 0;
  if (grad) grad->setZero(x.size());
  for (const Triangle& t : tris) {
    Eigen::Matrix2d g;
    const double et = triangle_energy(t, edge_matrix(uv, t), grad ? &g : nullptr);
    if (!std::isfinite(et)) return et;
    e += et;
    if (grad) {
      const Eigen::Vector2d g1 = g.col(0), g2 = g.col(1), g0 = -(g1 + g2);
      const Eigen::Vector2d gs[3] = {g0, g1, g2};
      for (int k = 0; k < 3; ++k) {
        const int s = vars.slot[t.v[k]];
        (*grad)[2 * s] += gs[k].x();
        (*grad)[2 * s + 1] += gs[k].y();
      }
    }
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

}  // namespace

RelaxResult relax_chart(const TriMesh& mesh, const UVs& uv0, const std::vector<int>& boundary,
                        const std::vector<PeriodicPair>& periodic, const RelaxOptions& options) {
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
    tris.push_back(t);
    area_3d += t.area;
    area_uv += 0.5 * edge_matrix(uv0, t).determinant();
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
    if (copy_of[v] < 0) vars.slot[v] = vars.count++;
  for (const auto& p : periodic) {
    vars.slot[p.copy] = vars.slot[p.original];
    vars.shift[p.copy] = scale * p.offset;
  }
  Eigen::VectorXd x(2 * vars.count);
  for (int v = 0; v < nv; ++v)
    if (copy_of[v] < 0) {
      x[2 * vars.slot[v]] = scale * uv0(v, 0);
      x[2 * vars.slot[v] + 1] = scale * uv0(v, 1);
    }
  Eigen::VectorXd g;
  double e = energy(tris, x, vars, &g);
  result.energy_before = e / area_3d;
  if (!std::isfinite(e)) {
    result.uv = uv0;
    result.kept_initial = true;
    return result;
  }
  Eigen::VectorXd checkpoint = x;
  bool improved = false;
  std::deque<std::pair<Eigen::VectorXd, Eigen::VectorXd>> history;  // (s, y) pairs for L-BFGS
  int it = 0;
  for (; it < options.max_iterations; ++it) {
    // L-BFGS direction (two-loop recursion).
    Eigen::VectorXd q = -g;
    std::vector<double> alpha(history.size());
    for (int i = static_cast<int>(history.size()) - 1; i >= 0; --i) {
      const auto& [s, y] = history[i];
      alpha[i] = s.dot(q) / y.dot(s);
      q -= alpha[i] * y;
    }
    if (!history.empty()) q *= history.back().first.dot(history.back().second) / history.back().second.squaredNorm();
    for (size_t i = 0; i < history.size(); ++i) {
      const auto& [s, y] = history[i];
      q += s * (alpha[i] - y.dot(q) / y.dot(s));
    }
    if (q.dot(g) >= 0) {
      q = -g;
      history.clear();
    }
    double step = std::min(1.0, max_step(tris, x, q, vars));
    double e_new = 0;
    Eigen::VectorXd x_new, g_new;
    bool accepted = false;
    for (int tries = 0; tries < 30; ++tries, step *= 0.5) {
      x_new = x + step * q;
      e_new = energy(tris, x_new, vars, &g_new);
      if (std::isfinite(e_new) && e_new <= e + 1e-4 * step * g.dot(q)) {
        accepted = true;
        break;
      }
    }
    if (!accepted) break;
    const Eigen::VectorXd s = x_new - x, y = g_new - g;
    if (y.dot(s) > 1e-300) {
      history.emplace_back(s, y);
      if (history.size() > 8) history.pop_front();
    }
    const double decrease = (e - e_new) / e;
    x = std::move(x_new);
    g = std::move(g_new);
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
  result.energy_after = energy(tris, checkpoint, vars, nullptr) / area_3d;
  result.kept_initial = !improved;
  return result;
}

}  // namespace paragraph::param
