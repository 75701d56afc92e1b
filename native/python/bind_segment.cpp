// The segmentation stage: segment_mesh, the Segmentation result, split and check.
#include <chrono>
#include <cstring>
#include <map>

#include <pybind11/stl.h>

#include "bindings.h"
#include "paragraph/errors.h"
#include "paragraph/segment/segmentation.h"
#include "paragraph/report/json.h"

namespace paragraph::python {

namespace {

// What segment() returns (declared in bindings.h, shared with bind_param.cpp).
using Result = SegmentationResult;

py::array_t<int> int_array(const std::vector<int>& v) {
  py::array_t<int> a(static_cast<py::ssize_t>(v.size()));
  if (!v.empty()) std::memcpy(a.mutable_data(), v.data(), sizeof(int) * v.size());
  return a;
}

py::array_t<double> double_array(const Eigen::VectorXd& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  if (v.size()) std::memcpy(a.mutable_data(), v.data(), sizeof(double) * v.size());
  return a;
}

py::list int_list(const std::vector<int>& v) {
  py::list l;
  for (int x : v) l.append(x);
  return l;
}

const char* side_string(reeb::LoopSide side) {
  switch (side) {
    case reeb::LoopSide::Lower: return "lower";
    case reeb::LoopSide::Upper: return "upper";
    case reeb::LoopSide::MeshBoundary: return "mesh-boundary";
  }
  return "unknown";
}

FieldKind field_kind_from(const std::string& name) {
  static const std::map<std::string, FieldKind> kinds = {
      {"height", FieldKind::Height},
      {"distance", FieldKind::Distance},
      {"geodesic", FieldKind::Geodesic},
      {"integral-geodesic", FieldKind::IntegralGeodesic},
      {"curvature-extrema", FieldKind::CurvatureExtrema},
      {"custom", FieldKind::Custom}};
  auto it = kinds.find(name);
  if (it == kinds.end()) {
    throw InvalidInputError("field must be one of height, distance, geodesic, "
                            "integral-geodesic, curvature-extrema, custom; got '" + name + "'");
  }
  return it->second;
}

BoundaryMode boundary_from(const std::string& name) {
  if (name == "edges") return BoundaryMode::AlongEdges;
  if (name == "exact") return BoundaryMode::Exact;
  throw InvalidInputError("boundary must be 'edges' or 'exact', got '" + name + "'");
}

Eigen::Vector3d vector3_from(py::handle obj, const char* name) {
  Eigen::VectorXd v = values_from(obj, name);
  if (v.size() != 3) {
    throw InvalidInputError(std::string(name) + " must have shape (3,), got (" +
                            std::to_string(v.size()) + ",)");
  }
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

py::dict primitive_dict(const Primitive& p) {
  py::dict d;
  d["id"] = p.id;
  d["component"] = p.component;
  d["type"] = std::string(to_string(p.type));
  d["faces"] = int_array(p.faces);
  d["loops"] = int_list(p.loops);
  d["genus"] = p.genus;
  d["area"] = p.area;
  d["barycenter"] = py::make_tuple(p.barycenter.x(), p.barycenter.y(), p.barycenter.z());
  d["regions"] = int_list(p.regions);
  return d;
}

py::dict loop_dict(const BoundaryLoop& l) {
  py::dict d;
  d["id"] = l.id;
  d["primitive_a"] = l.primitive_a;
  d["primitive_b"] = l.primitive_b;
  d["vertices"] = int_array(l.vertices);
  d["mean_f"] = l.mean_f;
  return d;
}

py::dict reeb_dict(const reeb::ReebGraph& g) {
  py::list regions;
  for (const reeb::Region& r : g.regions) {
    py::list loops;
    for (const reeb::RegionLoop& l : r.loops) {
      py::dict ld;
      ld["vertices"] = int_array(l.vertices);
      ld["side"] = side_string(l.side);
      ld["neighbor"] = l.neighbor;
      loops.append(ld);
    }
    py::dict rd;
    rd["faces"] = int_array(r.faces);
    rd["loops"] = loops;
    rd["genus"] = r.genus;
    rd["f_min"] = r.f_min;
    rd["f_max"] = r.f_max;
    rd["kind"] = std::string(reeb::to_string(r.kind));
    regions.append(rd);
  }
  py::list nodes;
  for (const reeb::ReebNode& n : g.nodes) {
    py::dict nd;
    nd["region"] = n.region;
    nd["kind"] = std::string(reeb::to_string(n.kind));
    nodes.append(nd);
  }
  py::list arcs;
  for (const reeb::ReebArc& a : g.arcs) {
    py::dict ad;
    ad["node_a"] = a.node_a;
    ad["node_b"] = a.node_b;
    ad["regions"] = int_list(a.regions);
    arcs.append(ad);
  }
  py::dict d;
  d["regions"] = regions;
  d["nodes"] = nodes;
  d["arcs"] = arcs;
  d["cycles"] = g.cycles;
  return d;
}

py::dict component_dict(const ComponentSummary& c) {
  py::dict d;
  d["component"] = c.component;
  d["vertices"] = c.vertices;
  d["faces"] = c.faces;
  d["boundary_loops"] = c.boundary_loops;
  d["genus"] = c.genus;
  d["levels"] = py::cast(c.levels);
  d["reeb"] = reeb_dict(c.reeb);
  d["primitives"] = int_list(c.primitives);
  return d;
}

}  // namespace

void bind_segment(py::module_& m) {
  py::class_<Result> cls(m, "Segmentation",
                               "Result of paragraph.segment(): primitives (cones, cylinders, "
                               "bodies), their boundary loops and the Extended Reeb graph of "
                               "each component. Face and vertex indices refer to `triangles` / "
                               "`positions` of this object (equal to the input in 'edges' mode; "
                               "use source_face / source_vertex to map back). Each property "
                               "access builds a new Python object; bind it to a local in loops.");
  cls.def_property_readonly(
         "positions",
         [](const Result& r_) {
    const Segmentation& s = r_.seg;
           py::array_t<double> a({static_cast<py::ssize_t>(s.mesh.positions.rows()),
                                  static_cast<py::ssize_t>(3)});
           if (s.mesh.positions.size())
             std::memcpy(a.mutable_data(), s.mesh.positions.data(),
                         sizeof(double) * s.mesh.positions.size());
           return a;
         },
         "float64 (n, 3): vertices of the segmented mesh.")
      .def_property_readonly(
          "triangles",
          [](const Result& r_) {
    const Segmentation& s = r_.seg;
            py::array_t<int> a({static_cast<py::ssize_t>(s.mesh.triangles.rows()),
                                static_cast<py::ssize_t>(3)});
            if (s.mesh.triangles.size())
              std::memcpy(a.mutable_data(), s.mesh.triangles.data(),
                          sizeof(int) * s.mesh.triangles.size());
            return a;
          },
          "int32 (m, 3): consistently oriented triangles of the segmented mesh.")
      .def_property_readonly(
          "primitive_of_face", [](const Result& r_) {
    const Segmentation& s = r_.seg; return int_array(s.primitive_of_face); },
          "int32 (m,): primitive id of each face.")
      .def_property_readonly(
          "source_face", [](const Result& r_) {
    const Segmentation& s = r_.seg; return int_array(s.source_face); },
          "int32 (m,): input face of each face.")
      .def_property_readonly(
          "source_vertex", [](const Result& r_) {
    const Segmentation& s = r_.seg; return int_array(s.source_vertex); },
          "int32 (n,): input vertex of each vertex, -1 for vertices inserted in 'exact' mode.")
      .def_property_readonly(
          "field", [](const Result& r_) {
    const Segmentation& s = r_.seg; return double_array(s.field); },
          "float64 (n,): the mapping function f per vertex, ties broken.")
      .def_property_readonly(
          "primitives",
          [](const Result& r_) {
    const Segmentation& s = r_.seg;
            py::list l;
            for (const Primitive& p : s.primitives) l.append(primitive_dict(p));
            return l;
          },
          "list of dicts: id, component, type ('cone'|'cylinder'|'body'), faces (int32 array), "
          "loops, genus, area, barycenter, regions.")
      .def_property_readonly(
          "loops",
          [](const Result& r_) {
    const Segmentation& s = r_.seg;
            py::list l;
            for (const BoundaryLoop& b : s.loops) l.append(loop_dict(b));
            return l;
          },
          "list of dicts: id, primitive_a, primitive_b (-1 on the mesh boundary), vertices "
          "(int32 array, primitive_a on the left), mean_f.")
      .def_property_readonly(
          "components",
          [](const Result& r_) {
    const Segmentation& s = r_.seg;
            py::list l;
            for (const ComponentSummary& c : s.components) l.append(component_dict(c));
            return l;
          },
          "list of dicts per connected component: component, vertices, faces, boundary_loops, "
          "genus, levels, primitives, reeb (dict: regions, nodes with kind strings, arcs, "
          "cycles).")
      .def_property_readonly(
          "cycles",
          [](const Result& r_) {
    const Segmentation& s = r_.seg;
            int total = 0;
            for (const ComponentSummary& c : s.components) total += c.reeb.cycles;
            return total;
          },
          "Independent cycles of the Reeb graphs, summed over components (the genus on closed "
          "surfaces).")
      .def_property_readonly(
          "counts",
          [](const Result& r_) {
    const Segmentation& s = r_.seg;
            py::dict d;
            d["cone"] = 0;
            d["cylinder"] = 0;
            d["body"] = 0;
            for (const Primitive& p : s.primitives) {
              const char* key = to_string(p.type);
              d[key] = d[key].cast<int>() + 1;
            }
            return d;
          },
          "dict: number of primitives of each type.")
      .def_property_readonly(
          "shape_graph",
          [](const Result& r_) {
    const Segmentation& s = r_.seg;
            py::list l;
            for (const BoundaryLoop& b : s.loops)
              if (b.primitive_b >= 0) l.append(py::make_tuple(b.primitive_a, b.primitive_b, b.id));
            return l;
          },
          "list of (primitive_a, primitive_b, loop id): adjacency of primitives, one entry per "
          "shared loop (a multigraph).")
      .def_property_readonly(
          "reoriented_faces", [](const Result& r) { return r.seg.reoriented_faces; },
          "Faces flipped so that each component is consistently oriented.")
      .def_property_readonly(
          "notes", [](const Result& r) { return r.seg.notes; },
          "list of str: what refinement or cutting did.")
      .def_property_readonly(
          "timings",
          [](const Result& r_) {
    const Segmentation& s = r_.seg;
            py::dict d;
            d["validate_ms"] = s.timings.validate_ms;
            d["field_ms"] = s.timings.field_ms;
            d["reeb_ms"] = s.timings.reeb_ms;
            d["primitives_ms"] = s.timings.primitives_ms;
            return d;
          },
          "dict of stage timings in milliseconds.")
      .def(
          "check", [](const Result& r) { return check_segmentation(r.seg); },
           "Checks the guarantees (partition, genus 0, loop counts); returns a list of "
           "violations, empty if none.")
      .def(
          "split_primitive",
          [](Result& r_, int id, double value) {
            Segmentation& s = r_.seg;
            py::gil_scoped_release release;
            return split_primitive(s, id, value);
          },
          py::arg("id"), py::arg("value"),
          "Splits primitive `id` along the iso-contour f = value; returns the ids of the pieces "
          "(the first keeps `id`). Raises InvalidInputError if the contour misses it.")
      .def(
          "report_json",
          [](const Result& r) {
            report::ReportContext context;
            context.options = r.options;
            context.total_ms = r.total_ms;
            return report::segmentation_report_json(r.seg, r.input, context);
          },
          "The segmentation report as a JSON string (format: docs/report.md).")
      .def(
          "polygon_labels",
          [](const Result& r) {
            int split = 0;
            std::vector<int> labels = report::polygon_labels(r.seg, r.input, &split);
            return py::make_tuple(int_array(labels), split);
          },
          "(labels, split): the primitive of every input polygon (the one holding most of its "
          "area; -1 for an unused polygon id), int32 in polygon-id order, and how many polygons "
          "span two or more primitives.")
      .def(
          "primitive_colors",
          [](const Result& r) {
            std::vector<report::Color> colors = report::primitive_colors(r.seg);
            py::array_t<unsigned char> a(
                {static_cast<py::ssize_t>(colors.size()), static_cast<py::ssize_t>(3)});
            if (!colors.empty())
              std::memcpy(a.mutable_data(), colors.data(), 3 * colors.size());
            return a;
          },
          "uint8 (k, 3): one RGB color per primitive id (cones warm, cylinders green, bodies "
          "blue).")
      .def("__repr__", [](const Result& r_) {
    const Segmentation& s = r_.seg;
        int cones = 0, cylinders = 0, bodies = 0, cycles = 0;
        for (const Primitive& p : s.primitives) {
          cones += p.type == PrimitiveType::Cone;
          cylinders += p.type == PrimitiveType::Cylinder;
          bodies += p.type == PrimitiveType::Body;
        }
        for (const ComponentSummary& c : s.components) cycles += c.reeb.cycles;
        return "<paragraph.Segmentation: " + std::to_string(s.mesh.num_faces()) + " faces, " +
               std::to_string(cones) + " cones, " + std::to_string(cylinders) + " cylinders, " +
               std::to_string(bodies) + " bodies, " + std::to_string(cycles) + " cycles>";
      });

  m.def(
      "segment_mesh",
      [](py::object positions, py::object triangles, py::object polygon_ids,
         const std::string& field, py::object axis, py::object center, py::object sources,
         int base_points, py::object custom_field, int levels, const std::string& boundary,
         int max_refinement_depth) {
        TriMesh input = mesh_from(positions, triangles, polygon_ids);
        SegmentOptions options;
        options.field.kind = field_kind_from(field);
        if (!axis.is_none()) options.field.axis = vector3_from(axis, "axis");
        if (!center.is_none()) options.field.center = vector3_from(center, "center");
        if (!sources.is_none()) {
          Eigen::VectorXi s = indices_from(sources, "sources");
          options.field.sources.assign(s.data(), s.data() + s.size());
        }
        options.field.base_points = base_points;
        if (!custom_field.is_none()) options.field.values = values_from(custom_field, "custom_field");
        options.levels = levels;
        options.boundary = boundary_from(boundary);
        options.max_refinement_depth = max_refinement_depth;
        Result result;
        {
          py::gil_scoped_release release;
          const auto start = std::chrono::steady_clock::now();
          result.seg = segment_mesh(input, options);
          result.total_ms = std::chrono::duration<double, std::milli>(
                                std::chrono::steady_clock::now() - start).count();
        }
        result.input = std::move(input);
        result.options = std::move(options);
        return result;
      },
      py::arg("positions"), py::arg("triangles"), py::arg("polygon_ids") = py::none(),
      py::arg("field") = "height", py::arg("axis") = py::none(), py::arg("center") = py::none(),
      py::arg("sources") = py::none(), py::arg("base_points") = 24,
      py::arg("custom_field") = py::none(), py::arg("levels") = 16,
      py::arg("boundary") = "edges", py::arg("max_refinement_depth") = 5,
      "Low-level segment_mesh; use paragraph.segment(), which validates the options.");
}

}  // namespace paragraph::python
