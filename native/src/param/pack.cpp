// Packing of charts into the unit square.
//
// 1. Each chart is scaled by sqrt(area_3d / uv area), with the uv area of its triangles when the
//    caller gives it, else the area of the convex hull of its points (exact for the convex disk
//    and square domains, too large for relaxed, non-convex charts). Charts whose ratio is undefined (no
//    points, collinear points, zero 3D area) get the reference scale sqrt(sum area_3d / sum hull
//    area) of the others, or 1.
// 2. With options.rotate, the chart is rotated to the minimum-area bounding rectangle of its
//    hull (rotating calipers; the optimum has a side on a hull edge), then turned so that it is
//    at least as wide as tall.
// 3. The rectangles, padded by a gap g on their right and top, are packed by first-fit
//    decreasing-height shelves, trying several shelf widths and keeping the layout with the
//    smallest enclosing square S(g). The final uniform scale F = (1 - m) / S(g) maps the layout
//    into [m, 1]; the gap becomes F g, so g is iterated until F g >= m.
#include "paragraph/param/pack.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "paragraph/errors.h"

namespace paragraph::param {
namespace {

using V2 = Eigen::Vector2d;

// Counter-clockwise convex hull without collinear points (Andrew's monotone chain, exact turns).
// Points strictly inside the polygon of the extreme points in eight directions cannot be hull
// vertices and are dropped first (Akl and Toussaint), so that a large chart sorts only the few
// near its outline.
std::vector<V2> convex_hull(const UVs& uv) {
  const Eigen::Index n = uv.rows();
  std::vector<V2> p;
  if (n > 0) {
    // Extremes of x, x + y, y, y - x, -x, -x - y, -y, x - y: counter-clockwise around the chart.
    const V2 directions[8] = {{1, 0}, {1, 1}, {0, 1}, {-1, 1}, {-1, 0}, {-1, -1}, {0, -1}, {1, -1}};
    Eigen::Index extreme[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (Eigen::Index i = 1; i < n; ++i)
      for (int d = 0; d < 8; ++d)
        if (directions[d].x() * uv(i, 0) + directions[d].y() * uv(i, 1) >
            directions[d].x() * uv(extreme[d], 0) + directions[d].y() * uv(extreme[d], 1))
          extreme[d] = i;
    std::vector<V2> octagon;
    for (Eigen::Index e : extreme) {
      const V2 q(uv(e, 0), uv(e, 1));
      if (octagon.empty() || (q != octagon.back() && q != octagon.front())) octagon.push_back(q);
    }
    // Each edge's turn test in floating point, with a margin far above its rounding error: a
    // point inside by less than the margin is kept for the exact hull below, so no hull vertex
    // is ever dropped (the exact predicate on every point cost 55 ms on a 296k-vertex chart).
    struct Edge {
      V2 from, along;
    };
    std::vector<Edge> edges;
    for (size_t k = 0; octagon.size() >= 3 && k < octagon.size(); ++k)
      edges.push_back({octagon[k], octagon[(k + 1) % octagon.size()] - octagon[k]});
    auto strictly_inside = [&](const V2& q) {
      if (edges.empty()) return false;
      for (const Edge& e : edges) {
        const V2 d = q - e.from;
        const double l = e.along.x() * d.y(), r = e.along.y() * d.x();
        const double margin = 1e-12 * (std::abs(l) + std::abs(r)) + 1e-300;
        if (!(l - r > margin)) return false;
      }
      return true;
    };
    for (Eigen::Index i = 0; i < n; ++i) {
      const V2 q(uv(i, 0), uv(i, 1));
      if (!strictly_inside(q)) p.push_back(q);
    }
  }
  std::sort(p.begin(), p.end(), [](const V2& a, const V2& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return p;
  std::vector<V2> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && orient2d(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, lower = k + 1; i-- > 0;) {
    while (k >= lower && orient2d(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  h.resize(k - 1);  // the last point repeats the first
  return h;
}

double polygon_area(const std::vector<V2>& h) {
  if (h.size() < 3) return 0;
  double a = 0;
  for (size_t i = 1; i + 1 < h.size(); ++i) {
    const V2 u = h[i] - h[0], v = h[i + 1] - h[0];
    a += u.x() * v.y() - u.y() * v.x();
  }
  return 0.5 * std::abs(a);
}

// Rotation taking the hull to its minimum-area bounding rectangle (rotating calipers).
Eigen::Matrix2d min_area_rotation(const std::vector<V2>& h) {
  Eigen::Matrix2d best = Eigen::Matrix2d::Identity();
  const size_t k = h.size();
  if (k < 2) return best;
  auto rotation_for = [](const V2& e) {
    Eigen::Matrix2d r;
    r << e.x(), e.y(), -e.y(), e.x();  // r * e = (1, 0)
    return r;
  };
  if (k == 2) return rotation_for((h[1] - h[0]).normalized());
  auto dir = [&](size_t i) { return (h[(i + 1) % k] - h[i]).normalized(); };
  V2 e = dir(0), nrm(-e.y(), e.x());
  size_t jmax = 0, jmin = 0, jtop = 0;
  for (size_t j = 1; j < k; ++j) {
    if (h[j].dot(e) > h[jmax].dot(e)) jmax = j;
    if (h[j].dot(e) < h[jmin].dot(e)) jmin = j;
    if (h[j].dot(nrm) > h[jtop].dot(nrm)) jtop = j;
  }
  double best_area = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < k; ++i) {
    e = dir(i);
    nrm = V2(-e.y(), e.x());
    // Each caliper only moves forward; projections are unimodal around a convex polygon. A
    // stall from rounding only costs optimality: the final box is recomputed from the points.
    for (size_t s = 0; s < k && h[(jmax + 1) % k].dot(e) > h[jmax].dot(e); ++s) jmax = (jmax + 1) % k;
    for (size_t s = 0; s < k && h[(jtop + 1) % k].dot(nrm) > h[jtop].dot(nrm); ++s) jtop = (jtop + 1) % k;
    for (size_t s = 0; s < k && h[(jmin + 1) % k].dot(e) < h[jmin].dot(e); ++s) jmin = (jmin + 1) % k;
    const double area = (h[jmax] - h[jmin]).dot(e) * (h[jtop] - h[i]).dot(nrm);
    if (area < best_area) {
      best_area = area;
      best = rotation_for(e);
    }
  }
  return best;
}

struct Rect {
  double w = 0, h = 0;  // chart extent after scale and rotation
  double x = 0, y = 0;  // placed lower-left corner of the padded slot
};

// First-fit decreasing-height shelves of (w + g) x (h + g) items in a strip of the given width;
// returns the side of the enclosing square. order: items by decreasing h.
double shelf_pack(std::vector<Rect>& r, const std::vector<int>& order, double g, double width) {
  struct Shelf {
    double y, height, used;
  };
  std::vector<Shelf> shelves;
  double top = 0, right = 0;
  for (int i : order) {
    const double W = r[i].w + g, H = r[i].h + g;
    Shelf* target = nullptr;
    for (Shelf& s : shelves)
      if (s.used + W <= width) {
        target = &s;
        break;
      }
    if (!target) {
      shelves.push_back({top, H, 0});
      top += H;
      target = &shelves.back();
    }
    r[i].x = target->used;
    r[i].y = target->y;
    target->used += W;
    right = std::max(right, target->used);
  }
  return std::max(right, top);
}

// Packs with the best of several strip widths; leaves that layout in r and returns its side.
double pack_best(std::vector<Rect>& r, const std::vector<int>& order, double g) {
  double widest = 0, area = 0;
  for (const Rect& x : r) {
    widest = std::max(widest, x.w + g);
    area += (x.w + g) * (x.h + g);
  }
  const double root = std::sqrt(area);
  static const double kFactors[] = {1.0, 1.04, 1.08, 1.13, 1.2, 1.3, 1.45, 1.65};
  double best = std::numeric_limits<double>::infinity(), best_width = widest;
  for (double f : kFactors) {
    const double width = std::max(widest, root * f);
    const double side = shelf_pack(r, order, g, width);
    if (side < best) {
      best = side;
      best_width = width;
    }
    if (width == widest) break;  // larger factors give the same strip
  }
  return shelf_pack(r, order, g, best_width);
}

}  // namespace

std::vector<ChartPlacement> pack_charts(const std::vector<UVs>& charts, const std::vector<double>& area_3d,
                                        const PackOptions& options, const std::vector<double>& area_uv) {
  const size_t n = charts.size();
  if (!area_uv.empty() && area_uv.size() != n)
    throw InvalidInputError("pack_charts: " + std::to_string(area_uv.size()) + " uv areas for " + std::to_string(n) + " charts");
  if (area_3d.size() != n)
    throw InvalidInputError("pack_charts: " + std::to_string(area_3d.size()) + " areas for " + std::to_string(n) + " charts");
  const double m = options.margin;
  if (!(m >= 0 && m < 0.5)) throw InvalidInputError("pack_charts: margin must lie in [0, 0.5)");
  for (size_t i = 0; i < n; ++i) {
    if (!(std::isfinite(area_3d[i]) && area_3d[i] >= 0))
      throw InvalidInputError("pack_charts: area_3d[" + std::to_string(i) + "] must be finite and >= 0");
    if (!charts[i].allFinite()) throw InvalidInputError("pack_charts: chart " + std::to_string(i) + " has non-finite uv");
  }
  std::vector<ChartPlacement> out(n);
  if (n == 0) return out;

  // 1. Scales.
  std::vector<std::vector<V2>> hulls(n);
  std::vector<double> hull_area(n), scale(n, 0);
  double sum3 = 0, sum_uv = 0;
  for (size_t i = 0; i < n; ++i) {
    hulls[i] = convex_hull(charts[i]);
    hull_area[i] = area_uv.empty() ? polygon_area(hulls[i]) : area_uv[i];
    if (hull_area[i] > 0 && area_3d[i] > 0) {
      scale[i] = std::sqrt(area_3d[i] / hull_area[i]);
      sum3 += area_3d[i];
      sum_uv += hull_area[i];
    }
  }
  const double reference = sum_uv > 0 ? std::sqrt(sum3 / sum_uv) : 1.0;
  for (size_t i = 0; i < n; ++i)
    if (!(scale[i] > 0 && std::isfinite(scale[i]))) scale[i] = reference;

  // 2. Rotations and extents.
  std::vector<Rect> rects(n);
  std::vector<V2> low(n, V2::Zero());
  auto bounds = [](const UVs& uv, const Eigen::Matrix2d& R, V2& lo, V2& hi) {
    lo = V2::Constant(std::numeric_limits<double>::infinity());
    hi = -lo;
    for (Eigen::Index j = 0; j < uv.rows(); ++j) {
      const V2 p = R * V2(uv(j, 0), uv(j, 1));
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  };
  for (size_t i = 0; i < n; ++i) {
    Eigen::Matrix2d& R = out[i].rotation;
    R.setIdentity();
    if (charts[i].rows() == 0) continue;
    if (options.rotate) R = min_area_rotation(hulls[i]);
    V2 lo, hi;
    bounds(charts[i], R, lo, hi);
    if (options.rotate && hi.y() - lo.y() > hi.x() - lo.x()) {
      Eigen::Matrix2d quarter;
      quarter << 0, 1, -1, 0;  // (x, y) -> (y, -x)
      R = quarter * R;
      bounds(charts[i], R, lo, hi);
    }
    low[i] = scale[i] * lo;
    rects[i].w = scale[i] * (hi.x() - lo.x());
    rects[i].h = scale[i] * (hi.y() - lo.y());
  }

  // 3. Layout. A hair more margin than asked absorbs rounding in the final transform.
  const double me = m > 0 ? m * (1 + 1e-9) + 1e-14 : 1e-14;
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return rects[a].h > rects[b].h; });
  double content = 0, largest = 0;
  for (const Rect& r : rects) {
    content += r.w * r.h;
    largest = std::max({largest, r.w, r.h});
  }
  // Charts that are all points or segments: any gap works, the layout only scales with it.
  double g = std::max(me / (1 - me) * std::max(std::sqrt(content), largest), 1e-300);
  if (!(largest > 0)) g = 1;
  double side = 0;
  bool feasible = false;
  // The gap g must be at least needed(g), which grows with g (the layout's side does) but
  // slower, unless there are too many charts for the margin. g = needed(g) a hair up reaches
  // it in 2-4 tries on most atlases, but with thousands of small charts the gaps make most of
  // the side and each try gains little (30,000 separate cards: 38 tries, each packing every
  // chart 9 times): from the ninth try on, g steps to where the line through the last two
  // tries says needed(g) = g, when that lies ahead.
  constexpr int kPlainTries = 8;
  double last_g = 0, last_excess = 0;
  for (int iter = 0; iter < 200 && !feasible; ++iter) {
    side = pack_best(rects, order, g);
    const double needed = me / (1 - me) * side;  // F g >= m with F = (1 - m) / side
    if (needed <= g) {
      feasible = true;
    } else {
      if (iter > 0 && needed > 1e3 * g) break;  // the gaps alone outgrow the square
      const double excess = needed - g, next = needed * 1.001;
      double ahead = next;
      if (iter >= kPlainTries && excess < last_excess) {
        const double root = g + excess * (g - last_g) / (last_excess - excess);
        if (std::isfinite(root)) ahead = std::max(next, root * 1.001);
      }
      last_g = g;
      last_excess = excess;
      g = ahead;
    }
  }
  if (!feasible || !(side > 0 && std::isfinite(side)))
    throw InvalidInputError("pack_charts: a margin of " + std::to_string(m) + " leaves no room for " + std::to_string(n) + " charts");
  const double F = (1 - me) / side;
  for (size_t i = 0; i < n; ++i) {
    out[i].scale = F * scale[i];
    out[i].offset = F * (V2(rects[i].x, rects[i].y) - low[i]) + V2::Constant(me);
  }
  return out;
}

}  // namespace paragraph::param
