#include "paragraph/mesh/topology.h"

#include <numeric>
#include <sstream>
#include <utility>

#include "paragraph/errors.h"
#include "paragraph/parallel.h"

namespace paragraph {

Topology build_topology(const TriMesh& mesh) {
  Topology t;
  t.num_vertices = mesh.num_vertices();
  t.num_faces = mesh.num_faces();
  const int nh = 3 * t.num_faces;
  t.tail.resize(nh);
  t.twin.assign(nh, -1);
  t.vertex_halfedge.assign(t.num_vertices, -1);
  for (int f = 0; f < t.num_faces; ++f)
    for (int c = 0; c < 3; ++c) t.tail[3 * f + c] = mesh.triangles(f, c);

  // Bucket half-edges by tail (counting sort), then match each half-edge u->v against the
  // bucket of v. Linear time, no hashing.
  std::vector<int> start(t.num_vertices + 1, 0);
  for (int h = 0; h < nh; ++h) ++start[t.tail[h] + 1];
  std::partial_sum(start.begin(), start.end(), start.begin());
  // Heads are stored beside the half-edges so that each bucket scan is contiguous in memory.
  std::vector<std::pair<int, int>> by_tail(nh);  // (head, half-edge)
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (int h = 0; h < nh; ++h) by_tail[fill[t.tail[h]]++] = {t.tail[he_next(h)], h};
  }
  for_each_in_halves(0, nh, [&](int h, int) {
    const int u = t.tail[h], v = t.tail[he_next(h)];
    int match = -1;
    for (int k = start[v]; k < start[v + 1]; ++k) {
      if (by_tail[k].first != u) continue;
      if (match >= 0) {
        std::ostringstream msg;
        msg << "edge (" << u << ", " << v << ") is shared by more than two faces";
        throw InvalidInputError(msg.str());
      }
      match = by_tail[k].second;
    }
    t.twin[h] = match;
  });
  for (int h = 0; h < nh; ++h) {
    const int o = t.twin[h];
    if (o >= 0 && t.twin[o] != h) {
      std::ostringstream msg;
      msg << "edge (" << t.tail[h] << ", " << t.tail[he_next(h)] << ") is not manifold";
      throw InvalidInputError(msg.str());
    }
  }
  // On the boundary keep the half-edge with no ccw neighbour: turning cw from it sweeps the star.
  for (int h = 0; h < nh; ++h) {
    const int v = t.tail[h];
    if (t.vertex_halfedge[v] < 0 || t.twin[he_prev(h)] < 0) t.vertex_halfedge[v] = h;
  }
  return t;
}

FaceComponents face_components(const Topology& t) {
  FaceComponents out;
  out.component_of_face.assign(t.num_faces, -1);
  for (int seed = 0; seed < t.num_faces; ++seed) {
    if (out.component_of_face[seed] >= 0) continue;
    out.component_of_face[seed] = out.count;
    flood_faces(t, seed, [&](int g) {
      if (out.component_of_face[g] >= 0) return false;
      out.component_of_face[g] = out.count;
      return true;
    });
    ++out.count;
  }
  return out;
}

std::vector<std::vector<int>> mesh_boundary_loops(const Topology& t) {
  std::vector<std::vector<int>> loops;
  const int nh = 3 * t.num_faces;
  std::vector<char> seen(nh, 0);
  for (int h0 = 0; h0 < nh; ++h0) {
    if (t.twin[h0] >= 0 || seen[h0]) continue;
    std::vector<int> loop;
    int h = h0;
    while (!seen[h]) {
      seen[h] = 1;
      loop.push_back(t.tail[h]);
      // Next boundary half-edge: from the head, turn ccw until the boundary. On a topology
      // that build_topology made this ends within the head's fan; a hand-made or damaged one
      // could turn forever, so the turns are bounded by the half-edge count.
      int n = he_next(h);
      for (int turns = 0; t.twin[n] >= 0; ++turns) {
        if (turns >= nh)
          throw TopologyError("mesh_boundary_loops: the faces around vertex " + std::to_string(t.tail[n]) +
                              " never reach the boundary after half-edge " + std::to_string(h) +
                              " (the twins do not form a manifold fan)");
        n = he_next(t.twin[n]);
      }
      h = n;
    }
    loops.push_back(std::move(loop));
  }
  return loops;
}

int euler_characteristic(const Topology& t) {
  int v = 0;
  for (int x : t.vertex_halfedge) v += x >= 0;
  int boundary = 0;
  for (int o : t.twin) boundary += o < 0;
  const int e = (3 * t.num_faces + boundary) / 2;
  return v - e + t.num_faces;
}

}  // namespace paragraph
