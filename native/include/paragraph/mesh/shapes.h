#pragma once
// Synthetic shapes built in code, for tests and benchmarks. Unless stated otherwise a shape is a
// manifold triangle mesh without degenerate faces, every closed shape consistently oriented with
// outward normals. Sizes below a shape's minimum throw InvalidInputError.
#include "paragraph/mesh/mesh.h"

namespace paragraph {

// Sphere of the given radius centred at the origin, poles on the z axis. rings >= 2 latitude
// bands, segments >= 3. V = (rings - 1) * segments + 2, F = 2 * (rings - 1) * segments. Genus 0.
TriMesh uv_sphere(int rings, int segments, double radius = 1.0);

// A "standing" torus: its axis of revolution (the axis through the hole) is the x axis, and its
// centre circle of radius R lies in the yz plane. The height z therefore has exactly four critical
// points: a minimum, two saddles and a maximum. bbox: x in [-r, r], y and z in [-(R+r), R+r].
// nu >= 3 segments around the axis, nv >= 3 around the tube; 0 < r < R. V = nu*nv, F = 2*nu*nv.
TriMesh torus(double R, double r, int nu, int nv);

// torus(1, 0.4, 16 * 2^level, 8 * 2^level): 256 * 4^level faces (level 6 = 1,048,576 faces).
// level in [0, 7].
TriMesh subdivided_torus(int level);

// Closed genus-g surface: g tori (R = 1, r = 0.35, hole axis along z) centred on the x axis at
// spacing 2R so that neighbours touch, blended by a smooth union and polygonized by marching
// tetrahedra with welded vertices. resolution = grid cells per torus diameter 2(R + r), >= 16;
// the surface has roughly 15 * resolution^2 * genus triangles (genus 2 at 32: ~30k). genus in
// [1, 32], resolution in [16, 1024]. Vertices lie on grid edges, so triangles can be slivers.
TriMesh genus_surface(int genus, int resolution = 32);
// genus_surface(2, resolution).
TriMesh double_torus(int resolution = 32);

// Open cylinder of radius 1 around the z axis, z in [0, 2]: rings >= 1 bands of quads (rings + 1
// vertex circles), segments >= 3. Two boundary loops, genus 0; normals outward.
TriMesh open_cylinder(int rings, int segments);

// Unit disk in the z = 0 plane, normals +z: a centre vertex and rings >= 1 circles of segments >= 3
// vertices. One boundary loop.
TriMesh disk(int rings, int segments);

// Two disjoint unit spheres (centres (-1.5, 0, 0) and (1.5, 0, 0)): two components.
TriMesh two_spheres();

// --- Broken shapes, for validation tests ------------------------------------------------------

// Two closed cones sharing their apex vertex 0 (base caps included): a non-manifold vertex whose
// star is two separate fans. Otherwise valid.
TriMesh pinched_cones();

// A planar strip of four triangles where face 2 has three collinear vertices (zero area).
// Otherwise a valid disk.
TriMesh with_degenerate_face();

// Three triangles sharing edge (0, 1): a non-manifold edge.
TriMesh with_non_manifold_edge();

// A Moebius strip of 24 quads (48 triangles): non-orientable, otherwise manifold with one
// boundary loop.
TriMesh mobius_strip();

}  // namespace paragraph
