#pragma once
// The segmentation stage (paper, Section 2): mesh -> field f -> Extended Reeb graph ->
// primitives (cones, cylinders, bodies) and the shape graph of their adjacency.
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "paragraph/mesh/mesh.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/reeb/reeb_graph.h"

namespace paragraph {

enum class FieldKind { Height, Distance, Geodesic, IntegralGeodesic, CurvatureExtrema, Custom };
// The CLI's name of a field kind: "height", "distance", "geodesic", "integral-geodesic", ...
const char* to_string(FieldKind kind);

struct FieldSpec {
  FieldKind kind = FieldKind::Height;
  std::optional<Eigen::Vector3d> axis;    // Height: direction (default: longest bbox axis)
  std::optional<Eigen::Vector3d> center;  // Distance: point (default: area barycenter)
  std::vector<int> sources;               // Geodesic: input vertex indices (default: one
                                          // farthest-point seed per component)
  int base_points = 24;                   // IntegralGeodesic
  Eigen::VectorXd values;                 // Custom: one value per input vertex
};

enum class BoundaryMode {
  AlongEdges,  // region boundaries follow existing edges; the mesh is untouched
  Exact,       // iso-contour vertices are inserted and triangles split (paper, Figure 5)
};

struct SegmentOptions {
  FieldSpec field;
  int levels = 16;  // contour levels per component, about uniform over its range of f (contour_levels)
  BoundaryMode boundary = BoundaryMode::AlongEdges;
  int max_refinement_depth = 5;  // sub-level halvings tried inside a band that holds a handle
};

enum class PrimitiveType { Cone, Cylinder, Body };
const char* to_string(PrimitiveType type);
PrimitiveType primitive_type_for_loops(int boundary_loops);

struct Primitive {
  int id = -1;
  int component = -1;
  PrimitiveType type = PrimitiveType::Cone;
  std::vector<int> faces;       // faces of Segmentation::mesh
  std::vector<int> loops;       // indices into Segmentation::loops
  int genus = 0;
  double area = 0.0;
  Eigen::Vector3d barycenter = Eigen::Vector3d::Zero();  // area-weighted
  std::vector<int> regions;     // band regions merged into it (indices into component regions)
};

// A boundary loop of one or two primitives: a contour shared by two primitives, or a loop of
// the mesh boundary (primitive_b == -1). Vertices are ordered with primitive_a on the left.
struct BoundaryLoop {
  int id = -1;
  int primitive_a = -1;
  int primitive_b = -1;
  std::vector<int> vertices;  // vertices of Segmentation::mesh
  double mean_f = 0.0;
};

struct ComponentSummary {
  int component = -1;
  int vertices = 0;
  int faces = 0;
  int boundary_loops = 0;
  int genus = 0;                 // (2 - chi - b) / 2
  std::vector<double> levels;    // contour levels used (before local refinement)
  reeb::ReebGraph reeb;          // Extended Reeb graph of this component
  std::vector<int> primitives;   // ids
};

struct StageTimings {
  double validate_ms = 0, field_ms = 0, reeb_ms = 0, primitives_ms = 0;
};

struct Segmentation {
  BoundaryMode boundary = BoundaryMode::AlongEdges;  // the mode it was made in
  TriMesh mesh;                  // validated input, consistently oriented (split in Exact mode)
  Topology topology;             // of mesh: whatever refines mesh rebuilds it
  std::vector<int> source_face;  // per face of mesh: its face in the input
  std::vector<int> source_vertex;  // per vertex of mesh: input vertex, or -1 if inserted
  Eigen::VectorXd field;         // per vertex of mesh, ties broken
  std::vector<int> primitive_of_face;
  std::vector<Primitive> primitives;
  std::vector<BoundaryLoop> loops;
  std::vector<ComponentSummary> components;
  int reoriented_faces = 0;
  std::vector<std::string> notes;  // what refinement or cutting did, in words
  StageTimings timings;
};

// Validates the input (InvalidInputError on bad input), computes the field per component and
// segments each component. Guarantees on return: every primitive is connected, genus 0, has
// k >= 1 loops and type matching k; primitives partition the faces; every contour loop is shared
// by exactly two primitives.
Segmentation segment_mesh(const TriMesh& input, const SegmentOptions& options = {});

// Splits primitive `id` along the iso-contour f = value (paper, Section 3.3). The pieces replace
// it (the first keeps its id, others are appended), loops are updated, and the ids of the
// pieces are returned. Throws InvalidInputError if the contour does not cross the primitive.
std::vector<int> split_primitive(Segmentation& segmentation, int id, double value);

// Consistency check of the guarantees above; returns a list of violations (empty if none).
std::vector<std::string> check_segmentation(const Segmentation& segmentation);

}  // namespace paragraph
