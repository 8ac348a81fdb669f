#include "common.h"

namespace fieldsense::python {

Eigen::Isometry3d to_pose(const Eigen::Matrix4d& X, const std::string& what) {
  if (!X.allFinite()) throw InputError(what + ": the pose holds a non-finite entry");
  if ((X.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-12)
    throw InputError(what + ": the last row of the 4 × 4 pose must be (0, 0, 0, 1)");
  const Eigen::Matrix3d R = X.topLeftCorner<3, 3>();
  const double off = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (off > 1e-6 || R.determinant() < 0)
    throw InputError(what + ": the pose's rotation must be orthonormal with determinant +1 (|RᵀR − I| = " +
                     number_text(off) + ")");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = X.topRightCorner<3, 1>();
  return T;
}

YAML::Node yaml_of(const py::dict& kwargs) {
  const py::object json = py::module_::import("json");
  const py::object plain = py::module_::import("builtins").attr("eval")(
      "lambda o: o.tolist() if hasattr(o, 'tolist') else str(o)");
  const std::string text = py::cast<std::string>(json.attr("dumps")(kwargs, py::arg("default") = plain));
  return YAML::Load(text);
}

}  // namespace fieldsense::python
