// Geodesic distance from automatically detected curvature extrema (paper, Section 2.2, after
// Mortara et al.: high-curvature seed points linked by a distance).
//
// Curvature: absolute Gaussian curvature density |K_i| / A_i, K_i the angle defect 2*pi - sum of
// corner angles at interior vertices (0 at boundary vertices: the boundary turning angle is not a
// surface feature), A_i a third of the 1-star area; smoothed by `smoothing_rings` area-weighted
// averaging steps over the 1-ring. Extrema: vertices larger in the order (value, index) than
// every vertex of their smoothing_rings-ring. Kept: the strongest of each component, then the
// strongest others above their component's mean curvature, up to max_extrema in all.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include <Eigen/Dense>

#include "paragraph/errors.h"
#include "paragraph/fields/fields.h"

namespace paragraph::fields {

namespace {

struct Adjacency {
  std::vector<int> start;  // #V + 1
  std::vector<int> neighbours;
};

Adjacency vertex_adjacency(const TriMesh& mesh) {
  const int nv = mesh.num_vertices();
  std::vector<std::pair<int, int>> edges;
  edges.reserve(6 * static_cast<size_t>(mesh.num_faces()));
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int a = mesh.triangles(f, c), b = mesh.triangles(f, (c + 1) % 3);
      edges.emplace_back(a, b);
      edges.emplace_back(b, a);
    }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  Adjacency adj;
  adj.start.assign(nv + 1, 0);
  adj.neighbours.reserve(edges.size());
  for (const auto& e : edges) {
    ++adj.start[e.first + 1];
    adj.neighbours.push_back(e.second);
  }
  std::partial_sum(adj.start.begin(), adj.start.end(), adj.start.begin());
  return adj;
}

}  // namespace

Eigen::VectorXd curvature_extrema_field(const TriMesh& mesh, const Topology& topology,
                                        const CurvatureExtremaOptions& options,
                                        std::vector<int>* extrema) {
  if (options.smoothing_rings < 1)
    throw InvalidInputError("curvature_extrema_field: smoothing_rings must be >= 1");
  if (options.max_extrema < 1)
    throw InvalidInputError("curvature_extrema_field: max_extrema must be >= 1");
  const int nv = mesh.num_vertices();
  const int nf = mesh.num_faces();
  const HeatGeodesicSolver solver(mesh, topology, options.heat);  // validates the mesh size

  // Angle sums and vertex areas.
  std::vector<double> angle_sum(nv, 0.0), area(nv, 0.0);
  for (int f = 0; f < nf; ++f) {
    Eigen::Vector3d p[3];
    for (int c = 0; c < 3; ++c) p[c] = mesh.positions.row(mesh.triangles(f, c)).transpose();
    const double a = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm();
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3d u = p[(c + 1) % 3] - p[c], w = p[(c + 2) % 3] - p[c];
      angle_sum[mesh.triangles(f, c)] += std::atan2(u.cross(w).norm(), u.dot(w));
      area[mesh.triangles(f, c)] += a / 3.0;
    }
  }
  std::vector<char> referenced(nv, 0), boundary(nv, 0);
  for (int h = 0; h < 3 * nf; ++h) {
    referenced[topology.tail[h]] = 1;
    if (topology.twin[h] < 0) {
      boundary[topology.tail[h]] = 1;
      boundary[topology.tail[he_next(h)]] = 1;
    }
  }
  double mean_area = 0.0;
  int count = 0;
  for (int v = 0; v < nv; ++v)
    if (referenced[v]) {
      mean_area += area[v];
      ++count;
    }
  mean_area = count ? mean_area / count : 0.0;
  const double min_area = std::max(1e-12 * mean_area, std::numeric_limits<double>::min());

  Eigen::VectorXd k = Eigen::VectorXd::Zero(nv);
  for (int v = 0; v < nv; ++v)
    if (referenced[v] && !boundary[v])
      k[v] = std::abs(2.0 * M_PI - angle_sum[v]) / std::max(area[v], min_area);

  const Adjacency adj = vertex_adjacency(mesh);
  for (int step = 0; step < options.smoothing_rings; ++step) {
    Eigen::VectorXd next = k;
    for (int v = 0; v < nv; ++v) {
      if (!referenced[v]) continue;
      double sum = area[v] * k[v], weight = area[v];
      for (int e = adj.start[v]; e < adj.start[v + 1]; ++e) {
        const int u = adj.neighbours[e];
        sum += area[u] * k[u];
        weight += area[u];
      }
      if (weight > 0.0) next[v] = sum / weight;
    }
    k.swap(next);
  }

  // Order (value, index): a is above b.
  auto above = [&](int a, int b) { return k[a] > k[b] || (k[a] == k[b] && a > b); };

  // Local maxima over the k-ring, by breadth-first search with a stamp per visit.
  std::vector<int> stamp(nv, -1), depth(nv, 0), queue;
  std::vector<int> candidates;
  for (int v = 0; v < nv; ++v) {
    if (!referenced[v]) continue;
    bool is_max = true;
    for (int e = adj.start[v]; e < adj.start[v + 1] && is_max; ++e)
      is_max = above(v, adj.neighbours[e]);
    if (!is_max) continue;
    queue.assign(1, v);
    stamp[v] = v;
    depth[v] = 0;
    for (size_t q = 0; q < queue.size() && is_max; ++q) {
      const int x = queue[q];
      if (depth[x] == options.smoothing_rings) continue;
      for (int e = adj.start[x]; e < adj.start[x + 1]; ++e) {
        const int u = adj.neighbours[e];
        if (stamp[u] == v) continue;
        stamp[u] = v;
        depth[u] = depth[x] + 1;
        if (!above(v, u)) {
          is_max = false;
          break;
        }
        queue.push_back(u);
      }
    }
    if (is_max) candidates.push_back(v);
  }
  std::sort(candidates.begin(), candidates.end(), [&](int a, int b) { return above(a, b); });

  // Component of each vertex, and the mean curvature density per component.
  const FaceComponents fc = face_components(topology);
  std::vector<int> component(nv, -1);
  for (int f = 0; f < nf; ++f)
    for (int c = 0; c < 3; ++c) component[mesh.triangles(f, c)] = fc.component_of_face[f];
  std::vector<double> mean_k(fc.count, 0.0), comp_area(fc.count, 0.0);
  for (int v = 0; v < nv; ++v)
    if (component[v] >= 0) {
      mean_k[component[v]] += area[v] * k[v];
      comp_area[component[v]] += area[v];
    }
  for (int c = 0; c < fc.count; ++c)
    if (comp_area[c] > 0.0) mean_k[c] /= comp_area[c];

  // The global maximum of each component is always a candidate, so every component gets one.
  std::vector<char> chosen(nv, 0), has(fc.count, 0);
  std::vector<int> picked;
  for (int v : candidates)
    if (!has[component[v]]) {
      has[component[v]] = 1;
      chosen[v] = 1;
      picked.push_back(v);
    }
  for (int v : candidates) {
    if (static_cast<int>(picked.size()) >= options.max_extrema) break;
    if (!chosen[v] && k[v] > mean_k[component[v]]) {
      chosen[v] = 1;
      picked.push_back(v);
    }
  }
  std::sort(picked.begin(), picked.end(), [&](int a, int b) { return above(a, b); });
  if (picked.empty()) throw TopologyError("curvature_extrema_field: no curvature extremum found");

  Eigen::VectorXd f = solver.distance(picked);
  if (extrema) *extrema = picked;
  return f;
}

}  // namespace paragraph::fields
