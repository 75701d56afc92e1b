#include "paragraph/param/relax.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include "boundary_barrier.h"
#include "multigrid.h"
#include "symmetric_dirichlet.h"
#include "paragraph/errors.h"
#include "paragraph/parallel.h"

namespace paragraph::param {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Triangle {
  int v[3];
  double area;
  bool real;  // one of the chart's own triangles, not a virtual one of a scaffold
  Eigen::Matrix2d inverse_rest;  // inverse of the 3D edge matrix in a local frame
};

// The optimization variables: one uv per original vertex; periodic copies follow, at the
// original's uv plus a fixed shift, or plus a shared translation variable (`extra`).
struct Variables {
  std::vector<int> slot;   // vertex -> variable, -1 for a fixed vertex (at shift)
  std::vector<int> extra;  // vertex -> the translation variable added to it, or -1
  std::vector<char> is_copy;  // vertex -> 1 if it follows an original
  std::vector<Eigen::Vector2d> shift;
  int count = 0;
};

Eigen::Matrix2d edge_matrix(const UVs& uv, const Triangle& t) {
  Eigen::Matrix2d ds;
  ds.col(0) = (uv.row(t.v[1]) - uv.row(t.v[0])).transpose();
  ds.col(1) = (uv.row(t.v[2]) - uv.row(t.v[0])).transpose();
  return ds;
}

// The relaxation's objective: symmetric Dirichlet energy of the triangles plus, for a chart
// without a scaffold, the boundary barrier.
struct Problem {
  std::vector<Triangle> tris;
  Variables vars;
  const detail::BoundaryBarrier* barrier = nullptr;

  // uv of every vertex; with_shift false gives the uv displacement of a direction.
  UVs expand(const Eigen::VectorXd& x, bool with_shift = true) const {
    UVs uv(static_cast<Eigen::Index>(vars.slot.size()), 2);
    for (size_t v = 0; v < vars.slot.size(); ++v) {
      Eigen::Vector2d p = with_shift ? vars.shift[v] : Eigen::Vector2d::Zero();
      if (vars.slot[v] >= 0) p += x.segment<2>(2 * vars.slot[v]);
      if (vars.extra[v] >= 0) p += x.segment<2>(2 * vars.extra[v]);
      uv.row(v) = p.transpose();
    }
    return uv;
  }

  void add_vertex_gradient(int v, const Eigen::Vector2d& g, Eigen::VectorXd& gradient) const {
    if (vars.slot[v] >= 0) gradient.segment<2>(2 * vars.slot[v]) += g;
    if (vars.extra[v] >= 0) gradient.segment<2>(2 * vars.extra[v]) += g;
  }

  // The energy (infinity if a triangle is flipped or flat, or the boundary touches itself);
  // real_part receives that of the chart's own triangles; gradient, if given, is overwritten.
  double evaluate(const Eigen::VectorXd& x, double* real_part, Eigen::VectorXd* gradient) const {
    const UVs uv = expand(x);
    if (gradient) gradient->setZero(x.size());
    double e = 0, real = 0;
    for (const Triangle& t : tris) {
      const Eigen::Matrix2d j = edge_matrix(uv, t) * t.inverse_rest;
      const double d = j.determinant();
      if (!(d > 0)) return kInf;
      const double n2 = j.squaredNorm(), inv_d2 = 1 / (d * d);
      const double et = t.area * n2 * (1 + inv_d2);
      e += et;
      if (t.real) real += et;
      if (!gradient) continue;
      const Eigen::Matrix2d de_dj = t.area * detail::symmetric_dirichlet_gradient(j, d);
      const Eigen::Matrix2d de_ds = de_dj * t.inverse_rest.transpose();  // columns: corners 1 and 2
      add_vertex_gradient(t.v[0], -(de_ds.col(0) + de_ds.col(1)), *gradient);
      add_vertex_gradient(t.v[1], de_ds.col(0), *gradient);
      add_vertex_gradient(t.v[2], de_ds.col(1), *gradient);
    }
    if (barrier) {
      UVs barrier_gradient;
      if (gradient) barrier_gradient.setZero(uv.rows(), 2);
      e += barrier->energy(uv, gradient ? &barrier_gradient : nullptr);
      if (!std::isfinite(e)) return kInf;
      if (gradient)
        for (Eigen::Index v = 0; v < uv.rows(); ++v)
          add_vertex_gradient(static_cast<int>(v), barrier_gradient.row(v).transpose(), *gradient);
    }
    if (real_part) *real_part = real;
    return e;
  }

  // Largest step along d (at most 1) that keeps every triangle's uv area positive and the
  // boundary off itself, times 0.8.
  double max_step(const Eigen::VectorXd& x, const Eigen::VectorXd& d) const {
    const UVs uv = expand(x), du = expand(d, false);
    double step = kInf;
    for (const Triangle& t : tris) {
      const Eigen::Matrix2d a = edge_matrix(uv, t), b = edge_matrix(du, t);
      // det(a + s b) = det a + s c1 + s^2 det b
      const double c0 = a.determinant(), c2 = b.determinant();
      const double c1 = a(0, 0) * b(1, 1) + b(0, 0) * a(1, 1) - a(0, 1) * b(1, 0) - b(0, 1) * a(1, 0);
      double root = kInf;
      const double scale = std::max({std::abs(c0), std::abs(c1), std::abs(c2)});
      if (!(scale > 0)) continue;
      if (std::abs(c2) <= 1e-14 * scale) {
        if (c1 < 0) root = -c0 / c1;
      } else {
        const double disc = c1 * c1 - 4 * c2 * c0;
        if (disc >= 0) {
          // The numerically stable pair of roots (no cancellation in either).
          const double q = -0.5 * (c1 + std::copysign(std::sqrt(disc), c1));
          for (double r : {q / c2, q != 0 ? c0 / q : kInf})
            if (r > 0) root = std::min(root, r);
        }
      }
      step = std::min(step, root);
    }
    step = std::min(1.0, 0.8 * step);
    if (barrier) step = std::min(step, 0.8 * barrier->first_contact(uv, du, step / 0.8));
    return step;
  }
};

// The quadratic proxy of SLIM (Rabinovich, Poranne, Panozzo, Sorkine-Hornung 2017), isotropic:
// P = sum_t A_t w_t G_t G_t^T per coordinate, with w_t the mean of SLIM's squared weights at the
// current singular values, so that P matches the energy's Hessian near the current map. P is
// factorized only now and then and reused for several steps (in the manner of Kovalsky, Galun
// and Lipman's accelerated quadratic proxy, 2016): a step is then one gradient and one pair of
// triangular solves, which is what makes large charts affordable. The pattern never changes: it
// is assembled and analysed once.
class Proxy {
 public:
  // Per triangle, corner pair (r, c) and the up to two variables of each corner: 36 entries.
  static constexpr int kEntries = 36;

  explicit Proxy(const Problem& problem) : problem_(problem), n_(problem.vars.count) {
    // The pattern and every entry's place in it in one counting sort by column: every triangle
    // entry and diagonal term is a (row, column, slot) touch, and equal (row, column) touches
    // share a place. (Through triplets and coeffRef this took twice as long on a coarse chart
    // of 18k vertices.)
    const Variables& vars = problem.vars;
    const int num_entries = kEntries * static_cast<int>(problem.tris.size());
    slot_.assign(num_entries, -1);
    diagonal_.assign(n_, -1);
    auto for_each_entry = [&](auto&& visit) {
      int k = 0;
      for (const Triangle& t : problem.tris)
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) {
            const int rows[2] = {vars.slot[t.v[r]], vars.extra[t.v[r]]};
            const int cols[2] = {vars.slot[t.v[c]], vars.extra[t.v[c]]};
            for (int i : rows)
              for (int j : cols) {
                if (i >= 0 && j >= 0) visit(i, j, k);
                ++k;
              }
          }
      for (int d = 0; d < n_; ++d) visit(d, d, num_entries + d);  // the diagonal, always there
    };
    std::vector<int> start(n_ + 1, 0);
    for_each_entry([&](int, int j, int) { ++start[j + 1]; });
    for (int j = 0; j < n_; ++j) start[j + 1] += start[j];
    struct Touch {
      int row, slot;
      bool operator<(const Touch& o) const { return row < o.row || (row == o.row && slot < o.slot); }
    };
    std::vector<Touch> touches(start[n_]);
    {
      std::vector<int> fill(start.begin(), start.end() - 1);
      for_each_entry([&](int i, int j, int k) { touches[fill[j]++] = {i, k}; });
    }
    std::vector<int> outer(n_ + 1, 0), inner;
    inner.reserve(touches.size() / 2);
    for (int j = 0; j < n_; ++j) {
      std::sort(touches.begin() + start[j], touches.begin() + start[j + 1]);
      for (int q = start[j]; q < start[j + 1]; ++q) {
        if (q == start[j] || touches[q].row != touches[q - 1].row) inner.push_back(touches[q].row);
        const int place = static_cast<int>(inner.size()) - 1;
        if (touches[q].slot < num_entries) slot_[touches[q].slot] = place;
        else diagonal_[touches[q].slot - num_entries] = place;
      }
      outer[j + 1] = static_cast<int>(inner.size());
    }
    a_.resize(n_, n_);
    a_.resizeNonZeros(static_cast<Eigen::Index>(inner.size()));
    std::copy(outer.begin(), outer.end(), a_.outerIndexPtr());
    std::copy(inner.begin(), inner.end(), a_.innerIndexPtr());
    std::fill(a_.valuePtr(), a_.valuePtr() + a_.nonZeros(), 0.0);
    if (n_ < detail::kMultigridUnknowns) use_factorization();
  }

  // Refills P at x and refactorizes it (or builds its multigrid); false if that failed.
  bool refresh(const Eigen::VectorXd& x) {
    const UVs uv = problem_.expand(x);
    std::fill(a_.valuePtr(), a_.valuePtr() + a_.nonZeros(), 0.0);
    Eigen::Matrix<double, 3, 2> corner_gradient;
    corner_gradient << -1, -1, 1, 0, 0, 1;
    size_t cursor = 0;
    for (const Triangle& t : problem_.tris) {
      const int* slots = &slot_[cursor];
      cursor += kEntries;
      if (!(t.area > 0)) continue;
      const Eigen::Matrix2d j = edge_matrix(uv, t) * t.inverse_rest;
      const double w = detail::slim_weight(j);
      const Eigen::Matrix<double, 3, 2> g = corner_gradient * t.inverse_rest;  // J = X^T G
      const Eigen::Matrix3d ggt = t.area * w * g * g.transpose();
      for (int k = 0; k < kEntries; ++k)
        if (slots[k] >= 0) a_.valuePtr()[slots[k]] += ggt(k / 12, (k / 4) % 3);
    }
    // A small diagonal term pins the translation left free when nothing is fixed (a cylinder
    // tied only to itself) and keeps the factorization definite.
    double trace = 0;
    for (int k : diagonal_) trace += a_.valuePtr()[k];
    const double tiny = 1e-9 * (trace > 0 ? trace / n_ : 1.0);
    for (int k : diagonal_) a_.valuePtr()[k] += tiny;
    if (!factorized_) {
      // a_ is symmetric, so its column-major arrays are also its row-major ones.
      if (a_rows_.nonZeros() == 0) a_rows_ = a_;
      std::copy(a_.valuePtr(), a_.valuePtr() + a_.nonZeros(), a_rows_.valuePtr());
      try {
        multigrid_ = std::make_unique<detail::Multigrid>(a_rows_);
        return true;
      } catch (const SolverError&) {
        use_factorization();  // a matrix the multigrid cannot coarsen
      }
    }
    solver_.factorize(a_);
    return solver_.info() == Eigen::Success;
  }

  // The quasi-Newton direction -(2P)^-1 gradient (2P is the proxy's Hessian).
  Eigen::VectorXd direction(const Eigen::VectorXd& gradient) const {
    Eigen::MatrixXd rhs(n_, 2);
    for (int k = 0; k < n_; ++k) rhs.row(k) = -0.5 * gradient.segment<2>(2 * k).transpose();
    Eigen::MatrixXd solved;
    if (factorized_ && n_ >= kParallelSolve) {
      // The two coordinates' triangular solves, one on each core (a few ms each on a coarse
      // chart: long enough to pay for the thread).
      solved.resize(n_, 2);
      run_both([&]() { solved.col(0) = solver_.solve(rhs.col(0)); },
               [&]() { solved.col(1) = solver_.solve(rhs.col(1)); });
    } else if (factorized_) {
      solved = solver_.solve(rhs);
    } else {
      // An inexact solve from zero still descends (see solve_cg); the line search does the rest.
      solved.setZero(n_, 2);
      detail::solve_cg(a_rows_, *multigrid_, rhs, solved, kDirectionTolerance, kDirectionIterations);
    }
    Eigen::VectorXd out(gradient.size());
    for (int k = 0; k < n_; ++k) out.segment<2>(2 * k) = solved.row(k).transpose();
    return out;
  }

 private:
  // From this many unknowns the factorization's two solves run one on each core.
  static constexpr int kParallelSolve = 8000;
  // Conjugate gradients (from detail::kMultigridUnknowns variables) stop early: any iterate is a
  // descent direction.
  static constexpr double kDirectionTolerance = 1e-2;
  static constexpr int kDirectionIterations = 30;

  void use_factorization() {
    multigrid_.reset();
    solver_.analyzePattern(a_);
    factorized_ = true;
  }

  const Problem& problem_;
  int n_;
  Eigen::SparseMatrix<double> a_;
  detail::RowMatrix a_rows_;  // a copy of a_ for the multigrid and the conjugate gradients
  std::vector<int> slot_, diagonal_;
  bool factorized_ = false;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver_;
  std::unique_ptr<detail::Multigrid> multigrid_;
};

// The triangles with their rest shapes; a scaffold's weights scale their areas (`real`: weight
// at least 1/2). real_area: the unweighted 3D area of the real ones, which sets the scale.
std::vector<Triangle> rest_triangles(const TriMesh& mesh, const Scaffold& scaffold, double& real_area) {
  real_area = 0;
  std::vector<Triangle> tris;
  tris.reserve(mesh.num_faces());
  for (int f = 0; f < mesh.num_faces(); ++f) {
    Triangle t;
    for (int k = 0; k < 3; ++k) t.v[k] = mesh.triangles(f, k);
    const detail::RestFrame frame = detail::rest_frame(mesh.positions.row(t.v[0]), mesh.positions.row(t.v[1]),
                                                       mesh.positions.row(t.v[2]));
    t.area = frame.area;  // 0 for a flat triangle: no shape to preserve, but it must not flip
    t.inverse_rest = frame.inverse;
    const double weight = scaffold.face_weight.empty() ? 1.0 : scaffold.face_weight[f];
    t.real = weight >= 0.5;
    if (t.real) real_area += t.area;
    t.area *= weight;
    tris.push_back(t);
  }
  return tris;
}

// The variables, with periodic copies tied to their originals (the shifts come with the scale,
// from the uv); the shared translation, if any, is the last variable.
Variables tied_variables(int nv, const std::vector<PeriodicPair>& periodic, const Scaffold& scaffold,
                         bool free_offset, int& translation) {
  Variables vars;
  vars.slot.assign(nv, -1);
  vars.extra.assign(nv, -1);
  vars.shift.assign(nv, Eigen::Vector2d::Zero());
  vars.is_copy.assign(nv, 0);
  for (const auto& p : periodic) vars.is_copy[p.copy] = 1;
  for (int v = 0; v < nv; ++v)
    if (!vars.is_copy[v] && !(scaffold.fixed.size() && scaffold.fixed[v])) vars.slot[v] = vars.count++;
  translation = free_offset && !periodic.empty() ? vars.count++ : -1;
  for (const auto& p : periodic) {
    vars.slot[p.copy] = vars.slot[p.original];
    if (translation >= 0) vars.extra[p.copy] = translation;
  }
  return vars;
}

}  // namespace

// The proxy refers to the problem: the two live together, in place. One relaxation uses it up
// (the proxy keeps its factorization's state) and releases both.
struct RelaxSetup {
  bool used = false;
  int num_vertices = 0;
  Problem problem;
  double real_area = 0;
  int translation = -1;
  std::unique_ptr<Proxy> proxy;
};

std::shared_ptr<RelaxSetup> prepare_relax(const TriMesh& mesh) {
  auto setup = std::make_shared<RelaxSetup>();
  setup->num_vertices = mesh.num_vertices();
  setup->problem.tris = rest_triangles(mesh, {}, setup->real_area);
  setup->problem.vars = tied_variables(mesh.num_vertices(), {}, {}, false, setup->translation);
  if (!setup->problem.tris.empty()) setup->proxy = std::make_unique<Proxy>(setup->problem);
  return setup;
}

double relax_energy(const TriMesh& mesh, const UVs& uv) {
  if (uv.rows() != mesh.num_vertices()) throw InvalidInputError("relax_energy: expected one uv per vertex");
  double area_3d = 0;
  const std::vector<Triangle> tris = rest_triangles(mesh, {}, area_3d);
  // At scale s the energy of a triangle is |sJ|^2 + |sJ|^2 / (s^2 det J)^2: the two sums apart.
  double area_uv = 0, stretch = 0, shrink = 0;
  for (const Triangle& t : tris) {
    const Eigen::Matrix2d e = edge_matrix(uv, t);
    const double twice = e.determinant();
    if (!(twice > 0)) return std::numeric_limits<double>::infinity();
    area_uv += 0.5 * twice;
    if (!(t.area > 0)) continue;
    const Eigen::Matrix2d j = e * t.inverse_rest;
    const double n2 = j.squaredNorm(), d = j.determinant();
    stretch += t.area * n2;
    shrink += t.area * n2 / (d * d);
  }
  if (!(area_3d > 0)) return std::numeric_limits<double>::infinity();
  const double s2 = area_3d / area_uv;
  return (s2 * stretch + shrink / s2) / area_3d;
}

// Everything a relaxation carries from one step to the next, so that it can stop and go on.
struct Relaxation::State {
  Triangles triangles;        // the chart's, for the exact injectivity checks
  std::vector<int> boundary;
  RelaxOptions options;
  std::shared_ptr<RelaxSetup> setup;
  std::unique_ptr<detail::BoundaryBarrier> barrier;  // the problem points at it
  double area_3d = 0, scale = 1;
  UVs initial;  // the start, the map if nothing better is found
  Eigen::VectorXd x, checkpoint, gradient;
  double e = 0, e_real = 0;
  bool improved = false;
  int since_check = 0;    // accepted steps since the last exact check
  int stale = 0;          // steps since the proxy was refactorized
  bool fresh = false;     // this step uses a proxy refactorized at x
  double fresh_real = 0;  // the chart's own energy after the previous fresh step
  int it = 0;
  bool finished = false;
  RelaxResult result;     // its flags and energy_before; uv and the rest are filled per run
  // The proxy's factors and the problem (which points at the barrier) go as soon as the
  // relaxation is finished, not when the last holder of the setup lets it go.
  void use_up() {
    finished = true;
    setup->proxy.reset();
    setup->problem = Problem{};
    barrier.reset();
  }
};

Relaxation::Relaxation(const TriMesh& mesh, const UVs& uv0, const std::vector<int>& boundary,
                       const std::vector<PeriodicPair>& periodic, const RelaxOptions& options, const Scaffold& scaffold,
                       bool free_offset, std::shared_ptr<RelaxSetup> setup)
    : state_(std::make_unique<State>()) {
  State& s = *state_;
  const int nv = mesh.num_vertices();
  if (uv0.rows() != nv) throw InvalidInputError("relax_chart: expected one uv per vertex");
  if (options.max_iterations < 0 || options.check_every < 1 || options.refresh_every < 1 || !(options.tolerance >= 0))
    throw InvalidInputError("relax_chart: max_iterations must be >= 0, check_every and refresh_every >= 1, tolerance >= 0");
  if (!(options.max_start_energy > 0))
    throw InvalidInputError("relax_chart: max_start_energy must be > 0 (got " + std::to_string(options.max_start_energy) +
                            "); infinity relaxes every start");
  {
    // A copy follows its original, so an original may be neither a copy itself nor fixed.
    std::vector<char> copy(nv, 0);
    for (const auto& p : periodic) {
      if (p.copy < 0 || p.copy >= nv || p.original < 0 || p.original >= nv || p.copy == p.original)
        throw InvalidInputError("relax_chart: periodic pair (" + std::to_string(p.original) + ", " +
                                std::to_string(p.copy) + ") out of range");
      if (copy[p.copy]++) throw InvalidInputError("relax_chart: vertex " + std::to_string(p.copy) + " is a copy twice");
    }
    for (const auto& p : periodic)
      if (copy[p.original] || (scaffold.fixed.size() && scaffold.fixed[p.original]))
        throw InvalidInputError("relax_chart: periodic original " + std::to_string(p.original) +
                                " is itself a copy or fixed");
  }
  for (int v : boundary)
    if (v < 0 || v >= nv) throw InvalidInputError("relax_chart: boundary vertex " + std::to_string(v) + " out of range");
  if (setup) {
    if (setup->used) throw InvalidInputError("relax_chart: a prepared setup serves one relaxation");
    if (setup->num_vertices != nv || !periodic.empty() || !scaffold.fixed.empty() || !scaffold.face_weight.empty())
      throw InvalidInputError("relax_chart: a prepared setup is for a mesh of " + std::to_string(setup->num_vertices) +
                              " vertices without periodic pairs or scaffold");
  } else {
    setup = std::make_shared<RelaxSetup>();
    setup->num_vertices = nv;
    setup->problem.tris = rest_triangles(mesh, scaffold, setup->real_area);
    setup->problem.vars = tied_variables(nv, periodic, scaffold, free_offset, setup->translation);
  }
  setup->used = true;
  s.setup = setup;
  s.options = options;
  s.triangles = mesh.triangles;
  s.boundary = boundary;
  Problem& problem = setup->problem;
  // The chart's own triangles set the scale.
  s.area_3d = setup->real_area;
  double area_uv = 0;
  for (const Triangle& t : problem.tris)
    if (t.real) area_uv += 0.5 * edge_matrix(uv0, t).determinant();
  s.initial = uv0;
  s.result.uv = uv0;
  s.result.kept_initial = true;
  if (problem.tris.empty() || !(area_uv > 0) || !(s.area_3d > 0)) {
    s.use_up();
    return;
  }

  // Fixed vertices sit at their scaled uv, copies at their originals' plus the scaled offset
  // (or the shared translation).
  Variables& vars = problem.vars;
  const int translation = setup->translation;
  s.scale = std::sqrt(s.area_3d / area_uv);
  for (int v = 0; v < nv; ++v)
    if (vars.slot[v] < 0 && !vars.is_copy[v]) vars.shift[v] = s.scale * uv0.row(v).transpose();
  if (translation < 0)
    for (const auto& p : periodic) vars.shift[p.copy] = s.scale * p.offset;
  s.x.resize(2 * vars.count);
  for (int v = 0; v < nv; ++v)
    if (vars.slot[v] >= 0 && !vars.is_copy[v]) s.x.segment<2>(2 * vars.slot[v]) = s.scale * uv0.row(v).transpose();
  if (translation >= 0) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& p : periodic) mean += p.offset;
    s.x.segment<2>(2 * translation) = s.scale * mean / static_cast<double>(periodic.size());
  }

  // Without virtual triangles the boundary barrier keeps the boundary off itself. It acts within a
  // tenth of an edge's 3D length, weighted like the energy of a triangle on a mean edge.
  if (scaffold.face_weight.empty() && boundary.size() >= 4) {
    std::vector<double> reach(boundary.size());
    double mean_length = 0;
    for (size_t i = 0; i < boundary.size(); ++i) {
      const double length = (mesh.positions.row(boundary[(i + 1) % boundary.size()]) - mesh.positions.row(boundary[i])).norm();
      reach[i] = 0.1 * length;
      mean_length += length / static_cast<double>(boundary.size());
    }
    s.barrier = std::make_unique<detail::BoundaryBarrier>(boundary, std::move(reach), mean_length * mean_length);
    problem.barrier = s.barrier.get();
  }

  s.e = problem.evaluate(s.x, &s.e_real, nullptr);
  s.result.energy_before = s.e_real / s.area_3d;
  if (!std::isfinite(s.e)) {
    s.use_up();
    return;
  }
  if (s.result.energy_before > options.max_start_energy) {
    s.result.out_of_reach = true;
    s.use_up();
    return;
  }
  s.checkpoint = s.x;
  if (!setup->proxy) setup->proxy = std::make_unique<Proxy>(problem);
}

Relaxation::~Relaxation() = default;
Relaxation::Relaxation(Relaxation&&) noexcept = default;
Relaxation& Relaxation::operator=(Relaxation&&) noexcept = default;

bool Relaxation::finished() const { return state_->finished; }

RelaxResult Relaxation::run(double tolerance) {
  State& s = *state_;
  if (!s.finished) {
    const RelaxOptions& options = s.options;
    const double tol = std::max(tolerance, options.tolerance);
    Problem& problem = s.setup->problem;
    Proxy& proxy = *s.setup->proxy;
    Eigen::VectorXd& x = s.x;
    bool paused = false, finishing = true;  // finishing: the loop ended for good, not by a pause
    for (; s.it < options.max_iterations; ++s.it) {
      if (s.stale == 0 || s.stale >= options.refresh_every) {
        if (!proxy.refresh(x)) break;
        s.stale = 0;
        s.fresh = true;
      }
      ++s.stale;
      problem.evaluate(x, nullptr, &s.gradient);
      const Eigen::VectorXd d = proxy.direction(s.gradient);
      const double slope = s.gradient.dot(d);
      double e_new = s.e, e_real_new = s.e_real;
      Eigen::VectorXd x_new;
      bool accepted = false;
      if (slope < 0) {
        // Backtracking from the largest safe step, with Armijo's sufficient decrease.
        double step = problem.max_step(x, d);
        for (int tries = 0; tries < 30 && step > 0; ++tries, step *= 0.5) {
          x_new = x + step * d;
          e_new = problem.evaluate(x_new, &e_real_new, nullptr);
          if (std::isfinite(e_new) && e_new <= s.e + 1e-4 * step * slope && e_new < s.e) {
            accepted = true;
            break;
          }
        }
      }
      if (!accepted) {
        // No descent with this proxy: refactorize it at x, or stop if it was fresh already.
        if (s.fresh) break;
        s.stale = 0;
        continue;
      }
      const double decrease = (s.e - e_new) / s.e;
      bool converged = false;
      if (s.fresh) {
        // Inside a scaffold the virtual triangles may keep creeping long after the chart itself
        // has settled: either settling counts. At a looser tolerance than the relaxation's own
        // this is a pause: the next run goes on as if it had not stopped.
        auto settled = [&](double t) {
          return decrease < t || (s.fresh_real > 0 && std::abs(s.fresh_real - e_real_new) < t * e_real_new);
        };
        converged = settled(options.tolerance);
        paused = !converged && settled(tol);
        s.fresh_real = e_real_new;
      } else if (decrease < 10 * options.tolerance) {
        // Slow progress on a stale proxy means the proxy is stale, not converged. (At 3 times the
        // tolerance the 590k torus's coarse chart was refactorized 3 times in 9 steps instead of
        // 5 in 10, and the mean L2 over tests/data came out a little lower, but the noisy
        // subdivided fertility as one chart went from 1.43 to 1.57.)
        s.stale = 0;
      }
      s.fresh = false;
      x = std::move(x_new);
      s.e = e_new;
      s.e_real = e_real_new;
      if (++s.since_check >= options.check_every) {
        s.since_check = 0;
        if (!check_injective(s.triangles, problem.expand(x), s.boundary).injective()) {
          // The boundary ran into itself since the last checkpoint (inexact arithmetic beat the
          // barrier, or a scaffold without one): keep the farthest overlap-free point on the way
          // there, then stop.
          double lo = 0, hi = 1;
          for (int b = 0; b < 8; ++b) {
            const double mid = 0.5 * (lo + hi);
            const Eigen::VectorXd trial = s.checkpoint + mid * (x - s.checkpoint);
            if (check_injective(s.triangles, problem.expand(trial), s.boundary).injective()) lo = mid;
            else hi = mid;
          }
          // The energy is not convex along the way: the point is kept only if it is lower.
          const Eigen::VectorXd farthest = s.checkpoint + lo * (x - s.checkpoint);
          if (lo > 0 && problem.evaluate(farthest, nullptr, nullptr) < problem.evaluate(s.checkpoint, nullptr, nullptr)) {
            s.checkpoint = farthest;
            s.improved = true;
          }
          x = s.checkpoint;
          s.result.stopped_by_overlap = true;
          break;
        }
        s.checkpoint = x;
        s.improved = true;
      }
      if (converged) {
        ++s.it;
        break;
      }
      if (paused) {
        ++s.it;
        finishing = false;
        break;
      }
    }
    // The map so far: x if it is injective, else the last checkpoint. A pause leaves the state
    // as it was, so that the next run takes the steps an uninterrupted one would have.
    Eigen::VectorXd kept = s.checkpoint;
    bool improved = s.improved;
    if ((s.checkpoint - x).squaredNorm() > 0) {
      if (check_injective(s.triangles, problem.expand(x), s.boundary).injective()) {
        kept = x;
        improved = true;
      } else if (finishing) {
        s.result.stopped_by_overlap = true;
      }
    }
    s.result.iterations = s.it;
    s.result.uv = s.initial;
    s.result.kept_initial = true;
    s.result.scale = 1;
    s.result.energy_after = 0;
    if (improved) {
      s.result.uv = problem.expand(kept);
      s.result.scale = s.scale;
      double real_after = 0;
      problem.evaluate(kept, &real_after, nullptr);
      s.result.energy_after = real_after / s.area_3d;
      s.result.kept_initial = false;
    }
    if (finishing) s.use_up();
  }
  return s.result;
}

RelaxResult relax_chart(const TriMesh& mesh, const UVs& uv, const std::vector<int>& boundary,
                        const std::vector<PeriodicPair>& periodic, const RelaxOptions& options,
                        const Scaffold& scaffold, bool free_offset, std::shared_ptr<RelaxSetup> setup) {
  Relaxation relaxation(mesh, uv, boundary, periodic, options, scaffold, free_offset, std::move(setup));
  return relaxation.run(options.tolerance);
}

}  // namespace paragraph::param
