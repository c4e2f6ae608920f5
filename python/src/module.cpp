// capture._core: the pybind11 extension of the core (docs/python.md "Core bindings"). The pure-Python
// package capture (python/capture/) re-exports its names.
#include <pybind11/stl.h>

#include "common.h"

namespace capture::py {
namespace {

/// ScenarioInvalid -> capture.ScenarioError(message, violations) (python/capture/_errors.py).
void translate(std::exception_ptr p) {
  try {
    if (p) std::rethrow_exception(p);
  } catch (const ScenarioInvalid& e) {
    pyb::list violations;
    auto violation = pyb::module_::import("capture._errors").attr("Violation");
    for (const auto& v : e.violations) violations.append(violation(v.field, v.rule));
    pyb::object cls = pyb::module_::import("capture._errors").attr("ScenarioError");
    pyb::object exc = cls(e.message, violations);
    PyErr_SetObject(cls.ptr(), exc.ptr());
  }
}

}  // namespace
}  // namespace capture::py

PYBIND11_MODULE(_core, m) {
  m.doc() = "capture._core: free-floating dynamics, the Generalized Jacobian, the solvers and the "
            "simulator of the capture C++ core (docs/python.md)";
  pybind11::register_exception_translator(&capture::py::translate);
  capture::py::bind_model(m);
  capture::py::bind_simulate(m);
}
