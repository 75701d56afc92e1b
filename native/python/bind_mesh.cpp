// Arrays in and out, mesh file reading and validation.
#include <climits>
#include <cstring>
#include <sstream>

#include <pybind11/stl.h>

#include "bindings.h"
#include "paragraph/errors.h"
#include "paragraph/mesh/io.h"
#include "paragraph/mesh/triangulate.h"
#include "paragraph/mesh/validate.h"

namespace paragraph::python {

namespace {

py::array as_numpy(py::handle obj, const char* name) {
  if (obj.is_none()) throw InvalidInputError(std::string(name) + " is None, expected an array");
  try {
    return py::module_::import("numpy").attr("asarray")(obj);
  } catch (py::error_already_set& e) {
    throw InvalidInputError(std::string(name) + " is not array-like: " + e.what());
  }
}

void check_kind(const py::array& a, const char* name, const char* kinds, const char* expected) {
  if (a.size() == 0) return;  // an empty list comes in as float64; the shape check decides
  const char kind = a.dtype().kind();
  if (!std::strchr(kinds, kind)) {
    throw InvalidInputError(std::string(name) + " must hold " + expected + ", got dtype " +
                            py::str(a.dtype()).cast<std::string>());
  }
}

void check_rows_of_3(const py::array& a, const char* name, const char* rows) {
  if (a.ndim() != 2 || a.shape(1) != 3) {
    throw InvalidInputError(std::string(name) + " must have shape (" + rows + ", 3), got " +
                            shape_string(a));
  }
}

// int64 copy of an integer array, with every value checked to fit int32.
py::array_t<long long, py::array::c_style> int64_checked(const py::array& a, const char* name) {
  auto wide = py::array_t<long long, py::array::c_style | py::array::forcecast>::ensure(a);
  if (!wide) throw InvalidInputError(std::string(name) + " cannot be converted to integers");
  const long long* data = wide.data();
  for (py::ssize_t i = 0; i < wide.size(); ++i) {
    if (data[i] < INT_MIN || data[i] > INT_MAX) {
      std::ostringstream s;
      s << name << " holds " << data[i] << " at flat index " << i << ", outside the int32 range";
      throw InvalidInputError(s.str());
    }
  }
  if (a.dtype().kind() == 'u' && a.dtype().itemsize() == 8) {
    // forcecast wraps uint64 values above INT64_MAX to negatives; those are caught above only if
    // they land outside int32, so check the original too.
    auto orig = py::array_t<unsigned long long, py::array::c_style>::ensure(a);
    for (py::ssize_t i = 0; orig && i < orig.size(); ++i) {
      if (orig.data()[i] > static_cast<unsigned long long>(INT_MAX)) {
        throw InvalidInputError(std::string(name) + " holds a value outside the int32 range");
      }
    }
  }
  return wide;
}

}  // namespace

std::string shape_string(const py::array& a) {
  std::ostringstream s;
  s << '(';
  for (py::ssize_t d = 0; d < a.ndim(); ++d) {
    if (d) s << ", ";
    s << a.shape(d);
  }
  if (a.ndim() == 1) s << ',';
  s << ')';
  return s.str();
}

Positions positions_from(py::handle obj, const char* name) {
  py::array a = as_numpy(obj, name);
  check_kind(a, name, "fiu", "real numbers");
  check_rows_of_3(a, name, "n");
  auto d = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
  if (!d) throw InvalidInputError(std::string(name) + " cannot be converted to float64");
  Positions p(d.shape(0), 3);
  if (d.size()) std::memcpy(p.data(), d.data(), sizeof(double) * d.size());
  return p;
}

Triangles triangles_from(py::handle obj, const char* name) {
  py::array a = as_numpy(obj, name);
  check_kind(a, name, "iu", "integers");
  check_rows_of_3(a, name, "m");
  auto w = int64_checked(a, name);
  Triangles t(w.shape(0), 3);
  for (py::ssize_t i = 0; i < w.size(); ++i) t.data()[i] = static_cast<int>(w.data()[i]);
  return t;
}

Eigen::VectorXi indices_from(py::handle obj, const char* name) {
  py::array a = as_numpy(obj, name);
  check_kind(a, name, "iu", "integers");
  if (a.ndim() != 1) {
    throw InvalidInputError(std::string(name) + " must be one-dimensional, got shape " +
                            shape_string(a));
  }
  auto w = int64_checked(a, name);
  Eigen::VectorXi v(w.size());
  for (py::ssize_t i = 0; i < w.size(); ++i) v[i] = static_cast<int>(w.data()[i]);
  return v;
}

Eigen::VectorXd values_from(py::handle obj, const char* name) {
  py::array a = as_numpy(obj, name);
  check_kind(a, name, "fiu", "real numbers");
  if (a.ndim() != 1) {
    throw InvalidInputError(std::string(name) + " must be one-dimensional, got shape " +
                            shape_string(a));
  }
  auto d = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
  if (!d) throw InvalidInputError(std::string(name) + " cannot be converted to float64");
  Eigen::VectorXd v(d.size());
  if (d.size()) std::memcpy(v.data(), d.data(), sizeof(double) * d.size());
  return v;
}

TriMesh mesh_from(py::handle positions, py::handle triangles, py::handle polygon_ids) {
  TriMesh mesh;
  mesh.positions = positions_from(positions, "positions");
  mesh.triangles = triangles_from(triangles, "triangles");
  if (!polygon_ids.is_none()) {
    mesh.polygon_ids = indices_from(polygon_ids, "polygon_ids");
    if (mesh.polygon_ids.size() != mesh.triangles.rows()) {
      throw InvalidInputError("polygon_ids must have shape (" +
                              std::to_string(mesh.triangles.rows()) + ",) like triangles, got (" +
                              std::to_string(mesh.polygon_ids.size()) + ",)");
    }
  }
  return mesh;
}

namespace {

py::array_t<double> positions_to_numpy(const Positions& p) {
  py::array_t<double> a({static_cast<py::ssize_t>(p.rows()), static_cast<py::ssize_t>(3)});
  if (p.size()) std::memcpy(a.mutable_data(), p.data(), sizeof(double) * p.size());
  return a;
}

py::array_t<int> triangles_to_numpy(const Triangles& t) {
  py::array_t<int> a({static_cast<py::ssize_t>(t.rows()), static_cast<py::ssize_t>(3)});
  if (t.size()) std::memcpy(a.mutable_data(), t.data(), sizeof(int) * t.size());
  return a;
}

// polygon_ids as stored, or 0..m-1 when the mesh leaves them implicit.
py::array_t<int> polygon_ids_to_numpy(const TriMesh& mesh) {
  py::array_t<int> a(static_cast<py::ssize_t>(mesh.num_faces()));
  int* out = a.mutable_data();
  for (int f = 0; f < mesh.num_faces(); ++f) out[f] = mesh.polygon_of(f);
  return a;
}

}  // namespace

void bind_mesh(py::module_& m) {
  m.def(
      "read_mesh",
      [](const std::string& path) {
        TriMesh mesh;
        {
          py::gil_scoped_release release;
          mesh = read_mesh(path);
        }
        return py::make_tuple(positions_to_numpy(mesh.positions),
                              triangles_to_numpy(mesh.triangles), polygon_ids_to_numpy(mesh));
      },
      py::arg("path"),
      "Reads OBJ/OFF/PLY/STL, triangulating n-gons. Returns (positions float64 (n,3), "
      "triangles int32 (m,3), polygon_ids int32 (m,)). Raises IOError.");

  m.def(
      "validate_mesh",
      [](py::object positions, py::object triangles, py::object polygon_ids) {
        TriMesh input = mesh_from(positions, triangles, polygon_ids);
        ValidMesh valid;
        {
          py::gil_scoped_release release;
          valid = validate_mesh(input);
        }
        py::dict d;
        d["reoriented_faces"] = valid.report.reoriented_faces;
        d["unreferenced_vertices"] = valid.report.unreferenced_vertices;
        d["components"] = valid.report.components;
        d["boundary_loops"] = valid.report.boundary_loops;
        d["triangles"] = triangles_to_numpy(valid.mesh.triangles);
        return d;
      },
      py::arg("positions"), py::arg("triangles"), py::arg("polygon_ids") = py::none(),
      "Validates a mesh; raises InvalidInputError naming the defect. Returns a report dict with "
      "the consistently oriented triangles.");

  m.def(
      "mend_flat_polygons",
      [](py::object positions, py::object triangles, py::object polygon_ids) {
        TriMesh mesh = mesh_from(positions, triangles, polygon_ids);
        std::vector<int> mended;
        {
          py::gil_scoped_release release;
          mended = mend_flat_polygons(mesh, ValidationOptions{}.degenerate_tolerance);
        }
        py::array_t<int> ids(static_cast<py::ssize_t>(mended.size()));
        std::copy(mended.begin(), mended.end(), ids.mutable_data());
        return py::make_tuple(triangles_to_numpy(mesh.triangles), ids);
      },
      py::arg("positions"), py::arg("triangles"), py::arg("polygon_ids"),
      "Triangulates again every polygon whose triangles hold one of zero area. Returns "
      "(triangles int32 (m,3), mended polygon ids int32).");
}

}  // namespace paragraph::python
