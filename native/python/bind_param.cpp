// The chart parameterization stage: build_atlas on a bound Segmentation, and the distortion and
// overlap measures (usable on any per-corner UVs, e.g. Blender's, for comparison).
#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <utility>

#include <pybind11/stl.h>

#include "bindings.h"
#include "paragraph/errors.h"
#include "paragraph/param/charts.h"
#include "paragraph/param/metrics.h"

namespace paragraph::python {

namespace {

using param::UVs;

template <typename Map>
typename Map::mapped_type enum_from(const Map& names, const std::string& value, const char* what) {
  auto it = names.find(value);
  if (it != names.end()) return it->second;
  std::string expected;
  for (const auto& entry : names) expected += (expected.empty() ? "'" : ", '") + entry.first + "'";
  throw InvalidInputError(std::string(what) + " must be one of " + expected + "; got '" + value +
                          "'");
}

param::WeightKind weights_from(const std::string& name) {
  static const std::map<std::string, param::WeightKind> names = {
      {"uniform", param::WeightKind::Uniform},
      {"shape-preserving", param::WeightKind::ShapePreserving},
      {"mean-value", param::WeightKind::MeanValue}};
  return enum_from(names, name, "weights");
}

param::DiskDomain disk_from(const std::string& name) {
  static const std::map<std::string, param::DiskDomain> names = {
      {"circle", param::DiskDomain::Circle}, {"square", param::DiskDomain::Square}};
  return enum_from(names, name, "disk");
}

param::ChartLayout layout_from(const std::string& name) {
  static const std::map<std::string, param::ChartLayout> names = {
      {"auto", param::ChartLayout::Auto},
      {"primitives", param::ChartLayout::Primitives},
      {"components", param::ChartLayout::Components}};
  return enum_from(names, name, "charts");
}

param::CylinderDomain cylinder_from(const std::string& name) {
  static const std::map<std::string, param::CylinderDomain> names = {
      {"square", param::CylinderDomain::Square},
      {"rectangle", param::CylinderDomain::Rectangle},
      {"annulus", param::CylinderDomain::Annulus}};
  return enum_from(names, name, "cylinder");
}

// (rows, 2) float64 that takes the rows' memory over instead of copying it (a 600k-face
// atlas's corner uvs are 28 MB).
py::array_t<double> uv_array(UVs&& uv) {
  if (uv.rows() == 0) return py::array_t<double>(std::vector<py::ssize_t>{0, 2});
  auto owned = std::make_unique<UVs>(std::move(uv));
  const double* data = owned->data();
  const auto rows = static_cast<py::ssize_t>(owned->rows());
  py::capsule owner(owned.get(), [](void* p) { delete static_cast<UVs*>(p); });
  owned.release();  // the capsule deletes it now
  return py::array_t<double>({rows, static_cast<py::ssize_t>(2)},
                             {static_cast<py::ssize_t>(2 * sizeof(double)), static_cast<py::ssize_t>(sizeof(double))}, data,
                             owner);
}

py::array_t<int> int_array(const std::vector<int>& v) {
  py::array_t<int> a(static_cast<py::ssize_t>(v.size()));
  if (!v.empty()) std::memcpy(a.mutable_data(), v.data(), sizeof(int) * v.size());
  return a;
}

py::array_t<int> pair_array(const std::vector<std::pair<int, int>>& pairs) {
  py::array_t<int> a({static_cast<py::ssize_t>(pairs.size()), static_cast<py::ssize_t>(2)});
  int* out = a.mutable_data();
  for (size_t i = 0; i < pairs.size(); ++i) {
    out[2 * i] = pairs[i].first;
    out[2 * i + 1] = pairs[i].second;
  }
  return a;
}

void fill_distortion(py::dict& d, const param::DistortionReport& r) {
  d["l2"] = r.l2;
  d["linf"] = r.linf;
  d["l2_normalized"] = r.l2_normalized;
  d["linf_normalized"] = r.linf_normalized;
  d["area_3d"] = r.area_3d;
  d["area_uv"] = r.area_uv;
  d["angle_distortion"] = r.angle_distortion;
  d["area_distortion"] = r.area_distortion;
  d["flipped"] = r.flipped;
  d["degenerate"] = r.degenerate;
}

py::dict distortion_dict(const param::DistortionReport& r) {
  py::dict d;
  fill_distortion(d, r);
  return d;
}

py::dict chart_dict(const param::Chart& c) {
  py::dict d;
  d["primitive"] = c.primitive;
  d["type"] = std::string(param::chart_kind(c));
  d["domain"] = c.domain;
  fill_distortion(d, c.distortion);
  d["injective"] = c.injectivity.injective();
  d["boundary_simple"] = c.injectivity.boundary_simple;
  d["faces"] = int_array(c.face_source);
  py::list cuts;
  for (const std::vector<int>& cut : c.cuts) cuts.append(int_array(cut));
  d["cuts"] = cuts;
  d["notes"] = c.notes;
  return d;
}

// UV rows: (rows, 2) float64, finite. Throws InvalidInputError naming the argument.
UVs uvs_from(py::handle obj, const char* name) {
  py::array a;
  try {
    a = py::module_::import("numpy").attr("asarray")(obj, "float64");
  } catch (py::error_already_set& e) {
    throw InvalidInputError(std::string(name) + " is not an array of real numbers: " + e.what());
  }
  if (a.ndim() != 2 || a.shape(1) != 2) {
    throw InvalidInputError(std::string(name) + " must have shape (k, 2), got " +
                            shape_string(a));
  }
  auto d = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
  UVs uv(d.shape(0), 2);
  if (d.size()) std::memcpy(uv.data(), d.data(), sizeof(double) * d.size());
  for (Eigen::Index i = 0; i < uv.size(); ++i) {
    if (!std::isfinite(uv.data()[i])) {
      throw InvalidInputError(std::string(name) + " has a non-finite value in row " +
                              std::to_string(i / 2));
    }
  }
  return uv;
}

std::vector<int> face_list(py::handle obj, const char* name, int num_faces) {
  Eigen::VectorXi v = indices_from(obj, name);
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (v[i] < 0 || v[i] >= num_faces) {
      throw InvalidInputError(std::string(name) + " holds face " + std::to_string(v[i]) +
                              ", outside [0, " + std::to_string(num_faces) + ")");
    }
  }
  return std::vector<int>(v.data(), v.data() + v.size());
}

}  // namespace

void bind_param(py::module_& m) {
  m.def(
      "build_atlas",
      [](SegmentationResult& result, const std::string& weights, const std::string& disk,
         const std::string& cylinder, bool center_critical_point, bool reduce_stretch, bool relax, const std::string& layout,
         int stretch_iterations, double stretch_threshold, int max_splits, double margin,
         bool rotate, int coarse_chart_vertices) {
        param::AtlasOptions options;
        options.chart.weights = weights_from(weights);
        options.chart.disk = disk_from(disk);
        options.chart.cylinder = cylinder_from(cylinder);
        options.chart.center_critical_point = center_critical_point;
        options.chart.reduce_stretch = reduce_stretch;
        options.chart.relax = relax;
        options.layout = layout_from(layout);
        options.chart.reduction.iterations = stretch_iterations;
        options.stretch_threshold = stretch_threshold;
        options.max_splits = max_splits;
        options.chart.coarse_chart_vertices = coarse_chart_vertices;
        options.pack.margin = margin;
        options.pack.rotate = rotate;
        param::Atlas atlas;
        double total_ms = 0;
        {
          // The Segmentation object is borrowed for the call (splits write into it); no other
          // Python code can reach it until we return, as the caller holds the only reference
          // that matters here.
          py::gil_scoped_release release;
          const auto start = std::chrono::steady_clock::now();
          atlas = param::build_atlas(result.seg, options);
          total_ms = std::chrono::duration<double, std::milli>(
                         std::chrono::steady_clock::now() - start).count();
        }
        py::list charts;
        for (const param::Chart& c : atlas.charts) charts.append(chart_dict(c));
        py::dict timings;
        timings["param_ms"] = atlas.param_ms;
        timings["pack_ms"] = atlas.pack_ms;
        timings["total_ms"] = total_ms;
        py::dict d;
        d["corner_uv"] = uv_array(std::move(atlas.corner_uv));
        d["seam_edges"] = pair_array(atlas.seam_edges);
        d["charts"] = charts;
        d["total"] = distortion_dict(atlas.total);
        d["notes"] = atlas.notes;
        d["timings"] = timings;
        return d;
      },
      py::arg("segmentation"), py::arg("weights") = "shape-preserving",
      py::arg("disk") = "circle", py::arg("cylinder") = "square",
      py::arg("center_critical_point") = true, py::arg("reduce_stretch") = false, py::arg("relax") = true, py::arg("charts") = "auto",
      py::arg("stretch_iterations") = 8, py::arg("stretch_threshold") = 1.1,
      py::arg("max_splits") = 16, py::arg("margin") = 0.005, py::arg("rotate") = true,
      py::arg("coarse_chart_vertices") = param::ChartOptions{}.coarse_chart_vertices,
      "Low-level build_atlas on a Segmentation (which adaptive splits modify); use "
      "paragraph.unwrap(). Returns a dict: corner_uv, seam_edges, charts, total, notes, timings.");

  m.def(
      "measure_distortion",
      [](py::object positions, py::object triangles, py::object uv_obj, bool corner_uvs,
         py::object faces_obj) {
        TriMesh mesh;
        mesh.positions = positions_from(positions, "positions");
        mesh.triangles = triangles_from(triangles, "triangles");
        const int n = mesh.num_vertices(), nf = mesh.num_faces();
        for (Eigen::Index i = 0; i < mesh.triangles.size(); ++i) {
          const int v = mesh.triangles.data()[i];
          if (v < 0 || v >= n) {
            throw InvalidInputError("triangles holds vertex " + std::to_string(v) + " in face " +
                                    std::to_string(i / 3) + ", outside [0, " +
                                    std::to_string(n) + ")");
          }
        }
        UVs uv = uvs_from(uv_obj, "uv");
        const Eigen::Index rows = corner_uvs ? 3 * static_cast<Eigen::Index>(nf) : n;
        if (uv.rows() != rows) {
          throw InvalidInputError(std::string("uv must have ") +
                                  (corner_uvs ? "one row per corner: shape (" : "one row per vertex: shape (") +
                                  std::to_string(rows) + ", 2), got (" +
                                  std::to_string(uv.rows()) + ", 2)");
        }
        std::vector<int> faces;
        if (!faces_obj.is_none()) faces = face_list(faces_obj, "faces", nf);
        param::DistortionReport report;
        {
          py::gil_scoped_release release;
          report = param::measure_distortion(mesh, uv, corner_uvs, faces);
        }
        return distortion_dict(report);
      },
      py::arg("positions"), py::arg("triangles"), py::arg("uv"), py::arg("corner_uvs") = true,
      py::arg("faces") = py::none(),
      "Distortion of a parameterization (no mesh validation; triangles as given). Returns a "
      "dict: l2, linf, l2_normalized, linf_normalized, area_3d, area_uv, angle_distortion, "
      "area_distortion, flipped, degenerate.");

  m.def(
      "atlas_overlaps",
      [](py::object corner_uv_obj, py::object chart_faces_obj) {
        UVs corner_uv = uvs_from(corner_uv_obj, "corner_uv");
        if (corner_uv.rows() % 3) {
          throw InvalidInputError("corner_uv must have 3 rows per triangle, got " +
                                  std::to_string(corner_uv.rows()) + " rows");
        }
        const int nf = static_cast<int>(corner_uv.rows() / 3);
        std::vector<std::vector<int>> chart_faces;
        for (py::handle faces : chart_faces_obj) chart_faces.push_back(face_list(faces, "chart_faces[i]", nf));
        std::vector<std::pair<int, int>> pairs;
        bool overlaps = false;
        {
          py::gil_scoped_release release;
          overlaps = param::atlas_overlaps(corner_uv, chart_faces, &pairs);
        }
        return py::make_tuple(overlaps, pair_array(pairs));
      },
      py::arg("corner_uv"), py::arg("chart_faces"),
      "(overlaps, pairs): whether triangles of the given charts overlap with positive area in "
      "uv, and the (chart, chart) pairs found.");
}

}  // namespace paragraph::python
