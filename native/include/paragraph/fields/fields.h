#pragma once
// Mapping functions f (paper, Section 2.2): one value per vertex. Each is a free function; the
// heat method also has a solver class so that its factorization is reused across calls.
// Preconditions for all: a valid mesh (validate_mesh) of one or more components.
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "paragraph/mesh/mesh.h"
#include "paragraph/mesh/topology.h"

namespace paragraph::fields {

struct HeightOptions {
  std::optional<Eigen::Vector3d> direction;  // default: the longest axis of the bounding box
};
Eigen::VectorXd height_field(const TriMesh& mesh, const HeightOptions& options = {});

struct DistanceOptions {
  std::optional<Eigen::Vector3d> center;  // default: the area-weighted barycenter of the surface
};
Eigen::VectorXd distance_field(const TriMesh& mesh, const DistanceOptions& options = {});

struct HeatOptions {
  double time_scale = 1.0;  // t = time_scale * (mean edge length)^2
};

// Geodesic distance by the heat method (Crane, Weischedel, Wardetzky 2013). The two
// factorizations (heat flow and Poisson) are computed once in the constructor.
class HeatGeodesicSolver {
 public:
  HeatGeodesicSolver(const TriMesh& mesh, const Topology& topology, const HeatOptions& options = {});
  ~HeatGeodesicSolver();
  HeatGeodesicSolver(HeatGeodesicSolver&&) noexcept;
  HeatGeodesicSolver& operator=(HeatGeodesicSolver&&) noexcept;
  // Distance from the nearest of the source vertices; 0 on sources. Vertices in a component
  // with no source get +inf. Throws InvalidInputError for an empty or out-of-range source list.
  Eigen::VectorXd distance(const std::vector<int>& sources) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

Eigen::VectorXd geodesic_field(const TriMesh& mesh, const Topology& topology,
                               const std::vector<int>& sources, const HeatOptions& options = {});

// Farthest-point sampling by geodesic distance, starting from `first` (default: the vertex
// farthest from the barycenter). Deterministic.
std::vector<int> farthest_point_samples(const TriMesh& mesh, const HeatGeodesicSolver& solver,
                                        int count, int first = -1);

struct IntegralGeodesicOptions {
  int base_points = 24;  // b_i, spread by farthest-point sampling
  HeatOptions heat;
};
// f(x) = sum_i g(x, b_i) * area(b_i), area(b_i) = area of the 1-star of b_i (Hilaga et al.).
Eigen::VectorXd integral_geodesic_field(const TriMesh& mesh, const Topology& topology,
                                        const IntegralGeodesicOptions& options = {});

struct CurvatureExtremaOptions {
  int smoothing_rings = 2;   // neighbourhood over which an extremum must dominate
  int max_extrema = 16;
  HeatOptions heat;
};
// Geodesic distance from automatically found curvature extrema.
Eigen::VectorXd curvature_extrema_field(const TriMesh& mesh, const Topology& topology,
                                        const CurvatureExtremaOptions& options = {},
                                        std::vector<int>* extrema = nullptr);

// Makes values strictly distinct in the total order (value, vertex index), moving each value by
// at most a few ulps, so that equal values never depend on chance.
Eigen::VectorXd break_ties(const Eigen::VectorXd& f);

}  // namespace paragraph::fields
