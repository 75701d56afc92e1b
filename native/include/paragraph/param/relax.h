#pragma once
// Free-boundary relaxation of an injective chart: minimizes the symmetric Dirichlet energy
// sum_t A_t (|J_t|^2 + |J_t^-1|^2) (minimum at isometry) from the barycentric map by local/global
// (SLIM) steps, with a line search that never lets a triangle reach zero area, so the chart
// stays locally injective; the boundary is checked for self-overlap and the last overlap-free
// iterate is kept.
#include <vector>

#include "paragraph/mesh/mesh.h"
#include "paragraph/param/metrics.h"

namespace paragraph::param {

struct RelaxOptions {
  int max_iterations = 60;
  double tolerance = 2e-4;    // stop when the relative energy decrease per step is below it
  int check_every = 5;        // boundary-overlap check (exact) every this many iterations
};

// Vertices tied by a translation: uv[copy] = uv[original] + offset throughout (a cylinder's
// cut copies, so that the strip still closes seamlessly).
struct PeriodicPair {
  int original = -1, copy = -1;
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();
};

struct RelaxResult {
  UVs uv;
  int iterations = 0;
  double energy_before = 0, energy_after = 0;  // per unit area; 4 means isometric
  bool kept_initial = false;                   // the relaxed map overlapped: initial map kept
};

// Optional scaffold: vertices that stay where they are (fixed[v] != 0) and a weight per
// triangle (default 1). Relaxing a chart inside its virtual rings, with the outer ring fixed on
// a convex curve and the virtual triangles weighted lightly, lets the real boundary move while
// the map stays a flip-free map of a disk onto a convex domain, hence globally injective: the
// boundary can never run into itself.
struct Scaffold {
  std::vector<char> fixed;
  std::vector<double> face_weight;
};

// uv: an injective map of mesh (one row per vertex) whose boundary loop is `boundary`. The
// result is scaled to the 3D size of the weighted triangles (isometric units).
RelaxResult relax_chart(const TriMesh& mesh, const UVs& uv, const std::vector<int>& boundary,
                        const std::vector<PeriodicPair>& periodic = {}, const RelaxOptions& options = {},
                        const Scaffold& scaffold = {});

}  // namespace paragraph::param
