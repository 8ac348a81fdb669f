// What every part of the Python module shares: the conversions between
// Python values and the C++ API's (poses as 4 × 4 arrays, options as
// keyword arguments read through each options struct's own `fields`).
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Geometry>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "fieldsense/error.h"
#include "fieldsense/options.h"
#include "fieldsense/runner/experiment/config_reader.h"

namespace fieldsense::python {

namespace py = pybind11;

/// A 4 × 4 homogeneous transform → Isometry3d; InputError naming `what`
/// unless the last row is (0, 0, 0, 1) and the rotation orthonormal.
Eigen::Isometry3d to_pose(const Eigen::Matrix4d& X, const std::string& what);
inline Eigen::Matrix4d from_pose(const Eigen::Isometry3d& X) { return X.matrix(); }

/// A numpy array that shares `owner`'s memory: a read-only view of
/// `data` (rows × cols, row-major when `row_major`), kept alive with it.
template <typename T>
py::array view(const T* data, std::vector<py::ssize_t> shape, py::handle owner) {
  py::array a(py::dtype::of<T>(), shape, {}, data, owner);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

/// Keyword arguments as the YAML node a config section would be (through
/// JSON, which YAML reads), so that options from Python pass the config
/// file's own reader: the same ranges, the same messages, unknown keys
/// refused naming the closest known one.
YAML::Node yaml_of(const py::dict& kwargs);

/// Options built from keyword arguments (the defaults where a key is not
/// given) by the struct's `fields`, then validated; errors name the keys
/// as `prefix.key`.
template <typename Read>
void read_kwargs(const py::dict& kwargs, const std::string& prefix, Read&& read) {
  YAML::Node root;
  root[prefix] = yaml_of(kwargs);
  runner::ConfigReader reader(root, "keyword arguments");
  reader.begin_section(prefix);
  read(reader);
  reader.end_section();
  reader.finish();
}

template <typename Options>
Options options_from(const py::dict& kwargs, const std::string& prefix) {
  Options o;
  read_kwargs(kwargs, prefix, [&](runner::ConfigReader& r) { Options::fields(r, o); });
  check_fields(prefix, o);
  return o;
}

/// Every field of an options struct as a dict (sections nested).
class DictWriter {
 public:
  DictWriter() { stack_.push_back({"", py::dict()}); }
  template <typename T, typename... Rest>
  void field(const std::string& key, const T& v, const Rest&...) {
    stack_.back().second[py::str(key)] = py::cast(v);
  }
  template <typename E>
  void field(const std::string& key, const E& v, const EnumNames<E>& names) {
    stack_.back().second[py::str(key)] = py::str(enum_name(names, v));
  }
  void begin_section(const std::string& key) { stack_.push_back({key, py::dict()}); }
  void end_section() {
    auto [key, d] = stack_.back();
    stack_.pop_back();
    stack_.back().second[py::str(key)] = d;
  }
  void finish() {}
  py::dict result() const { return stack_.front().second; }

 private:
  std::vector<std::pair<std::string, py::dict>> stack_;
};

template <typename Options>
py::dict options_dict(const Options& o) {
  DictWriter w;
  Options::fields(w, const_cast<Options&>(o));
  return w.result();
}

void bind_geometry(py::module_& m);
void bind_model(py::module_& m);
void bind_filter(py::module_& m);
void bind_sensing(py::module_& m);
void bind_planning(py::module_& m);
void bind_runner(py::module_& m);

}  // namespace fieldsense::python
