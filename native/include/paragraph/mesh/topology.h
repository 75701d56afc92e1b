#pragma once
// Half-edge connectivity over a TriMesh, stored as flat arrays. Half-edge h = 3*f + c runs from
// triangles(f, c) to triangles(f, (c+1) % 3), so face, next and prev are arithmetic.
#include <vector>

#include "paragraph/mesh/mesh.h"
#include "paragraph/parallel.h"

namespace paragraph {

struct Topology {
  int num_vertices = 0;
  int num_faces = 0;
  std::vector<int> tail;             // 3F: start vertex of each half-edge
  std::vector<int> twin;             // 3F: opposite half-edge, -1 on the mesh boundary
  std::vector<int> vertex_halfedge;  // #V: an outgoing half-edge, -1 for unreferenced vertices.
                                     // On the boundary it is the first one counter-clockwise,
                                     // so turning clockwise from it (he_rotate_cw) sweeps the
                                     // whole star.
};

inline int he_face(int h) { return h / 3; }
inline int he_next(int h) { return h - h % 3 + (h % 3 + 1) % 3; }
inline int he_prev(int h) { return h - h % 3 + (h % 3 + 2) % 3; }
inline int he_head(const Topology& t, int h) { return t.tail[he_next(h)]; }

// Next outgoing half-edge around the tail vertex of h, turning clockwise (towards the face on
// the right of h); -1 when the boundary is reached.
inline int he_rotate_cw(const Topology& t, int h) {
  const int o = t.twin[h];
  return o < 0 ? -1 : he_next(o);
}
// Counter-clockwise counterpart; -1 when the boundary is reached.
inline int he_rotate_ccw(const Topology& t, int h) { return t.twin[he_prev(h)]; }

// Builds connectivity in O(V + F). Precondition: the mesh is edge-manifold and consistently
// oriented (validate_mesh guarantees it); otherwise throws InvalidInputError.
Topology build_topology(const TriMesh& mesh);

// The topology of a mesh made from another by taking some of its faces (corners in the same
// order) and splitting vertices: each half-edge h can only pair with the image of the twin it
// had there, candidate(h) (-1 for none), and does where the two still join the same two
// vertices. The same result as build_topology(mesh), in one pass without matching. candidate
// is called from two threads at once.
template <typename Candidate>
Topology derived_topology(const TriMesh& mesh, Candidate&& candidate) {
  Topology t;
  t.num_vertices = mesh.num_vertices();
  t.num_faces = mesh.num_faces();
  const int nh = 3 * t.num_faces;
  const int* corners = mesh.triangles.data();  // row-major: corner c of face f is corners[3f + c]
  t.tail.assign(corners, corners + nh);
  t.twin.assign(nh, -1);
  // Each half-edge's twin on its own (candidate reads only), so on both cores.
  for_each_in_halves(0, nh, [&](int h, int) {
    const int o = candidate(h);
    if (o >= 0 && t.tail[o] == t.tail[he_next(h)] && t.tail[he_next(o)] == t.tail[h]) t.twin[h] = o;
  });
  t.vertex_halfedge.assign(t.num_vertices, -1);
  for (int h = 0; h < nh; ++h) {  // the same choice as build_topology
    const int v = t.tail[h];
    if (t.vertex_halfedge[v] < 0 || t.twin[he_prev(h)] < 0) t.vertex_halfedge[v] = h;
  }
  return t;
}

// Flood fill over shared edges from face seed (which the caller has entered): enter(g) is asked
// for every face g across an edge of a face entered, and returns whether g is entered now (so
// it decides both which faces may be crossed into and which were seen).
template <typename Enter>
void flood_faces(const Topology& t, int seed, Enter&& enter) {
  std::vector<int> stack{seed};
  while (!stack.empty()) {
    const int f = stack.back();
    stack.pop_back();
    for (int c = 0; c < 3; ++c) {
      const int o = t.twin[3 * f + c];
      if (o >= 0 && enter(he_face(o))) stack.push_back(he_face(o));
    }
  }
}

// Connected components over shared edges: component id per face, and their count.
struct FaceComponents {
  std::vector<int> component_of_face;
  int count = 0;
};
FaceComponents face_components(const Topology& topology);

// Mesh boundary loops as ordered vertex lists, each oriented like the faces beside it.
std::vector<std::vector<int>> mesh_boundary_loops(const Topology& topology);

// Euler characteristic V - E + F over referenced vertices.
int euler_characteristic(const Topology& topology);

}  // namespace paragraph
