// Distortion and validity of a parameterization: exact orientation predicate, Sander's stretch,
// angle / area distortion, injectivity of a disk chart and overlap test of a packed atlas.
#include "paragraph/param/metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "paragraph/errors.h"
#include "paragraph/parallel.h"
#include "box_pairs.h"

namespace paragraph::param {
namespace {

using detail::Box;
using detail::for_each_overlapping_pair;

constexpr double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------------------------
// Exact orientation.
//
// det = (ax-cx)(by-cy) - (ay-cy)(bx-cx) = ax*by - ax*cy - cx*by - ay*bx + ay*cx + cy*bx.
// Stage 1 evaluates the first form in floating point and returns when |det| exceeds an error
// bound. Stage 2 writes each of the six products as an exact sum p + e (two-product with fma)
// and adds the twelve doubles into a nonoverlapping expansion with two-sum; the sign of the
// largest component is the sign of the sum. Stage 2 needs every product to be exactly
// representable as p + e (no overflow, no underflow of e); when that fails (coordinates near
// the ends of the double range) stage 3 sums the six products exactly in a fixed-point big
// integer that covers the whole double range.

// a + b = s + e exactly, for any finite a, b whose sum does not overflow (Knuth).
inline void two_sum(double a, double b, double& s, double& e) {
  s = a + b;
  const double bv = s - a;
  const double av = s - bv;
  e = (a - av) + (b - bv);
}

// Stage 2. Returns false when some product is not representable exactly as p + e.
bool orient2d_expansion(const double x[6], const double y[6], const int sign[6], int* result) {
  // Products whose magnitude lies in [2^-960, 2^1016] have an exact low part e = fma(x,y,-p)
  // (its last bit is at or above 2^-1074) and twelve of them sum without overflow.
  constexpr double kLow = 0x1p-960, kHigh = 0x1p+1016;
  double expansion[12];  // nonoverlapping, increasing magnitude (zeros allowed)
  int n = 0;
  auto grow = [&](double b) {
    // Shewchuk's grow-expansion: keeps the expansion nonoverlapping and sorted.
    double q = b;
    for (int i = 0; i < n; ++i) {
      double s, e;
      two_sum(q, expansion[i], s, e);
      expansion[i] = e;
      q = s;
    }
    expansion[n++] = q;
  };
  for (int k = 0; k < 6; ++k) {
    if (x[k] == 0 || y[k] == 0) continue;
    const double p = x[k] * y[k];
    const double ap = std::abs(p);
    if (!(ap >= kLow && ap <= kHigh)) return false;
    const double e = std::fma(x[k], y[k], -p);
    grow(sign[k] * e);
    grow(sign[k] * p);
  }
  *result = 0;
  for (int i = n - 1; i >= 0; --i) {
    if (expansion[i] != 0) {
      *result = expansion[i] > 0 ? 1 : -1;
      break;
    }
  }
  return true;
}

// 64 x 64 -> 128 bit unsigned product, portable.
inline void mul_u64(uint64_t a, uint64_t b, uint64_t& hi, uint64_t& lo) {
  const uint64_t a0 = a & 0xffffffffu, a1 = a >> 32, b0 = b & 0xffffffffu, b1 = b >> 32;
  const uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
  const uint64_t mid = (p00 >> 32) + (p01 & 0xffffffffu) + (p10 & 0xffffffffu);
  lo = (mid << 32) | (p00 & 0xffffffffu);
  hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
}

// Stage 3: a two's complement fixed-point integer with its least significant bit at 2^-kBias.
// A finite double is m * 2^e with m < 2^53 and -1126 <= e <= 971, so a product of two is
// below 2^(1942+106) with its last bit at or above 2^-2252; 70 limbs hold six of them.
class BigAccumulator {
 public:
  void add_product(double x, double y, bool negate) {
    if (x == 0 || y == 0) return;
    int ex, ey;
    const uint64_t mx = mantissa(x, &ex), my = mantissa(y, &ey);
    uint64_t hi, lo;
    mul_u64(mx, my, hi, lo);
    const bool negative = ((x < 0) != (y < 0)) != negate;
    const int shift = ex + ey + kBias;  // >= 0
    const int limb = shift / 64, bit = shift % 64;
    uint64_t parts[3];
    if (bit == 0) {
      parts[0] = lo;
      parts[1] = hi;
      parts[2] = 0;
    } else {
      parts[0] = lo << bit;
      parts[1] = (hi << bit) | (lo >> (64 - bit));
      parts[2] = hi >> (64 - bit);
    }
    uint64_t carry = 0;
    for (int i = limb, k = 0; i < kLimbs; ++i, ++k) {
      const uint64_t v = k < 3 ? parts[k] : 0;
      if (k >= 3 && carry == 0) break;
      if (!negative) {
        const uint64_t s = w_[i] + v;
        const uint64_t c1 = s < v;
        const uint64_t s2 = s + carry;
        const uint64_t c2 = s2 < carry;
        w_[i] = s2;
        carry = c1 | c2;
      } else {
        const uint64_t d = w_[i] - v;
        const uint64_t b1 = w_[i] < v;
        const uint64_t d2 = d - carry;
        const uint64_t b2 = d < carry;
        w_[i] = d2;
        carry = b1 | b2;
      }
    }
  }
  int sign() const {
    if (w_[kLimbs - 1] >> 63) return -1;
    for (uint64_t v : w_)
      if (v) return 1;
    return 0;
  }

 private:
  static constexpr int kLimbs = 70, kBias = 2252;
  static uint64_t mantissa(double v, int* e) {
    int exponent;
    const double f = std::frexp(std::abs(v), &exponent);  // f in [0.5, 1)
    *e = exponent - 53;
    return static_cast<uint64_t>(std::ldexp(f, 53));
  }
  uint64_t w_[kLimbs] = {};
};

int orient2d_exact(double ax, double ay, double bx, double by, double cx, double cy) {
  if (!(std::isfinite(ax) && std::isfinite(ay) && std::isfinite(bx) && std::isfinite(by) &&
        std::isfinite(cx) && std::isfinite(cy)))
    throw InvalidInputError("orient2d: non-finite coordinate");
  const double x[6] = {ax, ax, cx, ay, ay, cy};
  const double y[6] = {by, cy, by, bx, cx, bx};
  const int sign[6] = {1, -1, -1, -1, 1, 1};
  int result;
  if (orient2d_expansion(x, y, sign, &result)) return result;
  BigAccumulator acc;
  for (int k = 0; k < 6; ++k) acc.add_product(x[k], y[k], sign[k] < 0);
  return acc.sign();
}

// ---------------------------------------------------------------------------------------------
// Helpers shared by the injectivity and overlap tests.

using V2 = Eigen::Vector2d;

inline V2 row2(const UVs& uv, Eigen::Index i) { return V2(uv(i, 0), uv(i, 1)); }

void require_finite(const UVs& uv, const char* where) {
  if (!uv.allFinite()) throw InvalidInputError(std::string(where) + ": non-finite uv coordinate");
}

// r is collinear with p, q: is it on the closed segment pq? (Comparisons are exact.)
inline bool within(const V2& p, const V2& q, const V2& r) {
  return std::min(p.x(), q.x()) <= r.x() && r.x() <= std::max(p.x(), q.x()) &&
         std::min(p.y(), q.y()) <= r.y() && r.y() <= std::max(p.y(), q.y());
}

// Do the closed segments p1p2 and q1q2 (each of positive length) share a point?
bool segments_intersect(const V2& p1, const V2& p2, const V2& q1, const V2& q2) {
  const int o1 = orient2d(p1, p2, q1), o2 = orient2d(p1, p2, q2);
  if (o1 * o2 > 0) return false;
  const int o3 = orient2d(q1, q2, p1), o4 = orient2d(q1, q2, p2);
  if (o3 * o4 > 0) return false;
  if (o1 * o2 < 0 && o3 * o4 < 0) return true;
  return (o1 == 0 && within(p1, p2, q1)) || (o2 == 0 && within(p1, p2, q2)) ||
         (o3 == 0 && within(q1, q2, p1)) || (o4 == 0 && within(q1, q2, p2));
}


struct Stretch {
  double l2 = 0, linf = 0, angle = 0;  // angle = (s1/s2 + s2/s1)/2
  double area_3d = 0, area_uv = 0;     // area_uv unsigned
};

Stretch stretch_of(const Eigen::Vector3d& q1, const Eigen::Vector3d& q2, const Eigen::Vector3d& q3,
                   const V2& p1, const V2& p2, const V2& p3, int orientation) {
  Stretch s;
  const Eigen::Vector3d d2 = q2 - q1, d3 = q3 - q1;
  s.area_3d = 0.5 * d2.cross(d3).norm();
  const double ds2 = p2.x() - p1.x(), dt2 = p2.y() - p1.y();
  const double ds3 = p3.x() - p1.x(), dt3 = p3.y() - p1.y();
  const double twice_a = ds2 * dt3 - ds3 * dt2;
  s.area_uv = 0.5 * std::abs(twice_a);
  if (orientation == 0 || twice_a == 0) {
    s.l2 = s.linf = s.angle = kInf;
    return s;
  }
  // Columns of the Jacobian of uv -> 3D (signed A, so this is the true Jacobian when flipped).
  const Eigen::Vector3d Ss = (d2 * dt3 - d3 * dt2) / twice_a;
  const Eigen::Vector3d St = (d3 * ds2 - d2 * ds3) / twice_a;
  const double a = Ss.dot(Ss), b = Ss.dot(St), c = St.dot(St);
  s.l2 = std::sqrt((a + c) / 2);
  s.linf = std::sqrt(((a + c) + std::sqrt((a - c) * (a - c) + 4 * b * b)) / 2);
  const double s1s2 = Ss.cross(St).norm();  // product of the singular values
  s.angle = s1s2 > 0 ? (a + c) / (2 * s1s2) : ((a + c) > 0 ? kInf : 1.0);
  return s;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

int orient2d(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  const double l = (a.x() - c.x()) * (b.y() - c.y());
  const double r = (a.y() - c.y()) * (b.x() - c.x());
  const double det = l - r;
  const double sum = std::abs(l) + std::abs(r);
  // A difference of two doubles rounds to zero only when they are equal, so a zero factor on
  // both sides (a shared corner, as for every pair of neighbouring triangles) is an exact zero.
  // (A non-finite coordinate makes sum non-finite and goes on to the exact test's error.)
  if (std::isfinite(sum) && (a.x() == c.x() || b.y() == c.y()) && (a.y() == c.y() || b.x() == c.x())) return 0;
  // With u = 2^-53, the computed det differs from the true one by at most
  // (3u + 16u^2)(|l| + |r|) when nothing underflows; 2^-51 * sum covers that, the rounding of
  // sum and of the bound, and (since sum >= 2^-800) the absolute error of underflowed products.
  if (sum >= 0x1p-800 && sum <= std::numeric_limits<double>::max()) {
    const double bound = 0x1p-51 * sum;
    if (det > bound) return 1;
    if (-det > bound) return -1;
  }
  return orient2d_exact(a.x(), a.y(), b.x(), b.y(), c.x(), c.y());
}

TriangleStretch triangle_stretch(const Eigen::Vector3d& q1, const Eigen::Vector3d& q2,
                                 const Eigen::Vector3d& q3, const Eigen::Vector2d& p1,
                                 const Eigen::Vector2d& p2, const Eigen::Vector2d& p3) {
  const Stretch s = stretch_of(q1, q2, q3, p1, p2, p3, orient2d(p1, p2, p3));
  return {s.l2, s.linf};
}

DistortionReport measure_distortion(const TriMesh& mesh, const UVs& uv, bool corner_uvs,
                                    const std::vector<int>& faces) {
  const int nf = mesh.num_faces(), nv = mesh.num_vertices();
  if (uv.rows() != (corner_uvs ? 3 * static_cast<Eigen::Index>(nf) : nv))
    throw InvalidInputError("measure_distortion: uv has " + std::to_string(uv.rows()) +
                            " rows, expected " + std::to_string(corner_uvs ? 3 * nf : nv));
  require_finite(uv, "measure_distortion");
  std::vector<int> list = faces;
  if (list.empty()) {
    list.resize(nf);
    for (int f = 0; f < nf; ++f) list[f] = f;
  }
  for (int f : list)
    if (f < 0 || f >= nf) throw InvalidInputError("measure_distortion: face index " + std::to_string(f) + " out of range");

  DistortionReport rep;
  // Each core measures half of the faces into its own sums (for_each_in_halves). Only the two
  // areas of each face are kept for the second pass, which needs the totals.
  std::vector<std::pair<double, double>> areas(list.size());  // (3D, uv)
  struct Sums {
    int flipped = 0, degenerate = 0;
    double area_3d = 0, area_uv = 0;
    // Triangles with zero 3D area carry zero weight and are left out of every mean and maximum.
    double l2sq = 0, angle = 0, linf = 0;
  } half[2];
  for_each_in_halves(0, static_cast<int>(list.size()), [&](int k, int h) {
    const int f = list[k];
    Eigen::Vector3d q[3];
    V2 p[3];
    for (int c = 0; c < 3; ++c) {
      const int v = mesh.triangles(f, c);
      if (v < 0 || v >= nv) throw InvalidInputError("measure_distortion: vertex index out of range in face " + std::to_string(f));
      q[c] = mesh.positions.row(v).transpose();
      if (!q[c].allFinite()) throw InvalidInputError("measure_distortion: non-finite position");
      p[c] = row2(uv, corner_uvs ? 3 * static_cast<Eigen::Index>(f) + c : v);
    }
    const int o = orient2d(p[0], p[1], p[2]);
    Sums& sums = half[h];
    if (o < 0) ++sums.flipped;
    if (o == 0) ++sums.degenerate;
    const Stretch s = stretch_of(q[0], q[1], q[2], p[0], p[1], p[2], o);
    areas[k] = {s.area_3d, s.area_uv};
    sums.area_3d += s.area_3d;
    sums.area_uv += s.area_uv;
    if (s.area_3d > 0) {
      sums.l2sq += s.l2 * s.l2 * s.area_3d;
      sums.linf = std::max(sums.linf, s.linf);
      sums.angle += s.angle * s.area_3d;
    }
  });
  rep.flipped = half[0].flipped + half[1].flipped;
  rep.degenerate = half[0].degenerate + half[1].degenerate;
  rep.area_3d = half[0].area_3d + half[1].area_3d;
  rep.area_uv = half[0].area_uv + half[1].area_uv;
  if (rep.area_3d <= 0) return rep;

  const double l2sq = half[0].l2sq + half[1].l2sq, angle = half[0].angle + half[1].angle;
  rep.linf = std::max(half[0].linf, half[1].linf);
  double area = 0;
  for (const auto& [area_3d, area_uv] : areas) {
    if (area_3d <= 0) continue;
    const double r = rep.area_uv > 0 ? (area_uv / rep.area_uv) / (area_3d / rep.area_3d) : 0;
    area += (r > 0 ? std::max(r, 1 / r) : kInf) * area_3d;
  }
  rep.l2 = std::sqrt(l2sq / rep.area_3d);
  const double norm = std::sqrt(rep.area_uv / rep.area_3d);
  rep.l2_normalized = rep.l2 * norm;
  rep.linf_normalized = rep.linf * norm;
  rep.angle_distortion = angle / rep.area_3d;
  rep.area_distortion = area / rep.area_3d;
  return rep;
}

Eigen::VectorXd vertex_stretch(const TriMesh& mesh, const UVs& uv) {
  const int nf = mesh.num_faces(), nv = mesh.num_vertices();
  if (uv.rows() != nv)
    throw InvalidInputError("vertex_stretch: uv has " + std::to_string(uv.rows()) + " rows, expected " + std::to_string(nv));
  require_finite(uv, "vertex_stretch");
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(nv), weight = Eigen::VectorXd::Zero(nv);
  for (int f = 0; f < nf; ++f) {
    int v[3];
    for (int c = 0; c < 3; ++c) {
      v[c] = mesh.triangles(f, c);
      if (v[c] < 0 || v[c] >= nv) throw InvalidInputError("vertex_stretch: vertex index out of range in face " + std::to_string(f));
    }
    const V2 p0 = row2(uv, v[0]), p1 = row2(uv, v[1]), p2 = row2(uv, v[2]);
    const Stretch s = stretch_of(mesh.positions.row(v[0]).transpose(), mesh.positions.row(v[1]).transpose(),
                                 mesh.positions.row(v[2]).transpose(), p0, p1, p2, orient2d(p0, p1, p2));
    if (!(s.area_3d > 0)) continue;
    for (int c = 0; c < 3; ++c) {
      sum[v[c]] += s.l2 * s.l2 * s.area_3d;
      weight[v[c]] += s.area_3d;
    }
  }
  Eigen::VectorXd out = Eigen::VectorXd::Zero(nv);
  for (int i = 0; i < nv; ++i)
    if (weight[i] > 0) out[i] = std::sqrt(sum[i] / weight[i]);
  return out;
}

InjectivityReport check_injective(const Triangles& triangles, const UVs& uv,
                                  const std::vector<int>& boundary_loop) {
  constexpr size_t kMaxBadFaces = 32;
  require_finite(uv, "check_injective");
  const Eigen::Index nv = uv.rows();
  InjectivityReport rep;
  // Each core tests half of the triangles; the first half's findings come first.
  InjectivityReport half[2];
  for_each_in_halves(0, static_cast<int>(triangles.rows()), [&](int f, int h) {
    for (int c = 0; c < 3; ++c)
      if (triangles(f, c) < 0 || triangles(f, c) >= nv)
        throw InvalidInputError("check_injective: vertex index out of range in triangle " + std::to_string(f));
    const int o = orient2d(row2(uv, triangles(f, 0)), row2(uv, triangles(f, 1)), row2(uv, triangles(f, 2)));
    if (o > 0) return;
    InjectivityReport& mine = half[h];
    (o < 0 ? mine.flipped : mine.degenerate)++;
    if (mine.bad_faces.size() < kMaxBadFaces) mine.bad_faces.push_back(f);
  });
  for (const InjectivityReport& r : half) {
    rep.flipped += r.flipped;
    rep.degenerate += r.degenerate;
    for (int f : r.bad_faces)
      if (rep.bad_faces.size() < kMaxBadFaces) rep.bad_faces.push_back(f);
  }

  const int n = static_cast<int>(boundary_loop.size());
  for (int v : boundary_loop)
    if (v < 0 || v >= nv) throw InvalidInputError("check_injective: boundary vertex " + std::to_string(v) + " out of range");
  if (n == 0) return rep;  // nothing to check (e.g. a closed chart)
  if (n < 3) {
    rep.boundary_simple = false;
    return rep;
  }
  std::vector<V2> pts(n);
  for (int i = 0; i < n; ++i) pts[i] = row2(uv, boundary_loop[i]);
  // Edge i runs from pts[i] to pts[i+1].
  std::vector<Box> boxes(n);
  for (int i = 0; i < n; ++i) {
    const V2& a = pts[i];
    const V2& b = pts[(i + 1) % n];
    if (a == b) {  // zero-length edge: two boundary vertices at one point
      rep.boundary_simple = false;
      return rep;
    }
    boxes[i] = {std::min(a.x(), b.x()), std::min(a.y(), b.y()), std::max(a.x(), b.x()), std::max(a.y(), b.y())};
  }
  // Same direction from v of two points collinear with it (exact: coordinate comparisons).
  auto same_side = [](const V2& v, const V2& u, const V2& w) {
    if (u.x() != v.x()) return (u.x() > v.x()) == (w.x() > v.x()) && w.x() != v.x();
    return (u.y() > v.y()) == (w.y() > v.y()) && w.y() != v.y();
  };
  const bool crossing = for_each_overlapping_pair(boxes, [&](int i, int j) {
    const V2 &a = pts[i], &b = pts[(i + 1) % n], &c = pts[j], &d = pts[(j + 1) % n];
    if (j == i + 1 || (i == 0 && j == n - 1)) {
      // Adjacent edges share one vertex; they may only meet there. They meet elsewhere iff they
      // are collinear and leave the shared vertex in the same direction.
      const V2 &u = (j == i + 1) ? a : c, &v = (j == i + 1) ? b : a, &w = (j == i + 1) ? d : b;
      return orient2d(u, v, w) == 0 && same_side(v, u, w);
    }
    return segments_intersect(a, b, c, d);
  });
  rep.boundary_simple = !crossing;
  return rep;
}

bool atlas_overlaps(const UVs& corner_uv, const std::vector<std::vector<int>>& chart_faces,
                    std::vector<std::pair<int, int>>* overlapping_charts) {
  require_finite(corner_uv, "atlas_overlaps");
  if (overlapping_charts) overlapping_charts->clear();
  struct Tri {
    V2 p[3];  // counter-clockwise
    int face, chart;
  };
  std::vector<Tri> tris;
  std::vector<Box> boxes;
  for (size_t ch = 0; ch < chart_faces.size(); ++ch) {
    for (int f : chart_faces[ch]) {
      if (f < 0 || 3 * static_cast<Eigen::Index>(f) + 2 >= corner_uv.rows())
        throw InvalidInputError("atlas_overlaps: face " + std::to_string(f) + " has no corner uv rows");
      Tri t;
      for (int c = 0; c < 3; ++c) t.p[c] = row2(corner_uv, 3 * static_cast<Eigen::Index>(f) + c);
      const int o = orient2d(t.p[0], t.p[1], t.p[2]);
      if (o == 0) continue;  // no interior, cannot overlap with positive area
      if (o < 0) std::swap(t.p[1], t.p[2]);
      t.face = f;
      t.chart = static_cast<int>(ch);
      tris.push_back(t);
      Box b{kInf, kInf, -kInf, -kInf};
      for (const V2& p : t.p) {
        b.x0 = std::min(b.x0, p.x());
        b.y0 = std::min(b.y0, p.y());
        b.x1 = std::max(b.x1, p.x());
        b.y1 = std::max(b.y1, p.y());
      }
      boxes.push_back(b);
    }
  }
  // Interiors of two convex polygons are disjoint iff a line through an edge of one of them has
  // the other weakly on its outer side (the edges of the Minkowski difference are parallel to
  // theirs). Shared edges and vertices therefore never count as overlap.
  auto separated_by_edges_of = [](const Tri& s, const Tri& t) {
    for (int e = 0; e < 3; ++e) {
      const V2 &a = s.p[e], &b = s.p[(e + 1) % 3];
      if (orient2d(a, b, t.p[0]) <= 0 && orient2d(a, b, t.p[1]) <= 0 && orient2d(a, b, t.p[2]) <= 0) return true;
    }
    return false;
  };
  std::set<std::pair<int, int>> found;
  bool any = false;
  for_each_overlapping_pair(boxes, [&](int i, int j) {
    const Tri &s = tris[i], &t = tris[j];
    if (s.face == t.face) return false;  // the same face listed twice is one triangle
    const std::pair<int, int> key(std::min(s.chart, t.chart), std::max(s.chart, t.chart));
    if (overlapping_charts && found.count(key)) return false;
    if (separated_by_edges_of(s, t) || separated_by_edges_of(t, s)) return false;
    any = true;
    if (!overlapping_charts) return true;
    found.insert(key);
    return false;
  });
  if (overlapping_charts) overlapping_charts->assign(found.begin(), found.end());
  return any;
}

}  // namespace paragraph::param
