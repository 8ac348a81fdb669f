#include "fieldsense/sensing/camera.h"

#include <cmath>
#include <numbers>
#include <string>

#include "fieldsense/error.h"

namespace fieldsense::sensing {

PinholeCamera PinholeCamera::from_fov(int width, int height, double hfov_deg, double vfov_deg, double near, double far) {
  if (!(hfov_deg > 0 && hfov_deg < 180))
    throw InputError("camera.hfov_deg = " + std::to_string(hfov_deg) + ": must be in (0, 180)");
  if (!(vfov_deg > 0 && vfov_deg < 180))
    throw InputError("camera.vfov_deg = " + std::to_string(vfov_deg) + ": must be in (0, 180)");
  PinholeCamera c;
  c.width = width;
  c.height = height;
  const double deg = std::numbers::pi / 180;
  c.fx = 0.5 * width / std::tan(0.5 * hfov_deg * deg);
  c.fy = 0.5 * height / std::tan(0.5 * vfov_deg * deg);
  c.cx = 0.5 * width;
  c.cy = 0.5 * height;
  c.near = near;
  c.far = far;
  c.validate();
  return c;
}

void PinholeCamera::validate() const {
  const auto fail = [](const std::string& key, double v, const std::string& expected) {
    throw InputError("camera." + key + " = " + std::to_string(v) + ": must be " + expected);
  };
  if (width < 1) fail("width", width, "≥ 1 px");
  if (height < 1) fail("height", height, "≥ 1 px");
  if (!(fx > 0 && std::isfinite(fx))) fail("fx", fx, "> 0 px");
  if (!(fy > 0 && std::isfinite(fy))) fail("fy", fy, "> 0 px");
  if (!std::isfinite(cx)) fail("cx", cx, "finite");
  if (!std::isfinite(cy)) fail("cy", cy, "finite");
  if (!(near > 0 && std::isfinite(near))) fail("near", near, "> 0 m");
  if (!(far > near && std::isfinite(far))) fail("far", far, "> near (" + std::to_string(near) + " m)");
}

std::optional<Eigen::Vector2d> PinholeCamera::project(const Eigen::Vector3d& p) const {
  if (!(p.z() > 0)) return std::nullopt;
  return Eigen::Vector2d(fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy);
}

bool PinholeCamera::in_frustum(const Eigen::Vector3d& p) const {
  const auto px = project(p);
  if (!px) return false;
  const double d = p.norm();
  return px->x() >= 0 && px->x() <= width && px->y() >= 0 && px->y() <= height && d >= near && d <= far;
}

Eigen::Vector3d PinholeCamera::ray(double u, double v) const {
  return Eigen::Vector3d((u - cx) / fx, (v - cy) / fy, 1.0).normalized();
}

Eigen::Matrix3d R_SC() {
  Eigen::Matrix3d R;
  R.col(0) = -Eigen::Vector3d::UnitY();
  R.col(1) = -Eigen::Vector3d::UnitZ();
  R.col(2) = Eigen::Vector3d::UnitX();
  return R;
}

Eigen::Isometry3d look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up) {
  const Eigen::Vector3d d = target - eye;
  if (!(d.norm() > 0)) throw InputError("look_at: eye and target coincide");
  const Eigen::Vector3d z = d.normalized();
  Eigen::Vector3d x = z.cross(up);  // image right = forward × up (y down)
  if (!(x.norm() > 1e-9 * up.norm()) || !(up.norm() > 0))
    throw InputError("look_at: the view direction is parallel to up; give another --up");
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear().col(0) = x;
  X.linear().col(1) = y;
  X.linear().col(2) = z;
  X.translation() = eye;
  return X;
}

Eigen::Isometry3d paper_from_optical(const Eigen::Isometry3d& X_WC) {
  Eigen::Isometry3d X_WS = X_WC;
  X_WS.linear() = X_WC.linear() * R_SC().transpose();
  return X_WS;
}

Eigen::Isometry3d optical_from_paper(const Eigen::Isometry3d& X_WS) {
  Eigen::Isometry3d X_WC = X_WS;
  X_WC.linear() = X_WS.linear() * R_SC();
  return X_WC;
}

}  // namespace fieldsense::sensing
