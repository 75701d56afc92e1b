// The private extension module paragraph._core. The public, documented API is the pure-Python
// package around it (native/python/paragraph/__init__.py).
#include "bindings.h"

#include "paragraph/errors.h"

namespace paragraph::python {

namespace {

// Exception types created once at import; the translator below raises them.
PyObject* g_base_error = nullptr;
PyObject* g_invalid_input_error = nullptr;
PyObject* g_topology_error = nullptr;
PyObject* g_solver_error = nullptr;
PyObject* g_io_error = nullptr;

PyObject* new_exception(py::module_& m, const char* name, py::tuple bases, const char* doc) {
  const std::string qualified = std::string("paragraph.") + name;
  PyObject* type = PyErr_NewExceptionWithDoc(qualified.c_str(), doc, bases.ptr(), nullptr);
  if (!type) throw py::error_already_set();
  m.attr(name) = py::reinterpret_borrow<py::object>(type);  // the module keeps it alive
  return type;
}

}  // namespace

void bind_errors(py::module_& m) {
  // PyErr_NewException accepts a tuple of bases, so each error is both a ParagraphError and the
  // standard exception a Python caller expects (ValueError for bad input, and so on).
  g_base_error = new_exception(m, "ParagraphError", py::make_tuple(py::handle(PyExc_Exception)),
                               "Base class of every error raised by paragraph.");
  py::handle base(g_base_error);
  g_invalid_input_error =
      new_exception(m, "InvalidInputError", py::make_tuple(base, py::handle(PyExc_ValueError)),
                    "The mesh or an option cannot be accepted (broken topology, NaN, bad "
                    "indices, wrong array shape). The message names the defect.");
  g_topology_error =
      new_exception(m, "TopologyError", py::make_tuple(base, py::handle(PyExc_RuntimeError)),
                    "A topological guarantee could not be established on valid input.");
  g_solver_error =
      new_exception(m, "SolverError", py::make_tuple(base, py::handle(PyExc_RuntimeError)),
                    "A linear solve failed (singular or non-finite system).");
  g_io_error = new_exception(m, "IOError", py::make_tuple(base, py::handle(PyExc_OSError)),
                             "A file could not be read or written.");

  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InvalidInputError& e) {
      PyErr_SetString(g_invalid_input_error, e.what());
    } catch (const TopologyError& e) {
      PyErr_SetString(g_topology_error, e.what());
    } catch (const SolverError& e) {
      PyErr_SetString(g_solver_error, e.what());
    } catch (const IOError& e) {
      PyErr_SetString(g_io_error, e.what());
    } catch (const Error& e) {
      PyErr_SetString(g_base_error, e.what());
    }
  });
}

}  // namespace paragraph::python

PYBIND11_MODULE(_core, m) {
  m.doc() = "Native core of Para-Graph (private; use the `paragraph` package).";
  paragraph::python::bind_errors(m);
  paragraph::python::bind_mesh(m);
  paragraph::python::bind_segment(m);
  paragraph::python::bind_param(m);
}
