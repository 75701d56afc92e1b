// Height and distance-from-centre mapping functions (paper, Section 2.2).
#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

#include <Eigen/Dense>

#include "paragraph/errors.h"
#include "paragraph/fields/fields.h"

namespace paragraph::fields {

namespace {

std::vector<char> referenced_vertices(const TriMesh& mesh) {
  std::vector<char> used(mesh.num_vertices(), 0);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int v = mesh.triangles(f, c);
      if (v < 0 || v >= mesh.num_vertices()) {
        std::ostringstream msg;
        msg << "face " << f << " has vertex index " << v << " out of range";
        throw InvalidInputError(msg.str());
      }
      used[v] = 1;
    }
  return used;
}

// Area-weighted barycenter of the surface; the mean of the referenced vertices if the area is 0.
Eigen::Vector3d surface_barycenter(const TriMesh& mesh, const std::vector<char>& used) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double area = 0.0;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d a = mesh.positions.row(mesh.triangles(f, 0)).transpose();
    const Eigen::Vector3d b = mesh.positions.row(mesh.triangles(f, 1)).transpose();
    const Eigen::Vector3d c = mesh.positions.row(mesh.triangles(f, 2)).transpose();
    const double w = 0.5 * (b - a).cross(c - a).norm();
    sum += w * (a + b + c) / 3.0;
    area += w;
  }
  if (area > 0.0 && std::isfinite(area)) return sum / area;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int n = 0;
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (used[v]) {
      mean += mesh.positions.row(v).transpose();
      ++n;
    }
  return n ? Eigen::Vector3d(mean / n) : Eigen::Vector3d::Zero();
}

}  // namespace

Eigen::VectorXd height_field(const TriMesh& mesh, const HeightOptions& options) {
  const std::vector<char> used = referenced_vertices(mesh);
  Eigen::Vector3d d;
  if (options.direction) {
    d = *options.direction;
    const double n = d.norm();
    if (!std::isfinite(n) || !(n > 0.0))
      throw InvalidInputError("height_field: direction must be finite and non-zero");
    d /= n;
  } else {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -lo;
    for (int v = 0; v < mesh.num_vertices(); ++v)
      if (used[v]) {
        lo = lo.cwiseMin(mesh.positions.row(v).transpose());
        hi = hi.cwiseMax(mesh.positions.row(v).transpose());
      }
    int axis = 0;
    if (lo[0] <= hi[0]) (hi - lo).maxCoeff(&axis);  // ties keep the first axis (x before y, z)
    d = Eigen::Vector3d::Unit(axis);
  }
  Eigen::VectorXd f = Eigen::VectorXd::Zero(mesh.num_vertices());
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (used[v]) f[v] = mesh.positions.row(v).dot(d.transpose());
  return f;
}

Eigen::VectorXd distance_field(const TriMesh& mesh, const DistanceOptions& options) {
  const std::vector<char> used = referenced_vertices(mesh);
  Eigen::Vector3d center;
  if (options.center) {
    center = *options.center;
    if (!center.allFinite()) throw InvalidInputError("distance_field: center must be finite");
  } else {
    center = surface_barycenter(mesh, used);
  }
  Eigen::VectorXd f = Eigen::VectorXd::Zero(mesh.num_vertices());
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (used[v]) f[v] = (mesh.positions.row(v).transpose() - center).norm();
  return f;
}

}  // namespace paragraph::fields
