#include "boundary_barrier.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "box_pairs.h"

namespace paragraph::param::detail {
namespace {

using V2 = Eigen::Vector2d;

V2 row(const UVs& uv, int v) { return V2(uv(v, 0), uv(v, 1)); }

double cross(const V2& a, const V2& b) { return a.x() * b.y() - a.y() * b.x(); }

// The roots of c0 + c1 t + c2 t^2 in (0, limit], ascending (at most two; count returned).
int roots_in(double c0, double c1, double c2, double limit, double out[2]) {
  int n = 0;
  auto consider = [&](double t) {
    if (t > 0 && t <= limit) out[n++] = t;
  };
  const double scale = std::max({std::abs(c0), std::abs(c1), std::abs(c2)});
  if (!(scale > 0)) return 0;
  if (std::abs(c2) <= 1e-14 * scale) {
    if (c1 != 0) consider(-c0 / c1);
    return n;
  }
  const double disc = c1 * c1 - 4 * c2 * c0;
  if (disc < 0) return 0;
  // The numerically stable pair of roots.
  const double q = -0.5 * (c1 + std::copysign(std::sqrt(disc), c1));
  consider(q / c2);
  if (q != 0) consider(c0 / q);
  if (n == 2 && out[1] < out[0]) std::swap(out[0], out[1]);
  return n;
}

}  // namespace

BoundaryBarrier::BoundaryBarrier(std::vector<int> loop, std::vector<double> reach, double weight)
    : loop_(std::move(loop)), reach_(std::move(reach)), weight_(weight) {}

double BoundaryBarrier::energy(const UVs& uv, UVs* gradient) const {
  const int n = static_cast<int>(loop_.size());
  if (empty()) return 0;
  std::vector<Box> boxes(n);
  for (int i = 0; i < n; ++i) {
    const V2 a = row(uv, loop_[i]), b = row(uv, loop_[(i + 1) % n]);
    const double r = reach_[i];
    boxes[i] = {std::min(a.x(), b.x()) - r, std::min(a.y(), b.y()) - r, std::max(a.x(), b.x()) + r,
                std::max(a.y(), b.y()) + r};
  }
  double total = 0;
  // Vertex loop[i] (the start of edge i) against edge j not incident to it: the same pairs as
  // the contact test, or steps would creep towards a contact that nothing repels.
  auto pair = [&](int i, int j) {
    if (i == j || (j + 1) % n == i) return;
    const double r = reach_[j];
    const int pv = loop_[i], av = loop_[j], bv = loop_[(j + 1) % n];
    const V2 p = row(uv, pv);
    // Outside edge j's box, grown by its reach, the vertex is farther than that from the edge:
    // most pairs of overlapping boxes end here, before the projection.
    const Box& box = boxes[j];
    if (p.x() < box.x0 || p.x() > box.x1 || p.y() < box.y0 || p.y() > box.y1) return;
    const V2 a = row(uv, av), b = row(uv, bv);
    const V2 ab = b - a;
    const double len2 = ab.squaredNorm();
    const double s = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    const V2 q = a + s * ab;
    const double d = (p - q).norm();
    if (d >= r) return;
    if (!(d > 0)) {
      total = std::numeric_limits<double>::infinity();
      return;
    }
    const double k = r / d - 1;
    total += weight_ * k * k;
    if (gradient) {
      // d(d)/dp = n, d(d)/da = -(1 - s) n, d(d)/db = -s n (s is stationary or clamped).
      const V2 normal = (p - q) / d;
      const double de_dd = weight_ * 2 * k * (-r / (d * d));
      gradient->row(pv) += (de_dd * normal).transpose();
      gradient->row(av) -= ((1 - s) * de_dd * normal).transpose();
      gradient->row(bv) -= (s * de_dd * normal).transpose();
    }
  };
  for_each_overlapping_pair(boxes, [&](int i, int j) {
    pair(i, j);
    pair(j, i);
    return !std::isfinite(total);
  });
  return total;
}

double BoundaryBarrier::first_contact(const UVs& uv, const UVs& du, double limit) const {
  const int n = static_cast<int>(loop_.size());
  if (empty() || !(limit > 0)) return limit;
  std::vector<Box> boxes(n);  // each edge swept over [0, limit]
  for (int i = 0; i < n; ++i) {
    const int a = loop_[i], b = loop_[(i + 1) % n];
    const V2 pts[4] = {row(uv, a), row(uv, b), row(uv, a) + limit * row(du, a), row(uv, b) + limit * row(du, b)};
    Box box{pts[0].x(), pts[0].y(), pts[0].x(), pts[0].y()};
    for (const V2& p : pts) {
      box.x0 = std::min(box.x0, p.x());
      box.y0 = std::min(box.y0, p.y());
      box.x1 = std::max(box.x1, p.x());
      box.y1 = std::max(box.y1, p.y());
    }
    boxes[i] = box;
  }
  double best = limit;
  // Vertex loop[i] crossing the line of edge j: orient(a(t), b(t), p(t)) = 0, quadratic in t;
  // a contact if p(t) then lies on the segment.
  auto pair = [&](int i, int j) {
    if (i == j || (j + 1) % n == i) return;
    const int pv = loop_[i], av = loop_[j], bv = loop_[(j + 1) % n];
    const V2 p = row(uv, pv), dp = row(du, pv);
    // A contact puts the vertex on edge j, inside the edge's swept box: a vertex whose path
    // misses that box has none.
    const V2 q = p + limit * dp;
    const Box& box = boxes[j];
    if (std::max(p.x(), q.x()) < box.x0 || std::min(p.x(), q.x()) > box.x1 || std::max(p.y(), q.y()) < box.y0 ||
        std::min(p.y(), q.y()) > box.y1)
      return;
    const V2 a = row(uv, av), b = row(uv, bv);
    const V2 da = row(du, av), db = row(du, bv);
    const V2 e0 = b - a, e1 = db - da, f0 = p - a, f1 = dp - da;
    const double c0 = cross(e0, f0), c1 = cross(e0, f1) + cross(e1, f0), c2 = cross(e1, f1);
    // The vertex may cross the edge's line outside the segment first and then inside it (a
    // turning edge): every root counts, the earliest inside the segment is the contact.
    double roots[2];
    const int count = roots_in(c0, c1, c2, best, roots);
    for (int k = 0; k < count; ++k) {
      const double t = roots[k];
      const V2 at = a + t * da, bt = b + t * db, pt = p + t * dp;
      const V2 e = bt - at;
      const double len2 = e.squaredNorm();
      const double s = len2 > 0 ? (pt - at).dot(e) / len2 : 0.0;
      if (s >= -1e-9 && s <= 1 + 1e-9) {
        best = std::min(best, t);
        break;
      }
    }
  };
  for_each_overlapping_pair(boxes, [&](int i, int j) {
    pair(i, j);
    pair(j, i);
    return false;
  });
  return best;
}

}  // namespace paragraph::param::detail
