#pragma once
// The pieces of the symmetric Dirichlet energy |J|^2 (1 + 1/det(J)^2) per unit area that the
// global relaxation (relax.cpp) and the local moves of coarse-chart refinement (coarsen.cpp)
// share: a triangle's rest frame, the energy's gradient in J, and SLIM's proxy weight.
#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

namespace paragraph::param::detail {

// A 3D triangle's area and the inverse of its edge matrix in a frame of its own plane, so that
// J = (uv edge matrix) * inverse. A degenerate triangle has area 0 and the identity: no shape
// to keep, only its orientation.
struct RestFrame {
  double area = 0;
  Eigen::Matrix2d inverse = Eigen::Matrix2d::Identity();
};

inline RestFrame rest_frame(const Eigen::Vector3d& q0, const Eigen::Vector3d& q1, const Eigen::Vector3d& q2) {
  const Eigen::Vector3d e1 = q1 - q0, e2 = q2 - q0;
  const double l1 = e1.norm(), twice_area = e1.cross(e2).norm();
  RestFrame frame;
  if (l1 > 0 && twice_area > 0) {
    Eigen::Matrix2d rest;
    rest << l1, e1.dot(e2) / l1, 0, twice_area / l1;
    frame.area = 0.5 * twice_area;
    frame.inverse = rest.inverse();
  }
  return frame;
}

// d/dJ of |J|^2 (1 + 1/d^2), d = det J > 0: 2 J (1 + 1/d^2) - 2 |J|^2 / d^3 cof(J).
inline Eigen::Matrix2d symmetric_dirichlet_gradient(const Eigen::Matrix2d& j, double d) {
  const double n2 = j.squaredNorm(), inv_d2 = 1 / (d * d);
  Eigen::Matrix2d cofactor;
  cofactor << j(1, 1), -j(1, 0), -j(0, 1), j(0, 0);
  return 2 * (1 + inv_d2) * j - 2 * n2 * inv_d2 / d * cofactor;
}

// The mean of SLIM's squared weights (Rabinovich et al. 2017) at the singular values of J, in
// closed form. Clamped: triangles crushed by orders of magnitude would leave the proxy too
// ill-conditioned, and any positive weights still give a descent direction. (Plain square
// roots, not std::hypot, which guards against overflow at 1e154 and cost 5% of an unwrap.)
inline double slim_weight(const Eigen::Matrix2d& j) {
  const double p = 0.5 * (j(0, 0) + j(1, 1)), q = 0.5 * (j(0, 0) - j(1, 1));
  const double r = 0.5 * (j(1, 0) + j(0, 1)), s = 0.5 * (j(1, 0) - j(0, 1));
  const double big = std::sqrt(p * p + s * s), small = std::sqrt(q * q + r * r);
  double w = 0;
  for (double sigma : {big + small, std::abs(big - small)}) {
    const double sg = std::max(sigma, 1e-8);
    w += 0.5 * (std::abs(sg - 1) < 1e-8 ? 4.0 : (sg - 1 / (sg * sg * sg)) / (sg - 1));
  }
  return std::min(w, 1e4);
}

}  // namespace paragraph::param::detail
