#include "coarsen.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>

#include <Eigen/Dense>

#include "chart_detail.h"
#include "paragraph/parallel.h"
#include "symmetric_dirichlet.h"

namespace paragraph::param::detail {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// 4 sqrt(3) area / sum of squared edge lengths: 1 for an equilateral triangle, 0 for a flat one.
double shape_quality(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const double edges = (b - a).squaredNorm() + (c - b).squaredNorm() + (a - c).squaredNorm();
  return edges > 0 ? 2 * std::sqrt(3.0) * (b - a).cross(c - a).norm() / edges : 0;
}

// One triangle of a vertex's star as a function of that vertex's uv p: its Jacobian is
// J(p) = p g^T + c (the other two corners held), and det J(p) = slope . p + det c.
struct StarTerm {
  double area = 0;
  Eigen::Vector2d g;
  Eigen::Matrix2d c;
  Eigen::Vector2d slope;
  double det_c = 0;

  double det(const Eigen::Vector2d& p) const { return slope.dot(p) + det_c; }
};

// The triangles around each vertex as collapses change them, each star in its order: up to
// kInline in a block of the vertex's own in one array, a larger star in a vector of its own.
// Most stars never leave their block, so a chart's stars take a handful of allocations, not one
// per vertex, and lie in the order of the vertices. Stars of different vertices may change on
// two threads at once.
class Stars {
 public:
  static constexpr int kInline = 10;
  struct Span {
    const int *first, *last;
    const int* begin() const { return first; }
    const int* end() const { return last; }
    size_t size() const { return static_cast<size_t>(last - first); }
  };

  // The stars of a triangulation's vertices, each in the order of its triangles (as pushing
  // them one by one would leave them, but without growing a spilled star step by step).
  Stars(int vertices, const Triangles& tris)
      : inline_(static_cast<size_t>(vertices) * kInline), size_(vertices, 0), spilled_(vertices) {
    std::vector<int> count(vertices, 0);
    const int* corner = tris.data();  // row-major: corner k of face f is corner[3f + k]
    const Eigen::Index corners = 3 * tris.rows();
    for (Eigen::Index i = 0; i < corners; ++i) ++count[corner[i]];
    for (int v = 0; v < vertices; ++v)
      if (count[v] > kInline) spilled_[v].resize(count[v]);
    for (Eigen::Index i = 0; i < corners; ++i) {
      const int v = corner[i], f = static_cast<int>(i / 3);
      (count[v] > kInline ? spilled_[v].data() : &inline_[block(v)])[size_[v]++] = f;
    }
  }

  Span operator[](int v) const {
    const int* first = spilled_[v].empty() ? &inline_[block(v)] : spilled_[v].data();
    return {first, first + size_[v]};
  }
  void push_back(int v, int f) {
    if (spilled_[v].empty() && size_[v] == kInline) {
      spilled_[v].assign(&inline_[block(v)], &inline_[block(v)] + kInline);
    }
    if (!spilled_[v].empty()) spilled_[v].push_back(f);
    else inline_[block(v) + size_[v]] = f;
    ++size_[v];
  }
  void erase(int v, int f) {
    int* first = spilled_[v].empty() ? &inline_[block(v)] : spilled_[v].data();
    int* last = first + size_[v];
    int* at = std::find(first, last, f);
    if (at == last) return;
    std::copy(at + 1, last, at);
    --size_[v];
    if (!spilled_[v].empty()) spilled_[v].pop_back();
  }
  void clear(int v) {
    size_[v] = 0;
    std::vector<int>().swap(spilled_[v]);
  }

 private:
  static size_t block(int v) { return static_cast<size_t>(v) * kInline; }
  std::vector<int> inline_, size_;
  std::vector<std::vector<int>> spilled_;
};

FaceFrame face_frame(const TriMesh& chart, int a, int b, int c) {
  const RestFrame rest = rest_frame(point(chart, a), point(chart, b), point(chart, c));
  Eigen::Matrix<double, 3, 2> corner_gradient;
  corner_gradient << -1, -1, 1, 0, 0, 1;
  return {rest.area, corner_gradient * rest.inverse};
}

// The term of face f (corners v, `vertex` at corner k) at the current uv of its other corners.
StarTerm star_term(const FaceFrame& frame, const UVs& uv, const int v[3], int k) {
  StarTerm t;
  t.area = frame.area;
  t.g = frame.g.row(k).transpose();
  t.c.setZero();
  for (int j = 0; j < 3; ++j)
    if (j != k) t.c += uv.row(v[j]).transpose() * frame.g.row(j);
  t.slope = Eigen::Vector2d(t.g(0) * t.c(1, 1) - t.g(1) * t.c(1, 0), t.g(1) * t.c(0, 0) - t.g(0) * t.c(0, 1));
  t.det_c = t.c.determinant();
  return t;
}

// The star of a vertex at its current uv: the term of every face in `faces` (each has the
// vertex at one corner in tris), against the faces' own 3D shapes. frames, if given, holds the
// frames of chart.triangles, taken for a face whose corners in tris are the chart's.
void star_terms(const TriMesh& chart, const Triangles& tris, const UVs& uv, int vertex, const int* faces, int count,
                std::vector<StarTerm>& terms, const std::vector<FaceFrame>* frames = nullptr) {
  terms.clear();
  for (int i = 0; i < count; ++i) {
    const int f = faces[i];
    const int v[3] = {tris(f, 0), tris(f, 1), tris(f, 2)};
    const int k = v[0] == vertex ? 0 : v[1] == vertex ? 1 : 2;
    const bool as_in_chart =
        frames && v[0] == chart.triangles(f, 0) && v[1] == chart.triangles(f, 1) && v[2] == chart.triangles(f, 2);
    terms.push_back(star_term(as_in_chart ? (*frames)[f] : face_frame(chart, v[0], v[1], v[2]), uv, v, k));
  }
}

// Symmetric Dirichlet energy of the star at p (infinity if a triangle is flipped or flat); with
// gradient, also its gradient and the scalar Hessian of SLIM's proxy at p.
double star_energy(const std::vector<StarTerm>& terms, const Eigen::Vector2d& p, Eigen::Vector2d* gradient = nullptr,
                   double* proxy = nullptr) {
  double e = 0;
  if (gradient) gradient->setZero();
  if (proxy) *proxy = 0;
  for (const StarTerm& t : terms) {
    const Eigen::Matrix2d j = p * t.g.transpose() + t.c;
    const double d = j.determinant();
    if (!(d > 0)) return kInf;
    const double n2 = j.squaredNorm(), inv_d2 = 1 / (d * d);
    e += t.area * n2 * (1 + inv_d2);
    if (!gradient) continue;
    *gradient += t.area * symmetric_dirichlet_gradient(j, d) * t.g;
    *proxy += 2 * t.area * slim_weight(j) * t.g.squaredNorm();  // as relax.cpp's proxy
  }
  return e;
}

// A few proxy-Newton steps of one vertex within its star, each no longer than keeps every
// triangle's orientation; p must be feasible and stays so.
void optimize_vertex(const std::vector<StarTerm>& terms, Eigen::Vector2d& p, int iterations) {
  Eigen::Vector2d gradient;
  double h = 0;
  double e = star_energy(terms, p, &gradient, &h);
  for (int it = 0; it < iterations && std::isfinite(e); ++it) {
    if (!(h > 0)) return;
    const Eigen::Vector2d d = -gradient / h;
    const double slope = gradient.dot(d);
    if (!(slope < 0)) return;
    double step = 1;
    for (const StarTerm& t : terms) {
      const double rate = t.slope.dot(d);
      if (rate < 0) step = std::min(step, 0.9 * t.det(p) / -rate);
    }
    bool accepted = false;
    for (int tries = 0; tries < 12 && step > 0; ++tries, step *= 0.5) {
      const Eigen::Vector2d q = p + step * d;
      const double e_new = star_energy(terms, q);
      if (e_new <= e + 1e-4 * step * slope) {
        const bool settled = e - e_new < 1e-4 * e;
        p = q;
        accepted = !settled && it + 1 < iterations;
        // The gradient at the new point only for a next step (on a sweep there is none).
        if (accepted) e = star_energy(terms, p, &gradient, &h);
        break;
      }
    }
    if (!accepted) return;
  }
}

// Where a vertex put back by undoing its collapse into u keeps every triangle of its star
// oriented: at u itself the two triangles it shared with u are flat and all others are as they
// were on the coarser level, so a short step from u into the wedge where the two open up does.
// The centroid of the star's other corners is tried first and kept when it does better.
std::optional<Eigen::Vector2d> place_vertex(const std::vector<StarTerm>& terms, const std::vector<char>& shares_u,
                                            const Eigen::Vector2d& at_u, const Eigen::Vector2d& centroid,
                                            double reach) {
  std::optional<Eigen::Vector2d> best;
  double best_energy = kInf;
  const double centroid_energy = star_energy(terms, centroid);
  if (std::isfinite(centroid_energy)) {
    best = centroid;
    best_energy = centroid_energy;
  }
  Eigen::Vector2d direction = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < terms.size(); ++i)
    if (shares_u[i] && terms[i].slope.norm() > 0) direction += terms[i].slope.normalized();
  if (direction.norm() > 1e-12 && reach > 0) {
    direction.normalize();
    for (double eps = 0.5 * reach, floor = 1e-12 * reach; eps > floor; eps *= 0.5) {
      const Eigen::Vector2d q = at_u + eps * direction;
      const double e = star_energy(terms, q);
      if (std::isfinite(e)) {
        if (e < best_energy) best = q;
        break;
      }
    }
  }
  return best;
}

// The side (0 or 1) of every vertex of the chart against the median, along the chart's longest
// extent, of the vertices that are not `fixed`: two halves of equal work, whatever the order
// of the vertices.
std::vector<char> halves(const TriMesh& chart, const std::vector<char>& fixed) {
  const int nv = chart.num_vertices();
  std::vector<char> side(nv, 0);
  if (nv == 0) return side;
  const Eigen::Vector3d extent = chart.positions.colwise().maxCoeff() - chart.positions.colwise().minCoeff();
  Eigen::Index axis = 0;
  extent.maxCoeff(&axis);
  std::vector<double> coordinate;
  for (int v = 0; v < nv; ++v)
    if (!fixed[v]) coordinate.push_back(chart.positions(v, axis));
  if (coordinate.empty()) return side;
  const auto middle = coordinate.begin() + static_cast<std::ptrdiff_t>(coordinate.size() / 2);
  std::nth_element(coordinate.begin(), middle, coordinate.end());
  for (int v = 0; v < nv; ++v) side[v] = chart.positions(v, axis) >= *middle;
  return side;
}

// marked[v] = 1 for the corners of every triangle (of `faces`, if given) whose corners are not
// all on one side: the vertices with a neighbour in the other half.
void mark_next_to_other_half(const Triangles& tris, const std::vector<char>& side, const std::vector<int>* faces,
                             std::vector<char>& marked) {
  std::fill(marked.begin(), marked.end(), 0);
  auto mark = [&](Eigen::Index f) {
    const int a = tris(f, 0), b = tris(f, 1), c = tris(f, 2);
    if (side[a] != side[b] || side[b] != side[c]) marked[a] = marked[b] = marked[c] = 1;
  };
  if (faces) {
    for (int f : *faces) mark(f);
  } else {
    for (Eigen::Index f = 0; f < tris.rows(); ++f) mark(f);
  }
}

}  // namespace

CoarsenOptions coarsen_options(const ChartOptions& options, int chart_vertices) {
  CoarsenOptions coarsen;
  coarsen.target_vertices = std::max(std::min(chart_vertices / 3, options.coarse_chart_vertices), 100);
  // Fertility subdivided three times as one chart (576k faces, 9,940 held vertices) went from
  // a coarse chart of 29,820 vertices to 20,000 and its relaxation from 0.9 to 0.4 s, at the
  // same stretch (L2 1.029, L-infinity 3.69 -> 3.63). held_multiple 2 would have done that
  // too, but also taken bob s3's coarse chart (6,684 held) from 20,052 vertices to the target,
  // 15,000, where its L-infinity came out 3.44 instead of 2.21.
  coarsen.held_limit = coarsen.target_vertices + coarsen.target_vertices / 3;
  return coarsen;
}

CoarseChart coarsen_chart(const TriMesh& chart, const std::vector<char>& keep, const CoarsenOptions& options,
                          const UVs* uv) {
  const int nv = chart.num_vertices(), nf = chart.num_faces();
  CoarseChart out;
  out.triangles = chart.triangles;
  out.alive.assign(nf, 1);
  Triangles& tris = out.triangles;
  // The vertices next to a kept one stay too: the triangles on the boundary keep their shape,
  // so a flattening of the coarse chart has the fine chart's boundary corners to work with.
  std::vector<char> held(keep.begin(), keep.end());
  // The two threads take the two halves of the chart on either side of the median of its
  // longest extent (see below). The stars are built here while the other core finds the held
  // vertices and the halves (about 20 and 17 ms on the 590k-face torus).
  std::optional<Stars> stars;
  std::vector<char> side;
  run_both([&]() { stars.emplace(nv, tris); },
           [&]() {
             for (int f = 0; f < nf; ++f)
               for (int k = 0; k < 3; ++k)
                 if (keep[tris(f, k)])
                   for (int j = 0; j < 3; ++j) held[tris(f, j)] = 1;
             side = halves(chart, held);
           });
  Stars& star = *stars;
  const long long held_count = std::count(held.begin(), held.end(), 1);
  long long for_held = options.held_multiple * held_count;
  if (options.held_limit > 0 && for_held > options.held_limit)
    for_held = std::max<long long>(options.held_limit, options.held_multiple_beyond * held_count);
  const int target = static_cast<int>(std::max<long long>(options.target_vertices, for_held));
  std::vector<char> removed(nv, 0);
  std::vector<int> touched(nv, -1);
  int remaining = nv;
  // Per-thread scratch: a candidate's ring and its neighbours by edge length, and stamps for
  // marking vertices without clearing.
  struct Scratch {
    std::vector<int> mark, seen, ring;
    int stamp = 0, seen_stamp = 0;
    std::vector<std::pair<double, int>> by_length;
  };
  Scratch scratch[2];
  for (Scratch& s : scratch) {
    s.mark.assign(nv, -1);
    s.seen.assign(nv, -1);
  }

  auto contains = [&](int f, int v) { return tris(f, 0) == v || tris(f, 1) == v || tris(f, 2) == v; };
  auto neighbours = [&](int v, Scratch& s) {
    s.ring.clear();
    ++s.seen_stamp;
    for (int f : star[v])
      for (int k = 0; k < 3; ++k) {
        const int w = tris(f, k);
        if (w != v && s.seen[w] != s.seen_stamp) {
          s.seen[w] = s.seen_stamp;
          s.ring.push_back(w);
        }
      }
  };
  // Topology: v is interior (its star a closed fan: as many neighbours as triangles), and u
  // and v share only the two vertices across their edge (the link condition, sufficient for an
  // interior edge). Since no neighbour of a kept vertex goes, u is never kept either, and no
  // new edge can join two kept vertices (an edge across the chart, triangles with all corners
  // on the boundary, on which a flattening has nothing to bend). Shape: no triangle of v's
  // star turns over or degenerates in 3D. s.ring holds v's neighbours.
  auto allowed = [&](int v, int u, Scratch& s) {
    if (s.ring.size() != star[v].size()) return false;
    ++s.stamp;
    for (int f : star[u])
      for (int k = 0; k < 3; ++k) s.mark[tris(f, k)] = s.stamp;
    int common = 0, shared_faces = 0;
    for (int w : s.ring)
      if (w != u && s.mark[w] == s.stamp) ++common;
    for (int f : star[v]) shared_faces += contains(f, u);
    if (common != 2 || shared_faces != 2) return false;
    for (int f : star[v]) {
      if (contains(f, u)) continue;
      Eigen::Vector3d before[3], after[3];
      for (int k = 0; k < 3; ++k) {
        before[k] = point(chart, tris(f, k));
        after[k] = point(chart, tris(f, k) == v ? u : tris(f, k));
      }
      const Eigen::Vector3d n0 = (before[1] - before[0]).cross(before[2] - before[0]);
      const Eigen::Vector3d n1 = (after[1] - after[0]).cross(after[2] - after[0]);
      if (!(n0.dot(n1) > options.min_normal_cosine * n0.norm() * n1.norm())) return false;
      const double q = shape_quality(after[0], after[1], after[2]);
      if (q < options.min_quality && q < shape_quality(before[0], before[1], before[2])) return false;
      if (uv) {
        Eigen::Vector2d corner[3];
        for (int k = 0; k < 3; ++k) corner[k] = uv->row(tris(f, k) == v ? u : tris(f, k)).transpose();
        const Eigen::Vector2d e1 = corner[1] - corner[0], e2 = corner[2] - corner[0];
        const double twice_area = e1.x() * e2.y() - e1.y() * e2.x();
        if (!(twice_area > 1e-10 * (e1.squaredNorm() + e2.squaredNorm()))) return false;
      }
    }
    return true;
  };
  // The nearest neighbour v may collapse into, or -1; reads the chart, writes only s.
  auto nearest_allowed = [&](int v, Scratch& s) {
    neighbours(v, s);
    s.by_length.clear();
    for (int u : s.ring) s.by_length.emplace_back((point(chart, u) - point(chart, v)).squaredNorm(), u);
    std::sort(s.by_length.begin(), s.by_length.end());
    for (const auto& [l, u] : s.by_length)
      if (allowed(v, u, s)) return u;
    return -1;
  };
  // A round's collapses, on one thread: corners are numbered within the record until merged.
  struct Record {
    std::vector<CoarseChart::Collapse> collapses;
    std::vector<int> corners;
  };
  auto collapse = [&](int v, int u, Record& record) {
    CoarseChart::Collapse c;
    c.v = v;
    c.u = u;
    c.begin = static_cast<int>(record.corners.size());
    for (int f : star[v]) {
      const int k = tris(f, 0) == v ? 0 : tris(f, 1) == v ? 1 : 2;
      record.corners.push_back(3 * f + k);
      if (contains(f, u)) {
        out.alive[f] = 0;
        for (int j = 0; j < 3; ++j) {
          const int w = tris(f, j);
          if (w == v) continue;
          star.erase(w, f);
        }
      } else {
        tris(f, k) = u;
        star.push_back(u, f);
      }
    }
    c.end = static_cast<int>(record.corners.size());
    record.collapses.push_back(c);
    star.clear(v);
    removed[v] = 1;
  };
  // Greedy collapses over candidates (in their order), at most `limit`: a candidate next to a
  // vertex collapsed in this round waits for the next one, so the round's stars are disjoint.
  auto collapse_greedily = [&](const std::vector<int>& candidates, int round, long long limit, Scratch& s,
                               Record& record) {
    for (int v : candidates) {
      if (static_cast<long long>(record.collapses.size()) >= limit) break;
      if (touched[v] == round) continue;
      const int u = nearest_allowed(v, s);
      if (u < 0) continue;
      for (int w : s.ring) touched[w] = round;
      collapse(v, u, record);
    }
  };
  auto merge = [&](Record& record) {
    const int base = static_cast<int>(out.corners.size());
    for (CoarseChart::Collapse c : record.collapses) {
      c.begin += base;
      c.end += base;
      out.collapses.push_back(c);
    }
    out.corners.insert(out.corners.end(), record.corners.begin(), record.corners.end());
    remaining -= static_cast<int>(record.collapses.size());
    record.collapses.clear();
    record.corners.clear();
  };

  // A collapse reads the stars of its vertex's neighbours and writes the stars of its vertex's
  // neighbours, so a candidate whose two rings lie in its half never meets the other thread;
  // the few within two rings of the other half are collapsed after, on one.
  // The triangles still alive and the vertices that may still go, in index order: later rounds
  // pass over what is left, not over the whole chart.
  std::vector<int> live_faces(nf), live_vertices;
  std::iota(live_faces.begin(), live_faces.end(), 0);
  for (int v = 0; v < nv; ++v)
    if (!held[v]) live_vertices.push_back(v);
  std::vector<char> near_seam(nv), within_two(nv);
  auto mark_seam = [&]() {
    mark_next_to_other_half(tris, side, &live_faces, near_seam);
    std::fill(within_two.begin(), within_two.end(), 0);
    for (int f : live_faces)
      if (near_seam[tris(f, 0)] || near_seam[tris(f, 1)] || near_seam[tris(f, 2)])
        within_two[tris(f, 0)] = within_two[tris(f, 1)] = within_two[tris(f, 2)] = 1;
  };

  // Each round visits the candidates shortest edge first, by octaves of squared length and in
  // index order within one (a counting sort: a full sort would scatter the visits over memory
  // for little gain).
  constexpr int kNoBin = std::numeric_limits<int>::min();
  std::vector<int> order, bin_of(nv), bin_start;
  std::vector<int> candidates[3];  // each half's, then those within two rings of the seam
  Record records[3];
  // Room for every collapse and corner up front: growing these by doubling copied them and
  // touched fresh pages again and again (on the 590k-face torus a third of the merging time).
  out.collapses.reserve(nv);
  out.corners.reserve(3 * static_cast<size_t>(nf));
  for (Record& record : records) {
    record.collapses.reserve(nv / 2);
    record.corners.reserve(3 * static_cast<size_t>(nf) / 2);
  }
  out.rounds.push_back(0);
  auto octave = [](double squared_length) {
    return squared_length > 0 && std::isfinite(squared_length) ? std::ilogb(squared_length) : -1100;
  };
  for (int round = 0; remaining > target; ++round) {
    if (round == 0) {
      // Every edge once (a star would visit each of its edges twice, and each edge has two
      // stars), the triangles in halves, each half with its own minima.
      std::vector<double> shortest[2] = {std::vector<double>(nv, kInf), std::vector<double>(nv, kInf)};
      for_each_in_halves(0, nf, [&](int f, int half) {
        std::vector<double>& s = shortest[half];
        for (int k = 0; k < 3; ++k) {
          const int a = tris(f, k), b = tris(f, (k + 1) % 3);
          const double l = (point(chart, b) - point(chart, a)).squaredNorm();
          s[a] = std::min(s[a], l);
          s[b] = std::min(s[b], l);
        }
      });
      for (int v : live_vertices) bin_of[v] = octave(std::min(shortest[0][v], shortest[1][v]));
    } else {
      // Only a star that changed in the last round can have a new shortest edge.
      for_each_in_halves(0, static_cast<int>(live_vertices.size()), [&](int i, int) {
        const int v = live_vertices[i];
        if (touched[v] != round - 1) return;
        double shortest = kInf;
        for (int f : star[v])
          for (int k = 0; k < 3; ++k)
            if (tris(f, k) != v) shortest = std::min(shortest, (point(chart, tris(f, k)) - point(chart, v)).squaredNorm());
        bin_of[v] = octave(shortest);
      });
    }
    int lowest = std::numeric_limits<int>::max(), highest = kNoBin;
    for (int v : live_vertices) {
      lowest = std::min(lowest, bin_of[v]);
      highest = std::max(highest, bin_of[v]);
    }
    if (lowest > highest) break;
    bin_start.assign(highest - lowest + 2, 0);
    for (int v : live_vertices) ++bin_start[bin_of[v] - lowest + 1];
    for (size_t b = 1; b < bin_start.size(); ++b) bin_start[b] += bin_start[b - 1];
    order.resize(bin_start.back());
    for (int v : live_vertices) order[bin_start[bin_of[v] - lowest]++] = v;
    mark_seam();
    for (auto& c : candidates) c.clear();
    for (int v : order) candidates[within_two[v] ? 2 : side[v]].push_back(v);
    const long long budget = remaining - target;
    run_both([&]() { collapse_greedily(candidates[0], round, (budget + 1) / 2, scratch[0], records[0]); },
             [&]() { collapse_greedily(candidates[1], round, budget / 2, scratch[1], records[1]); });
    const long long left = budget - static_cast<long long>(records[0].collapses.size() + records[1].collapses.size());
    collapse_greedily(candidates[2], round, left, scratch[0], records[2]);
    const int collapsed = static_cast<int>(records[0].collapses.size() + records[1].collapses.size() + records[2].collapses.size());
    // The merge writes the record; the compaction reads only the marks the collapses left: one
    // on each core.
    run_both([&]() { for (Record& record : records) merge(record); },
             [&]() {
               live_faces.erase(std::remove_if(live_faces.begin(), live_faces.end(), [&](int f) { return !out.alive[f]; }),
                                live_faces.end());
               live_vertices.erase(
                   std::remove_if(live_vertices.begin(), live_vertices.end(), [&](int v) { return removed[v] != 0; }),
                   live_vertices.end());
             });
    if (collapsed > 0) out.rounds.push_back(static_cast<int>(out.collapses.size()));
    // A round that collapses almost nothing means the shape checks hold the rest.
    if (collapsed == 0 || 100LL * collapsed < static_cast<long long>(order.size())) break;
  }

  out.to_coarse.assign(nv, -1);
  for (int v = 0; v < nv; ++v)
    if (!removed[v]) {
      out.to_coarse[v] = static_cast<int>(out.to_fine.size());
      out.to_fine.push_back(v);
    }
  out.mesh.positions.resize(static_cast<Eigen::Index>(out.to_fine.size()), 3);
  for (size_t i = 0; i < out.to_fine.size(); ++i) out.mesh.positions.row(i) = chart.positions.row(out.to_fine[i]);
  int faces = 0;
  for (int f = 0; f < nf; ++f) faces += out.alive[f];
  out.mesh.triangles.resize(faces, 3);
  for (int f = 0, row = 0; f < nf; ++f)
    if (out.alive[f]) {
      for (int k = 0; k < 3; ++k) out.mesh.triangles(row, k) = out.to_coarse[tris(f, k)];
      ++row;
    }
  return out;
}

UVs interpolate_chart(const TriMesh& chart, const CoarseChart& coarse, const UVs& coarse_uv) {
  UVs uv = UVs::Zero(chart.num_vertices(), 2);
  for (size_t i = 0; i < coarse.to_fine.size(); ++i) uv.row(coarse.to_fine[i]) = coarse_uv.row(static_cast<Eigen::Index>(i));
  Triangles tris = coarse.triangles;
  for (auto c = coarse.collapses.rbegin(); c != coarse.collapses.rend(); ++c) {
    undo_collapse(coarse, *c, tris);
    Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
    for (int i = c->begin; i < c->end; ++i) {
      const int f = coarse.corners[i] / 3;
      for (int j = 0; j < 3; ++j)
        if (tris(f, j) != c->v) centroid += uv.row(tris(f, j)).transpose();
    }
    uv.row(c->v) = (centroid / (2.0 * (c->end - c->begin))).transpose();
  }
  return uv;
}

// Sweeps over the whole chart, each vertex within its full star. The chart is split in two
// halves (as for coarsening): a vertex with no neighbour in the other half moves on its half's
// thread, in index order; the few on the seam between them move after, on one thread. No vertex
// moves while a neighbour does.
SweepPlan plan_sweeps(const TriMesh& chart, const std::vector<char>& keep) {
  const int nv = chart.num_vertices(), nf = chart.num_faces();
  SweepPlan p;
  p.offset.assign(nv + 1, 0);
  p.incident.resize(3 * static_cast<size_t>(nf));
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) ++p.offset[chart.triangles(f, k) + 1];
  for (int v = 0; v < nv; ++v) p.offset[v + 1] += p.offset[v];
  {
    std::vector<int> fill(p.offset.begin(), p.offset.end() - 1);
    for (int f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) p.incident[fill[chart.triangles(f, k)]++] = f;
  }
  p.frames.resize(nf);
  for (int f = 0; f < nf; ++f)
    p.frames[f] = face_frame(chart, chart.triangles(f, 0), chart.triangles(f, 1), chart.triangles(f, 2));
  const std::vector<char> side = halves(chart, keep);
  std::vector<char> on_seam(nv);
  mark_next_to_other_half(chart.triangles, side, nullptr, on_seam);
  for (int v = 0; v < nv; ++v)
    if (!keep[v]) (on_seam[v] ? p.seam : p.own[side[v] ? 1 : 0]).push_back(v);
  return p;
}

std::optional<UVs> prolong_chart(const TriMesh& chart, const std::vector<char>& keep, const CoarseChart& coarse,
                                 const UVs& coarse_uv, int sweeps, const SweepPlan* plan) {
  const int nv = chart.num_vertices();
  UVs uv = UVs::Zero(nv, 2);
  for (size_t i = 0; i < coarse.to_fine.size(); ++i) uv.row(coarse.to_fine[i]) = coarse_uv.row(static_cast<Eigen::Index>(i));
  Triangles tris = coarse.triangles;
  struct Scratch {
    std::vector<int> faces;
    std::vector<char> shares_u;
    std::vector<StarTerm> terms;
  };
  Scratch scratch[2];
  std::atomic<bool> failed{false};
  auto split = [&](int index, int thread) {
    const CoarseChart::Collapse& c = coarse.collapses[index];
    Scratch& mine = scratch[thread];
    mine.faces.clear();
    mine.shares_u.clear();
    undo_collapse(coarse, c, tris);
    Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
    double reach = kInf;
    for (int i = c.begin; i < c.end; ++i) {
      const int f = coarse.corners[i] / 3;
      mine.faces.push_back(f);
      bool with_u = false;
      for (int j = 0; j < 3; ++j) {
        const int w = tris(f, j);
        if (w == c.v) continue;
        with_u |= w == c.u;
        centroid += uv.row(w).transpose();
        if (w != c.u) reach = std::min(reach, (uv.row(w) - uv.row(c.u)).norm());
      }
      mine.shares_u.push_back(with_u);
    }
    centroid /= 2.0 * static_cast<double>(mine.faces.size());
    star_terms(chart, tris, uv, c.v, mine.faces.data(), static_cast<int>(mine.faces.size()), mine.terms,
               plan ? &plan->frames : nullptr);
    const std::optional<Eigen::Vector2d> p =
        place_vertex(mine.terms, mine.shares_u, uv.row(c.u).transpose(), centroid, std::isfinite(reach) ? reach : 0);
    if (!p) {
      failed = true;
      return;
    }
    Eigen::Vector2d q = *p;
    optimize_vertex(mine.terms, q, 4);
    uv.row(c.v) = q.transpose();
  };
  // A round's collapses have disjoint stars (coarsen_chart), so each round is undone on two
  // threads, the rounds in reverse.
  for (size_t r = coarse.rounds.size(); r > 1 && !failed; --r) for_each_in_halves(coarse.rounds[r - 2], coarse.rounds[r - 1], split);
  if (failed) return std::nullopt;

  if (sweeps <= 0) return uv;
  SweepPlan own_plan;
  if (!plan) {
    own_plan = plan_sweeps(chart, keep);
    plan = &own_plan;
  }
  const SweepPlan& p = *plan;
  const std::vector<int>& offset = p.offset;
  const std::vector<int>& incident = p.incident;
  const std::vector<FaceFrame>& frames = p.frames;
  const std::vector<int>(&own)[2] = p.own;
  const std::vector<int>& seam = p.seam;
  // A vertex that a sweep moved by less than 1% of its star's size has settled, and the next
  // sweeps leave it: on the 590k-face torus 97% of the vertices (on a subdivided spot or horse
  // about half), with the same stretch to four digits (on subdivided meshes L-infinity moves
  // either way, as with any change of the sweeps).
  constexpr double kSettled = 0.01;
  std::vector<char> settled(nv, 0);
  auto move = [&](int v, int thread) {
    if (settled[v]) return;
    std::vector<StarTerm>& terms = scratch[thread].terms;
    star_terms(chart, chart.triangles, uv, v, &incident[offset[v]], offset[v + 1] - offset[v], terms, &frames);
    const Eigen::Vector2d before = uv.row(v).transpose();
    Eigen::Vector2d p = before;
    optimize_vertex(terms, p, 1);
    double star_area = 0;
    for (const StarTerm& t : terms) star_area += t.area;
    settled[v] = (p - before).squaredNorm() < kSettled * kSettled * star_area;
    uv.row(v) = p.transpose();
  };
  for (int s = 0; s < sweeps; ++s) {
    run_both([&]() { for (int v : own[0]) move(v, 0); }, [&]() { for (int v : own[1]) move(v, 1); });
    for (int v : seam) move(v, 0);
  }
  return uv;
}

}  // namespace paragraph::param::detail
