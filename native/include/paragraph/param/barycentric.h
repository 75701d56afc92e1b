#pragma once
// Barycentric (Tutte / Floater) maps: every free vertex is a convex combination of its
// neighbours, fixed vertices are pinned. With a convex boundary and positive weights the map
// of a disk is injective (Tutte 1963, Floater 2003).
#include <vector>

#include <Eigen/Core>

#include "paragraph/mesh/mesh.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/param/metrics.h"

namespace paragraph::param {

enum class WeightKind {
  Uniform,          // w_ij = 1 / degree
  ShapePreserving,  // Floater 1997: barycentric coordinates in the flattened 1-ring, averaged
  MeanValue,        // Floater 2003: (tan(a/2) + tan(b/2)) / |x_j - x_i|
};
const char* to_string(WeightKind kind);

// Row-normalized positive weights, one row per vertex (sparse, rows sum to 1). Vertices
// whose 1-ring is open (on a boundary) get "least-squares" weights proportional to
// 1 / |x_j - x_i|, since shape-preserving and mean-value weights need a closed ring.
struct WeightMatrix {
  std::vector<std::vector<std::pair<int, double>>> rows;
};
WeightMatrix barycentric_weights(const TriMesh& mesh, const Topology& topology, WeightKind kind);

// Solves (I - W) u = b for the free vertices; fixed[i] < 0 means free, otherwise the row of
// fixed_uv that pins vertex i. Throws SolverError if the system is singular (e.g. a component
// with no fixed vertex).
UVs solve_barycentric(const WeightMatrix& weights, const std::vector<int>& fixed, const UVs& fixed_uv);

struct StretchReductionOptions {
  int iterations = 8;    // reweighting rounds
  double power = 1.0;    // w_ij <- w_ij / sigma_j^power (Yoshizawa, Belyaev, Seidel 2004)
};
struct StretchReductionResult {
  UVs uv;
  std::vector<double> l2_per_iteration;  // chart L2 stretch after each accepted round
};
// Starting from `weights`, reweights by per-vertex stretch and re-solves, keeping the best map;
// weights stay positive, so an injective start stays injective (same fixed boundary).
StretchReductionResult reduce_stretch(const TriMesh& mesh, const WeightMatrix& weights,
                                      const std::vector<int>& fixed, const UVs& fixed_uv,
                                      const StretchReductionOptions& options = {});

}  // namespace paragraph::param
