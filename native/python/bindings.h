#pragma once
// Shared declarations of the pybind11 layer: one bind_<area>(m) per file, plus the conversion of
// caller arrays into a TriMesh (used by every binding that takes a mesh).
#include <string>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "paragraph/mesh/mesh.h"
#include "paragraph/segment/segmentation.h"

namespace paragraph::python {

namespace py = pybind11;

void bind_errors(py::module_& m);
void bind_mesh(py::module_& m);
void bind_segment(py::module_& m);
void bind_param(py::module_& m);

// The C++ object behind a Python paragraph.Segmentation: the segmentation plus what the report
// needs to know about the call. Shared so that unwrap (bind_param.cpp) can parameterize, and
// split, the very object segment() returned.
struct SegmentationResult {
  Segmentation seg;
  TriMesh input;
  SegmentOptions options;
  double total_ms = -1;
};

// Converts any array-like into a C-contiguous float64 (n, 3) / int32 (m, 3) / int32 (m,) array.
// Throws paragraph::InvalidInputError naming the argument and the shape or dtype it got.
Positions positions_from(py::handle obj, const char* name = "positions");
Triangles triangles_from(py::handle obj, const char* name = "triangles");
Eigen::VectorXi indices_from(py::handle obj, const char* name);
Eigen::VectorXd values_from(py::handle obj, const char* name);
TriMesh mesh_from(py::handle positions, py::handle triangles, py::handle polygon_ids);

// "(5, 2)" for an array of that shape.
std::string shape_string(const py::array& a);

}  // namespace paragraph::python
