// The compiled part of the `fieldsense` Python package: the core's
// geometry, models, filters, sensing and planning, and the runner's
// emulated robot, camera, ground truth and experiment, with numpy arrays
// in and out. docs/python.md is the reference.
#include "common.h"
#include "fieldsense/version.h"

namespace py = pybind11;

PYBIND11_MODULE(_core, m) {
  using namespace fieldsense;
  m.doc() = "fieldsense: the estimator core and runner (compiled part; import fieldsense)";
  m.attr("__version__") = version();
  m.def("git_commit", &git_commit, "Git commit the library was built from.");
  m.def("dependency_versions", &dependency_versions, "Versions of the numerical libraries compiled in.");

  // One Python type per C++ error tier, all under fieldsense.Error, each
  // with the C++ message.
  static py::exception<Error> error(m, "Error", PyExc_RuntimeError);
  static py::exception<InputError> input_error(m, "InputError", error.ptr());
  static py::exception<NumericalError> numerical_error(m, "NumericalError", error.ptr());
  static py::exception<IoError> io_error(m, "IoError", error.ptr());
  static py::exception<InternalError> internal_error(m, "InternalError", error.ptr());
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      PyErr_SetString(input_error.ptr(), e.what());
    } catch (const NumericalError& e) {
      PyErr_SetString(numerical_error.ptr(), e.what());
    } catch (const IoError& e) {
      PyErr_SetString(io_error.ptr(), e.what());
    } catch (const InternalError& e) {
      PyErr_SetString(internal_error.ptr(), e.what());
    } catch (const Error& e) {
      PyErr_SetString(error.ptr(), e.what());
    }
  });

  py::module_ geometry = m.def_submodule("geometry", "Meshes, control points, the AM part and its tool path, graphs");
  python::bind_geometry(geometry);
  py::module_ model = m.def_submodule("model", "The heat models over control points and their steps");
  python::bind_model(model);
  py::module_ filter = m.def_submodule("filter", "Every filter kind: predict, update, queries, checkpoints");
  python::bind_filter(filter);
  py::module_ sensing = m.def_submodule("sensing", "The pinhole camera, visibility and observation matrices");
  python::bind_sensing(sensing);
  py::module_ planning = m.def_submodule("planning", "Candidate views, information gains, the policies");
  python::bind_planning(planning);
  py::module_ runner = m.def_submodule("runner", "The emulated UR, IR camera, ground truth and the experiment");
  python::bind_runner(runner);
}
