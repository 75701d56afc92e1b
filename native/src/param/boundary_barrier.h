#pragma once
// Keeps a chart's boundary from running into itself while the relaxation moves it (internal to
// the param stage). In the manner of Smith and Schaefer (Bijective parameterization with free
// boundaries, 2015): an energy that grows without bound as a boundary vertex nears a boundary
// edge not incident to it, and a step bound from continuous collision tests, so that no step
// of the line search can carry a vertex across an edge.
#include <vector>

#include "paragraph/param/metrics.h"

namespace paragraph::param::detail {

class BoundaryBarrier {
 public:
  // loop: the boundary vertices in order (closed). reach: per edge of the loop (edge i runs
  // from loop[i] to loop[i+1]), the distance below which the barrier acts on it. weight scales
  // the barrier against the distortion energy.
  BoundaryBarrier(std::vector<int> loop, std::vector<double> reach, double weight);

  // sum over close (vertex, edge) pairs of weight (reach / d - 1)^2; infinity at contact. If
  // gradient is given (one row per vertex of uv) the energy's gradient is added to it.
  double energy(const UVs& uv, UVs* gradient) const;

  // The first time t in (0, limit] at which some boundary vertex of uv + t du touches a
  // boundary edge not incident to it, or limit if none does.
  double first_contact(const UVs& uv, const UVs& du, double limit) const;

  bool empty() const { return loop_.size() < 4; }

 private:
  std::vector<int> loop_;
  std::vector<double> reach_;
  double weight_;
};

}  // namespace paragraph::param::detail
