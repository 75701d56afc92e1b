#include "paragraph/segment/segmentation.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include <Eigen/Geometry>

#include "component.h"
#include "paragraph/errors.h"
#include "paragraph/fields/fields.h"
#include "paragraph/mesh/validate.h"
#include "paragraph/parallel.h"
#include "paragraph/reeb/band_regions.h"
#include "paragraph/reeb/isocontour.h"
#include "paragraph/union_find.h"

namespace paragraph {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// One component as a mesh of its own, with maps back to the whole; or the whole mesh itself,
// read in place (a mesh of one component, segmented along its edges, which never changes it).
struct ComponentMesh {
  TriMesh own;
  const TriMesh* in_place = nullptr;
  std::vector<int> face_to_input;    // local face -> input face
  std::vector<int> vertex_to_input;  // local vertex -> input vertex
  const TriMesh& mesh() const { return in_place ? *in_place : own; }
};

// Faces keep their order and corners; vertices keep their order too (a vertex-manifold mesh
// has each vertex in one component), so a mesh of one component comes out as it went in.
std::vector<ComponentMesh> split_components(const TriMesh& mesh, const FaceComponents& comps, bool may_read_in_place) {
  std::vector<ComponentMesh> out(comps.count);
  const int nv = mesh.num_vertices(), nf = mesh.num_faces();
  std::vector<int> component_of_vertex(nv, -1), local(nv, -1), faces(comps.count, 0);
  for (int f = 0; f < nf; ++f) {
    ++faces[comps.component_of_face[f]];
    for (int k = 0; k < 3; ++k) component_of_vertex[mesh.triangles(f, k)] = comps.component_of_face[f];
  }
  if (may_read_in_place && comps.count == 1 &&
      std::find(component_of_vertex.begin(), component_of_vertex.end(), -1) == component_of_vertex.end()) {
    out[0].in_place = &mesh;  // the whole mesh is the component
    out[0].vertex_to_input.resize(nv);
    std::iota(out[0].vertex_to_input.begin(), out[0].vertex_to_input.end(), 0);
    out[0].face_to_input.resize(nf);
    std::iota(out[0].face_to_input.begin(), out[0].face_to_input.end(), 0);
    return out;
  }
  for (int v = 0; v < nv; ++v) {
    const int c = component_of_vertex[v];
    if (c < 0) continue;  // unreferenced
    local[v] = static_cast<int>(out[c].vertex_to_input.size());
    out[c].vertex_to_input.push_back(v);
  }
  for (int c = 0; c < comps.count; ++c) {
    ComponentMesh& cm = out[c];
    cm.own.positions.resize(static_cast<Eigen::Index>(cm.vertex_to_input.size()), 3);
    for (size_t i = 0; i < cm.vertex_to_input.size(); ++i) cm.own.positions.row(i) = mesh.positions.row(cm.vertex_to_input[i]);
    cm.own.triangles.resize(faces[c], 3);
    cm.face_to_input.reserve(faces[c]);
    if (mesh.polygon_ids.size()) cm.own.polygon_ids.resize(faces[c]);
  }
  for (int f = 0; f < nf; ++f) {
    ComponentMesh& cm = out[comps.component_of_face[f]];
    const int i = static_cast<int>(cm.face_to_input.size());
    for (int k = 0; k < 3; ++k) cm.own.triangles(i, k) = local[mesh.triangles(f, k)];
    if (mesh.polygon_ids.size()) cm.own.polygon_ids[i] = mesh.polygon_ids[f];
    cm.face_to_input.push_back(f);
  }
  return out;
}

// Every face's and vertex's index within its own component (each belongs to one), for
// component_topology: one pair of arrays for all components, not one per component (with tens
// of thousands of components, as separate cards or parts, arrays the whole mesh's size per
// component took most of the segmentation).
struct LocalIndices {
  std::vector<int> face, vertex;
};
LocalIndices local_indices(const Topology& whole, const std::vector<ComponentMesh>& parts) {
  LocalIndices local{std::vector<int>(whole.num_faces, -1), std::vector<int>(whole.num_vertices, -1)};
  for (const ComponentMesh& cm : parts) {
    for (size_t f = 0; f < cm.face_to_input.size(); ++f) local.face[cm.face_to_input[f]] = static_cast<int>(f);
    for (size_t v = 0; v < cm.vertex_to_input.size(); ++v) local.vertex[cm.vertex_to_input[v]] = static_cast<int>(v);
  }
  return local;
}

// The topology of a component from the whole mesh's: split_components keeps the faces in order
// and their corners as they were, so only the indices are renumbered (no half-edges matched).
Topology component_topology(const Topology& whole, const ComponentMesh& cm, const LocalIndices& local) {
  Topology t;
  t.num_vertices = cm.mesh().num_vertices();
  t.num_faces = cm.mesh().num_faces();
  auto local_halfedge = [&](int h) { return h < 0 ? -1 : 3 * local.face[he_face(h)] + h % 3; };
  t.tail.resize(3 * static_cast<size_t>(t.num_faces));
  t.twin.resize(3 * static_cast<size_t>(t.num_faces));
  for (int f = 0; f < t.num_faces; ++f)
    for (int c = 0; c < 3; ++c) {
      const int h = 3 * cm.face_to_input[f] + c;
      t.tail[3 * f + c] = local.vertex[whole.tail[h]];
      t.twin[3 * f + c] = local_halfedge(whole.twin[h]);
    }
  t.vertex_halfedge.resize(t.num_vertices);
  for (int v = 0; v < t.num_vertices; ++v) t.vertex_halfedge[v] = local_halfedge(whole.vertex_halfedge[cm.vertex_to_input[v]]);
  return t;
}

Eigen::VectorXd restrict_to(const Eigen::VectorXd& f, const std::vector<int>& vertex_to_input) {
  Eigen::VectorXd out(static_cast<Eigen::Index>(vertex_to_input.size()));
  for (size_t i = 0; i < vertex_to_input.size(); ++i) out[i] = f[vertex_to_input[i]];
  return out;
}

Eigen::VectorXd component_field(const ComponentMesh& cm, const Topology& topology,
                                const FieldSpec& spec, const Eigen::VectorXd& global_field) {
  switch (spec.kind) {
    case FieldKind::Height:
    case FieldKind::Custom:
      return restrict_to(global_field, cm.vertex_to_input);
    case FieldKind::Distance: {
      fields::DistanceOptions o;
      o.center = spec.center;
      return fields::distance_field(cm.mesh(), o);
    }
    case FieldKind::Geodesic: {
      std::map<int, int> to_local;
      for (size_t i = 0; i < cm.vertex_to_input.size(); ++i) to_local[cm.vertex_to_input[i]] = static_cast<int>(i);
      std::vector<int> sources;
      for (int s : spec.sources) {
        auto it = to_local.find(s);
        if (it != to_local.end()) sources.push_back(it->second);
      }
      fields::HeatGeodesicSolver solver(cm.mesh(), topology);
      if (sources.empty()) sources = fields::farthest_point_samples(cm.mesh(), solver, 1);
      return solver.distance(sources);
    }
    case FieldKind::IntegralGeodesic: {
      fields::IntegralGeodesicOptions o;
      o.base_points = spec.base_points;
      return fields::integral_geodesic_field(cm.mesh(), topology, o);
    }
    case FieldKind::CurvatureExtrema:
      return fields::curvature_extrema_field(cm.mesh(), topology);
  }
  return {};
}

void check_field_spec(const FieldSpec& spec, const TriMesh& input) {
  if (spec.kind == FieldKind::Custom) {
    if (spec.values.size() != input.num_vertices()) {
      std::ostringstream msg;
      msg << "custom field: expected one value per vertex (" << input.num_vertices() << "), got " << spec.values.size();
      throw InvalidInputError(msg.str());
    }
    for (Eigen::Index i = 0; i < spec.values.size(); ++i)
      if (!std::isfinite(spec.values[i])) {
        std::ostringstream msg;
        msg << "custom field: value at vertex " << i << " is not finite";
        throw InvalidInputError(msg.str());
      }
  }
  for (int s : spec.sources)
    if (s < 0 || s >= input.num_vertices()) {
      std::ostringstream msg;
      msg << "geodesic sources: vertex " << s << " is out of range (mesh has " << input.num_vertices() << " vertices)";
      throw InvalidInputError(msg.str());
    }
  if (spec.base_points < 1) throw InvalidInputError("integral geodesic: base_points must be >= 1");
}

// Fills primitives and loops from seg.primitive_of_face (ids 0..count-1).
void build_shape_graph(Segmentation& seg, const Topology& topology, int count,
                       const std::vector<int>& component_of_primitive) {
  const int nf = seg.mesh.num_faces();
  // The regions of the labeling on one core, the primitives' faces and areas on the other.
  reeb::Partition part;
  run_both(
      [&]() {
        const std::vector<double> face_value = segment_detail::polygon_values(seg.mesh, seg.field, {});
        part = reeb::partition_faces(topology, seg.primitive_of_face, face_value);
      },
      [&]() {
        seg.primitives.assign(count, Primitive{});
        for (int p = 0; p < count; ++p) {
          seg.primitives[p].id = p;
          seg.primitives[p].component = component_of_primitive[p];
        }
        for (int f = 0; f < nf; ++f) seg.primitives[seg.primitive_of_face[f]].faces.push_back(f);
        for (auto& prim : seg.primitives) {
          double area = 0;
          Eigen::Vector3d weighted = Eigen::Vector3d::Zero();
          for (int f : prim.faces) {
            const Eigen::Vector3d a = seg.mesh.positions.row(seg.mesh.triangles(f, 0));
            const Eigen::Vector3d b = seg.mesh.positions.row(seg.mesh.triangles(f, 1));
            const Eigen::Vector3d c = seg.mesh.positions.row(seg.mesh.triangles(f, 2));
            const double af = 0.5 * (b - a).cross(c - a).norm();
            area += af;
            weighted += af * (a + b + c) / 3.0;
          }
          prim.area = area;
          prim.barycenter = area > 0 ? Eigen::Vector3d(weighted / area) : Eigen::Vector3d::Zero();
        }
      });
  seg.loops.clear();
  // Regions of the primitive labeling are the primitives (one each when connected).
  for (size_t r = 0; r < part.regions.size(); ++r) {
    const auto& region = part.regions[r];
    const int p = seg.primitive_of_face[region.faces.front()];
    auto& prim = seg.primitives[p];
    prim.genus += region.genus;
    for (const auto& loop : region.loops) {
      const int b = loop.neighbor >= 0 ? seg.primitive_of_face[part.regions[loop.neighbor].faces.front()] : -1;
      if (loop.neighbor >= 0 && loop.neighbor < static_cast<int>(r)) continue;  // made from the other side
      BoundaryLoop out;
      out.id = static_cast<int>(seg.loops.size());
      out.primitive_a = p;
      out.primitive_b = loop.neighbor == -2 ? -2 : b;
      out.vertices = reeb::loop_vertices(topology, loop);
      double sum = 0;
      for (int v : out.vertices) sum += seg.field[v];
      out.mean_f = out.vertices.empty() ? 0 : sum / out.vertices.size();
      prim.loops.push_back(out.id);
      if (b >= 0) seg.primitives[b].loops.push_back(out.id);
      seg.loops.push_back(std::move(out));
    }
  }
  for (auto& prim : seg.primitives) prim.type = primitive_type_for_loops(static_cast<int>(prim.loops.size()));
}

// Which band regions of the Reeb graph each primitive holds.
void attach_regions(Segmentation& seg) {
  for (auto& prim : seg.primitives) prim.regions.clear();
  for (const auto& comp : seg.components)
    for (size_t r = 0; r < comp.reeb.regions.size(); ++r) {
      const auto& faces = comp.reeb.regions[r].faces;
      if (!faces.empty()) seg.primitives[seg.primitive_of_face[faces.front()]].regions.push_back(static_cast<int>(r));
    }
}

}  // namespace

const char* to_string(FieldKind kind) {
  switch (kind) {
    case FieldKind::Height: return "height";
    case FieldKind::Distance: return "distance";
    case FieldKind::Geodesic: return "geodesic";
    case FieldKind::IntegralGeodesic: return "integral-geodesic";
    case FieldKind::CurvatureExtrema: return "curvature-extrema";
    case FieldKind::Custom: return "custom";
  }
  return "unknown";
}

const char* to_string(PrimitiveType type) {
  switch (type) {
    case PrimitiveType::Cone: return "cone";
    case PrimitiveType::Cylinder: return "cylinder";
    case PrimitiveType::Body: return "body";
  }
  return "unknown";
}

PrimitiveType primitive_type_for_loops(int k) {
  return k <= 1 ? PrimitiveType::Cone : k == 2 ? PrimitiveType::Cylinder : PrimitiveType::Body;
}

Segmentation segment_mesh(const TriMesh& input, const SegmentOptions& options) {
  if (options.levels < 0 || options.levels > 65536)
    throw InvalidInputError("levels must be between 0 and 65536, got " + std::to_string(options.levels));
  if (options.max_refinement_depth < 0) throw InvalidInputError("max_refinement_depth must be >= 0");
  Segmentation seg;
  auto t0 = Clock::now();
  ValidMesh valid = validate_mesh(input);
  check_field_spec(options.field, input);
  seg.reoriented_faces = valid.report.reoriented_faces;
  seg.boundary = options.boundary;
  seg.timings.validate_ms = ms_since(t0);

  t0 = Clock::now();
  const bool exact = options.boundary == BoundaryMode::Exact;
  // The output mesh: the validated input (along edges), or its split (exact: input vertices
  // keep their indices, inserted ones are appended, faces are regrouped per component, after
  // the components are segmented).
  seg.mesh = std::move(valid.mesh);  // valid.mesh is not read again
  const int input_vertices = seg.mesh.num_vertices(), input_faces = seg.mesh.num_faces();
  Eigen::VectorXd global_field;
  if (options.field.kind == FieldKind::Height) {
    fields::HeightOptions o;
    o.direction = options.field.axis;
    global_field = fields::height_field(seg.mesh, o);
  } else if (options.field.kind == FieldKind::Custom) {
    global_field = options.field.values;
  }
  const FaceComponents& comps = valid.components;
  std::vector<ComponentMesh> parts = split_components(seg.mesh, comps, !exact);
  // A component read in place has the whole mesh's topology.
  std::vector<Topology> own_topologies(parts.size());
  std::vector<const Topology*> topologies(parts.size());
  std::vector<Eigen::VectorXd> part_fields;
  const LocalIndices local = parts.size() == 1 && parts[0].in_place ? LocalIndices{} : local_indices(valid.topology, parts);
  for (size_t c = 0; c < parts.size(); ++c) {
    if (parts[c].in_place) {
      topologies[c] = &valid.topology;
    } else {
      own_topologies[c] = component_topology(valid.topology, parts[c], local);
      topologies[c] = &own_topologies[c];
    }
    part_fields.push_back(fields::break_ties(component_field(parts[c], *topologies[c], options.field, global_field)));
  }
  seg.timings.field_ms = ms_since(t0);

  t0 = Clock::now();
  seg.field = Eigen::VectorXd::Zero(input_vertices);
  seg.source_vertex.resize(input_vertices);
  for (int v = 0; v < input_vertices; ++v) seg.source_vertex[v] = v;
  std::vector<std::array<double, 3>> extra_points;
  std::vector<double> extra_values;
  std::vector<std::array<int, 3>> exact_faces;
  seg.primitive_of_face.assign(input_faces, -1);
  if (!exact) {
    seg.source_face.resize(input_faces);
    for (int f = 0; f < input_faces; ++f) seg.source_face[f] = f;
  }
  std::vector<int> component_of_primitive;
  std::vector<segment_detail::ComponentResult> results;
  std::vector<std::vector<int>> local_to_output_face(parts.size());
  for (size_t c = 0; c < parts.size(); ++c) {
    ComponentMesh& cm = parts[c];
    Eigen::VectorXd& f = part_fields[c];
    ComponentSummary summary;
    summary.component = static_cast<int>(c);
    summary.vertices = cm.mesh().num_vertices();
    summary.faces = cm.mesh().num_faces();
    summary.boundary_loops = static_cast<int>(mesh_boundary_loops(*topologies[c]).size());
    summary.genus = (2 - euler_characteristic(*topologies[c]) - summary.boundary_loops) / 2;
    summary.levels = reeb::contour_levels(f, options.levels);
    std::vector<int> polygon_of_face;
    if (exact) {
      std::vector<int> parent(cm.own.num_faces());
      for (int i = 0; i < cm.own.num_faces(); ++i) parent[i] = i;
      const int nv_before = cm.own.num_vertices();
      reeb::insert_isocontours(cm.own, f, summary.levels, parent);
      own_topologies[c] = build_topology(cm.own);
      for (int v = nv_before; v < cm.own.num_vertices(); ++v) {
        cm.vertex_to_input.push_back(input_vertices + static_cast<int>(extra_points.size()));
        extra_points.push_back({cm.own.positions(v, 0), cm.own.positions(v, 1), cm.own.positions(v, 2)});
        extra_values.push_back(f[v]);
      }
      std::vector<int> to_input(cm.own.num_faces());
      for (int i = 0; i < cm.own.num_faces(); ++i) to_input[i] = cm.face_to_input[parent[i]];
      cm.face_to_input = std::move(to_input);
    } else if (cm.mesh().polygon_ids.size()) {
      polygon_of_face.assign(cm.mesh().polygon_ids.data(), cm.mesh().polygon_ids.data() + cm.mesh().polygon_ids.size());
    }
    for (size_t v = 0; v < cm.vertex_to_input.size(); ++v)
      if (cm.vertex_to_input[v] < input_vertices) seg.field[cm.vertex_to_input[v]] = f[v];
    const std::vector<double> value = segment_detail::polygon_values(cm.mesh(), f, polygon_of_face);
    auto result = segment_detail::segment_component(cm.mesh(), *topologies[c], value, polygon_of_face, summary.levels,
                                                    options.max_refinement_depth, summary.genus);
    summary.levels = result.levels;
    // Output face ids for this component.
    auto& to_out = local_to_output_face[c];
    to_out.resize(cm.mesh().num_faces());
    for (int i = 0; i < cm.mesh().num_faces(); ++i) {
      if (exact) {
        to_out[i] = static_cast<int>(exact_faces.size());
        std::array<int, 3> tri;
        for (int k = 0; k < 3; ++k) tri[k] = cm.vertex_to_input[cm.mesh().triangles(i, k)];
        exact_faces.push_back(tri);
        seg.source_face.push_back(cm.face_to_input[i]);
      } else {
        to_out[i] = cm.face_to_input[i];
      }
    }
    const int base = static_cast<int>(component_of_primitive.size());
    for (int p = 0; p < result.primitive_count; ++p) {
      component_of_primitive.push_back(static_cast<int>(c));
      summary.primitives.push_back(base + p);
    }
    if (exact) seg.primitive_of_face.resize(exact_faces.size());
    for (int i = 0; i < cm.mesh().num_faces(); ++i) seg.primitive_of_face[to_out[i]] = base + result.primitive_of_face[i];
    // Region faces and loop vertices in output indices.
    summary.reeb = std::move(result.reeb);
    for (auto& region : summary.reeb.regions) {
      for (int& face : region.faces) face = to_out[face];
      for (auto& loop : region.loops)
        for (int& v : loop.vertices) v = cm.vertex_to_input[v];
    }
    for (auto& note : result.notes) seg.notes.push_back("component " + std::to_string(c) + ": " + note);
    seg.components.push_back(std::move(summary));
  }
  if (exact) {
    seg.mesh.positions.conservativeResize(input_vertices + static_cast<Eigen::Index>(extra_points.size()), 3);
    seg.field.conservativeResize(seg.mesh.positions.rows());
    for (size_t i = 0; i < extra_points.size(); ++i) {
      for (int k = 0; k < 3; ++k) seg.mesh.positions(input_vertices + i, k) = extra_points[i][k];
      seg.field[input_vertices + i] = extra_values[i];
      seg.source_vertex.push_back(-1);
    }
    seg.mesh.triangles.resize(static_cast<Eigen::Index>(exact_faces.size()), 3);
    for (size_t i = 0; i < exact_faces.size(); ++i)
      for (int k = 0; k < 3; ++k) seg.mesh.triangles(i, k) = exact_faces[i][k];
    seg.mesh.polygon_ids.resize(0);
  }
  seg.timings.reeb_ms = ms_since(t0);

  t0 = Clock::now();
  seg.topology = exact ? build_topology(seg.mesh) : std::move(valid.topology);
  build_shape_graph(seg, seg.topology, static_cast<int>(component_of_primitive.size()), component_of_primitive);
  attach_regions(seg);
  seg.timings.primitives_ms = ms_since(t0);
  return seg;
}

namespace {

// A contour that runs into one of the primitive's loops leaves a piece whose loop is part
// contour, part that loop; merge_corners then merges the piece with the primitive across it, and
// the split is refused. So the contour steps around such a loop: the primitive's faces at the
// loop's vertices (and the rest of their polygons) all go to the side that holds most of them,
// together with those of every loop that shares one of these faces (else moving one loop's
// faces would put the contour back through the next). Loops the contour keeps off are left
// alone. (CGAL's cheese: every contour of f ran into one of the 239 loops of its largest body.)
// above: the label of the faces at or above the contour; the others have the primitive's id.
void step_around_loops(const Segmentation& seg, int id, const std::vector<int>& polygon_of_face, int above,
                       std::vector<int>& label) {
  const Primitive& prim = seg.primitives[id];
  const int nv = seg.mesh.num_vertices();
  // The primitive's faces at each vertex, and the faces of each of its polygons.
  std::vector<int> start(static_cast<size_t>(nv) + 1, 0);
  for (int f : prim.faces)
    for (int c = 0; c < 3; ++c) ++start[seg.mesh.triangles(f, c) + 1];
  for (int v = 0; v < nv; ++v) start[v + 1] += start[v];
  std::vector<int> star(static_cast<size_t>(start[nv]));
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (int f : prim.faces)
      for (int c = 0; c < 3; ++c) star[fill[seg.mesh.triangles(f, c)]++] = f;
  }
  std::unordered_map<int, std::vector<int>> polygon_faces;
  if (!polygon_of_face.empty())
    for (int f : prim.faces) polygon_faces[polygon_of_face[f]].push_back(f);
  // owner[f]: the first loop (index into prim.loops) at face f; loops sharing a face are joined.
  const int loops = static_cast<int>(prim.loops.size());
  std::unordered_map<int, int> owner;
  UnionFind joined(loops);
  for (int i = 0; i < loops; ++i) {
    auto take = [&](int f) {
      const auto [at, fresh] = owner.emplace(f, i);
      if (!fresh) joined.unite(i, at->second);
      return fresh;
    };
    // A face taken before brought the rest of its polygon along then: each polygon is walked
    // once, not once per corner of it at a loop (a fan of n triangles around a loop is n^2).
    for (int v : seg.loops[prim.loops[i]].vertices)
      for (int k = start[v]; k < start[v + 1]; ++k) {
        const int f = star[k];
        if (take(f) && !polygon_of_face.empty())
          for (int g : polygon_faces[polygon_of_face[f]]) take(g);
      }
  }
  std::vector<size_t> up(static_cast<size_t>(loops), 0), all(static_cast<size_t>(loops), 0);
  for (const auto& [f, i] : owner) {
    const int root = joined.find(i);
    ++all[root];
    up[root] += label[f] == above;
  }
  for (const auto& [f, i] : owner) {
    const int root = joined.find(i);
    if (up[root] == 0 || up[root] == all[root]) continue;
    label[f] = 2 * up[root] >= all[root] ? above : id;
  }
}

// split_primitive without the final check; may leave seg inconsistent when it throws.
std::vector<int> split_unchecked(Segmentation& seg, int id, double value) {
  if (id < 0 || id >= static_cast<int>(seg.primitives.size()))
    throw InvalidInputError("split_primitive: no primitive " + std::to_string(id) + " (there are " +
                            std::to_string(seg.primitives.size()) + ")");
  const Topology& topology = seg.topology;
  std::vector<int> polygon_of_face;
  if (seg.mesh.polygon_ids.size()) polygon_of_face.assign(seg.mesh.polygon_ids.data(), seg.mesh.polygon_ids.data() + seg.mesh.polygon_ids.size());
  const std::vector<double> face_value = segment_detail::polygon_values(seg.mesh, seg.field, polygon_of_face);
  const int count = static_cast<int>(seg.primitives.size());
  std::vector<int> label = seg.primitive_of_face, group(label.size(), 0);
  int below = 0, above = 0;
  for (int f : seg.primitives[id].faces) {
    group[f] = 1;
    if (face_value[f] >= value) {
      label[f] = count;
      ++above;
    } else {
      ++below;
    }
  }
  if (below == 0 || above == 0) {
    std::ostringstream msg;
    msg << "split_primitive: the contour f = " << value << " does not cross primitive " << id;
    throw InvalidInputError(msg.str());
  }
  step_around_loops(seg, id, polygon_of_face, count, label);
  below = above = 0;
  for (int f : seg.primitives[id].faces) ++(label[f] == count ? above : below);
  if (below == 0 || above == 0) {
    std::ostringstream msg;
    msg << "split_primitive: the contour f = " << value << " crosses primitive " << id
        << " only near its loops: stepping around them leaves nothing on one side";
    throw InvalidInputError(msg.str());
  }
  int next_label = count + 1;
  const reeb::Partition part = reeb::merge_corners(topology, label, group, face_value, next_label);
  // Pieces of the split primitive become primitives: the first keeps the id. A piece that had
  // to merge with a neighbouring primitive to keep its loops whole cannot be split off.
  std::vector<int> pieces;
  for (const auto& region : part.regions) {
    const int f0 = region.faces.front();
    bool mixed = false;
    for (int f : region.faces) mixed |= group[f] != group[f0];
    if (mixed) {
      std::ostringstream msg;
      msg << "split_primitive: the contour f = " << value << " runs into the boundary of primitive " << id;
      throw InvalidInputError(msg.str());
    }
    if (group[f0] != 1) continue;
    const int pid = pieces.empty() ? id : count + static_cast<int>(pieces.size()) - 1;
    pieces.push_back(pid);
    for (int f : region.faces) seg.primitive_of_face[f] = pid;
  }
  if (pieces.size() < 2) {
    std::ostringstream msg;
    msg << "split_primitive: the contour f = " << value << " leaves primitive " << id
        << " in one piece once its boundary is kept whole";
    throw InvalidInputError(msg.str());
  }
  std::vector<int> component_of_primitive;
  for (const auto& prim : seg.primitives) component_of_primitive.push_back(prim.component);
  for (size_t i = 1; i < pieces.size(); ++i) component_of_primitive.push_back(seg.primitives[id].component);
  build_shape_graph(seg, topology, count + static_cast<int>(pieces.size()) - 1, component_of_primitive);
  attach_regions(seg);
  for (auto& comp : seg.components)
    if (comp.component == seg.primitives[id].component)
      for (size_t i = 1; i < pieces.size(); ++i) comp.primitives.push_back(pieces[i]);
  std::ostringstream note;
  note << "split primitive " << id << " along f = " << value << " into " << pieces.size() << " pieces";
  seg.notes.push_back(note.str());
  return pieces;
}

}  // namespace

namespace {

// A guarantee a segmentation misses, for check_segmentation's report and for split_primitive's
// comparison of a segmentation before and after a split.
struct Problem {
  enum class Kind { Mesh, Primitive, Genus, UnsharedLoops, Component };
  Kind kind = Kind::Mesh;
  int primitive = -1;  // Primitive and Genus
  int count = 0;       // UnsharedLoops: how many loops
  std::string text;
  bool operator==(const Problem& o) const { return kind == o.kind && primitive == o.primitive && text == o.text; }
};

std::vector<Problem> find_problems(const Segmentation& seg) {
  std::vector<Problem> problems;
  auto add = [&](Problem::Kind kind, int primitive, std::string text, int count = 0) {
    problems.push_back({kind, primitive, count, std::move(text)});
  };
  const int nf = seg.mesh.num_faces();
  if (static_cast<int>(seg.primitive_of_face.size()) != nf) {
    add(Problem::Kind::Mesh, -1, "primitive_of_face has the wrong size");
    return problems;
  }
  const Topology topology = build_topology(seg.mesh);
  if (seg.topology.tail != topology.tail || seg.topology.twin != topology.twin)
    add(Problem::Kind::Mesh, -1, "the stored topology is not that of the mesh (a refinement did not rebuild it)");
  std::vector<int> covered(nf, 0);
  for (const auto& prim : seg.primitives)
    for (int f : prim.faces) {
      if (f < 0 || f >= nf) add(Problem::Kind::Primitive, prim.id, "primitive " + std::to_string(prim.id) + " has an out-of-range face");
      else ++covered[f];
    }
  for (int f = 0; f < nf; ++f)
    if (covered[f] != 1) {
      add(Problem::Kind::Mesh, -1, "face " + std::to_string(f) + " is covered " + std::to_string(covered[f]) + " times");
      break;
    }
  const reeb::Partition part = reeb::partition_faces(topology, seg.primitive_of_face,
                                                      segment_detail::polygon_values(seg.mesh, seg.field, {}));
  std::vector<int> pieces(seg.primitives.size(), 0);
  for (const auto& region : part.regions) ++pieces[seg.primitive_of_face[region.faces.front()]];
  for (const auto& prim : seg.primitives) {
    const std::string name = "primitive " + std::to_string(prim.id);
    if (pieces[prim.id] != 1) add(Problem::Kind::Primitive, prim.id, name + " is in " + std::to_string(pieces[prim.id]) + " pieces");
    if (prim.genus != 0) add(Problem::Kind::Genus, prim.id, name + " has genus " + std::to_string(prim.genus));
    const int k = static_cast<int>(prim.loops.size());
    if (k < 1) add(Problem::Kind::Primitive, prim.id, name + " has no boundary loop");
    if (prim.type != primitive_type_for_loops(k))
      add(Problem::Kind::Primitive, prim.id, name + " has type " + to_string(prim.type) + " but " + std::to_string(k) + " loops");
  }
  const int unshared = static_cast<int>(part.dirty_loops.size());
  if (unshared > 0)
    add(Problem::Kind::UnsharedLoops, -1, std::to_string(unshared) + " boundary loops are not shared by exactly two primitives", unshared);
  for (const auto& loop : seg.loops)
    if (loop.primitive_b == -2) add(Problem::Kind::UnsharedLoops, -1, "loop " + std::to_string(loop.id) + " borders several primitives", 1);
  // Each primitive is a sphere with k holes: sum (2 - k) must equal chi of its component.
  std::map<int, int> chi_sum;
  for (const auto& prim : seg.primitives) chi_sum[prim.component] += 2 - static_cast<int>(prim.loops.size()) - 2 * prim.genus;
  for (const auto& comp : seg.components) {
    const int chi = 2 - 2 * comp.genus - comp.boundary_loops;
    if (chi_sum[comp.component] != chi)
      add(Problem::Kind::Component, -1, "component " + std::to_string(comp.component) + ": sum of (2 - k) over primitives is " +
          std::to_string(chi_sum[comp.component]) + ", expected chi = " + std::to_string(chi));
  }
  return problems;
}

}  // namespace

std::vector<int> split_primitive(Segmentation& seg, int id, double value) {
  // Work on a copy: a refused split leaves the segmentation exactly as it was.
  Segmentation trial = seg;
  const std::vector<int> pieces = split_unchecked(trial, id, value);
  std::vector<Problem> problems = find_problems(trial);
  if (!problems.empty()) {
    // A segmentation that misses a guarantee already (a handle left in a primitive) may still be
    // split: the split answers only for what it breaks. Its pieces may keep the handles of the
    // primitive they come from (by Euler's formula they never hold more); loops not shared by
    // two primitives may not grow in number (a split renumbers the loops, so they are counted);
    // every other problem must have been there before, word for word, and not be a piece's.
    // (Else one such primitive barred every split of the mesh: CGAL's cheese under the geodesic
    // field kept a chart at L2 65.)
    const std::vector<Problem> known = find_problems(seg);
    auto unshared = [](const std::vector<Problem>& list) {
      int n = 0;
      for (const Problem& p : list) n += p.kind == Problem::Kind::UnsharedLoops ? p.count : 0;
      return n;
    };
    const bool loops_kept = unshared(problems) <= unshared(known);
    auto of_piece = [&](const Problem& p) { return std::find(pieces.begin(), pieces.end(), p.primitive) != pieces.end(); };
    problems.erase(std::remove_if(problems.begin(), problems.end(), [&](const Problem& p) {
                     if (p.kind == Problem::Kind::Genus && of_piece(p)) return true;
                     if (p.kind == Problem::Kind::UnsharedLoops) return loops_kept;
                     return !of_piece(p) && std::find(known.begin(), known.end(), p) != known.end();
                   }), problems.end());
  }
  if (!problems.empty()) {
    std::ostringstream msg;
    msg << "split_primitive: splitting primitive " << id << " along f = " << value
        << " would break the segmentation's guarantees (" << problems.front().text << "); nothing was changed";
    throw InvalidInputError(msg.str());
  }
  seg = std::move(trial);
  return pieces;
}

std::vector<std::string> check_segmentation(const Segmentation& seg) {
  std::vector<std::string> texts;
  for (Problem& p : find_problems(seg)) {
    if (texts.size() == 50) break;
    texts.push_back(std::move(p.text));
  }
  return texts;
}

}  // namespace paragraph
