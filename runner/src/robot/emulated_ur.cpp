#include <algorithm>
#include <cmath>
#include <numbers>

#include "fieldsense/error.h"
#include "fieldsense/runner/robot/robot_driver.h"

namespace fieldsense::runner::robot {
namespace {

// Distance from a point to a box (0 inside).
double box_distance(const Eigen::AlignedBox3d& b, const Eigen::Vector3d& p) {
  return (p - p.cwiseMax(b.min()).cwiseMin(b.max())).norm();
}

// Smallest distance from a segment to a box, by sampling at `step` m (the
// boxes are inflated by the capsule radius, so a fine sampling suffices).
double segment_box_distance(const Eigen::AlignedBox3d& b, const Eigen::Vector3d& p, const Eigen::Vector3d& q, double step) {
  const int n = std::max(1, static_cast<int>(std::ceil((q - p).norm() / step)));
  double d = 1e300;
  for (int i = 0; i <= n; ++i) d = std::min(d, box_distance(b, p + (q - p) * (static_cast<double>(i) / n)));
  return d;
}

}  // namespace

std::string to_string(Unreachable u) {
  switch (u) {
    case Unreachable::kNone: return "reachable";
    case Unreachable::kOutOfReach: return "out of reach";
    case Unreachable::kJointLimit: return "joint limit";
    case Unreachable::kKeepOut: return "keep-out";
    case Unreachable::kSingular: return "singular";
    case Unreachable::kPathBlocked: return "path blocked";
  }
  return "?";
}

double trapezoid_time(double d, double v, double a) {
  if (!(v > 0) || !(a > 0)) throw InputError("motion: speed and acceleration must be > 0");
  d = std::abs(d);
  if (d <= 0) return 0;
  return d >= v * v / a ? d / v + v / a : 2 * std::sqrt(d / a);
}

double trapezoid_distance(double d, double v, double a, double t) {
  if (!(v > 0) || !(a > 0)) throw InputError("motion: speed and acceleration must be > 0");
  d = std::abs(d);
  const double T = trapezoid_time(d, v, a);
  if (!(t > 0) || d <= 0) return 0;
  if (t >= T) return d;
  const double peak = std::min(v, std::sqrt(d * a));  // the top speed (triangular below v)
  const double ramp = peak / a;                       // s to reach it, and to stop from it
  if (t <= ramp) return 0.5 * a * t * t;
  if (t <= T - ramp) return 0.5 * a * ramp * ramp + peak * (t - ramp);
  const double left = T - t;
  return d - 0.5 * a * left * left;
}

EmulatedUr::EmulatedUr(const EmulatedUrOptions& o) : model_(UrModel::by_name(o.model)), o_(o), q_(o.home) {
  if (!(o.limits.joint_speed > 0 && o.limits.joint_speed <= std::numbers::pi))
    throw InputError("robot.joint_speed = " + std::to_string(o.limits.joint_speed) + ": must be in (0, π] rad/s");
  if (!(o.limits.joint_accel > 0)) throw InputError("robot.joint_accel = " + std::to_string(o.limits.joint_accel) + ": must be > 0");
  if (!configuration_clear(q_)) throw InputError("robot.home: the home configuration enters a keep-out box");
}

Eigen::Isometry3d EmulatedUr::flange_pose() const { return o_.X_WBase * forward_kinematics(model_, q_); }
Eigen::Isometry3d EmulatedUr::camera_pose(const Joints& q) const {
  return o_.X_WBase * forward_kinematics(model_, q) * o_.X_FlangeCamera;
}

double EmulatedUr::move_j_time(const Joints& a, const Joints& b) const {
  double lead = 0;
  for (int i = 0; i < 6; ++i) lead = std::max(lead, std::abs(b[static_cast<size_t>(i)] - a[static_cast<size_t>(i)]));
  return trapezoid_time(lead, o_.limits.joint_speed, o_.limits.joint_accel);
}

double EmulatedUr::move_l_time(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) const {
  return trapezoid_time((b.translation() - a.translation()).norm(), o_.limits.linear_speed, o_.limits.linear_accel);
}

Joints EmulatedUr::joints_during(const MoveResult& move, double s) const {
  if (move.linear) throw InputError("robot: joints along a moveL are not sampled (only moveJ segments are)");
  Joints a = move.start;
  for (const Joints& b : move.waypoints) {
    double lead = 0;
    for (int i = 0; i < 6; ++i) lead = std::max(lead, std::abs(b[static_cast<size_t>(i)] - a[static_cast<size_t>(i)]));
    const double T = trapezoid_time(lead, o_.limits.joint_speed, o_.limits.joint_accel);
    if (s < T) {
      const double f = lead > 0 ? trapezoid_distance(lead, o_.limits.joint_speed, o_.limits.joint_accel, s) / lead : 1.0;
      Joints q;
      for (size_t i = 0; i < 6; ++i) q[i] = a[i] + f * (b[i] - a[i]);
      return q;
    }
    s -= T;
    a = b;
  }
  return a;
}

bool EmulatedUr::configuration_clear(const Joints& q) const {
  if (o_.keep_out.empty()) return true;
  const auto origins = joint_origins(model_, q);
  const Eigen::Vector3d cam = camera_pose(q).translation();
  for (const auto& box : o_.keep_out) {
    if (box_distance(box, cam) < o_.camera_radius) return false;
    // Links from the shoulder on (the base column stands outside the cell's boxes by construction).
    for (size_t i = 1; i + 1 < origins.size(); ++i) {
      const Eigen::Vector3d p = o_.X_WBase * origins[i], r = o_.X_WBase * origins[i + 1];
      if (segment_box_distance(box, p, r, 0.5 * o_.link_radius) < o_.link_radius) return false;
    }
  }
  return true;
}

bool EmulatedUr::segment_clear(const Joints& a, const Joints& b) const {
  double lead = 0;
  for (int i = 0; i < 6; ++i) lead = std::max(lead, std::abs(b[static_cast<size_t>(i)] - a[static_cast<size_t>(i)]));
  const int n = std::max(1, static_cast<int>(std::ceil(lead / o_.path_step)));
  for (int k = 0; k <= n; ++k) {
    Joints q;
    for (int i = 0; i < 6; ++i)
      q[static_cast<size_t>(i)] = a[static_cast<size_t>(i)] + (b[static_cast<size_t>(i)] - a[static_cast<size_t>(i)]) * k / n;
    if (!configuration_clear(q)) return false;
  }
  return true;
}

MoveResult EmulatedUr::plan_from(const Joints& from, const Eigen::Isometry3d& X_WC) const {
  MoveResult r;
  r.start = from;
  const Eigen::Isometry3d X_BT = o_.X_WBase.inverse() * X_WC * o_.X_FlangeCamera.inverse();
  const std::vector<Joints> sols = inverse_kinematics(model_, X_BT, from[5]);
  if (sols.empty()) {
    r.reason = Unreachable::kOutOfReach;
    return r;
  }
  Unreachable why = Unreachable::kJointLimit;
  for (const Joints& q : sorted_by_distance(sols, from)) {
    bool limits = true;
    for (double v : q) limits = limits && std::abs(v) <= o_.limits.joint_limit;
    if (!limits) continue;
    // The wrist singularity: q5 ≈ 0 makes joints 4 and 6 degenerate.
    if (std::abs(std::sin(q[4])) < 1e-3) {
      why = Unreachable::kSingular;
      continue;
    }
    if (!configuration_clear(q)) {
      why = Unreachable::kKeepOut;
      continue;
    }
    if (segment_clear(from, q)) {
      r.ok = true;
      r.waypoints = {q};
      r.duration = move_j_time(from, q);
      return r;
    }
    // Via points, the fastest clear one: halfway with the shoulder and
    // elbow lifted part of the way toward the home's (a quarter, half,
    // three quarters), else the full retract (shoulder and elbow to the
    // home's, turn the base, approach).
    double best = INFINITY;
    for (double lift : {0.25, 0.5, 0.75}) {
      Joints mid;
      for (size_t i = 0; i < 6; ++i) mid[i] = 0.5 * (from[i] + q[i]);
      for (size_t i : {size_t{1}, size_t{2}}) mid[i] += lift * (o_.home[i] - mid[i]);
      const double t = move_j_time(from, mid) + move_j_time(mid, q);
      if (t < best && segment_clear(from, mid) && segment_clear(mid, q)) best = t, r.waypoints = {mid, q};
    }
    Joints up = o_.home;
    up[0] = from[0];
    Joints over = o_.home;
    over[0] = q[0];
    const double t_retract = move_j_time(from, up) + move_j_time(up, over) + move_j_time(over, q);
    if (t_retract < best && segment_clear(from, up) && segment_clear(up, over) && segment_clear(over, q))
      best = t_retract, r.waypoints = {up, over, q};
    if (std::isfinite(best)) {
      r.ok = true;
      r.duration = best;
      return r;
    }
    why = Unreachable::kPathBlocked;
  }
  r.reason = why;
  return r;
}

MoveResult EmulatedUr::plan_camera(const Eigen::Isometry3d& X_WC) const { return plan_from(q_, X_WC); }

MoveResult EmulatedUr::move_j(const Joints& q) {
  MoveResult r;
  r.start = q_;
  for (double v : q)
    if (std::abs(v) > o_.limits.joint_limit) {
      r.reason = Unreachable::kJointLimit;
      return r;
    }
  if (!segment_clear(q_, q)) {
    r.reason = Unreachable::kPathBlocked;
    return r;
  }
  r.ok = true;
  r.duration = move_j_time(q_, q);
  r.waypoints = {q};
  q_ = q;
  return r;
}

MoveResult EmulatedUr::move_camera(const Eigen::Isometry3d& X_WC) {
  MoveResult r = plan_from(q_, X_WC);
  if (r.ok) q_ = r.waypoints.back();
  return r;
}

MoveResult EmulatedUr::move_l(const Eigen::Isometry3d& X_WF) {
  MoveResult r;
  r.start = q_;
  r.linear = true;
  const Eigen::Isometry3d from = flange_pose();
  const Eigen::Quaterniond qa(from.linear()), qb(X_WF.linear());
  const double length = (X_WF.translation() - from.translation()).norm();
  const double angle = qa.angularDistance(qb);
  // Samples by length and by rotation (0.05 rad ~ the camera's sway at 0.3 m).
  const int n = std::max({1, static_cast<int>(std::ceil(length / o_.line_step)), static_cast<int>(std::ceil(angle / 0.05))});
  Joints q = q_;
  for (int k = 1; k <= n; ++k) {
    const double s = static_cast<double>(k) / n;
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = qa.slerp(s, qb).toRotationMatrix();
    X.translation() = from.translation() + s * (X_WF.translation() - from.translation());
    const std::vector<Joints> sols = inverse_kinematics(model_, o_.X_WBase.inverse() * X, q[5]);
    if (sols.empty()) {
      r.reason = Unreachable::kOutOfReach;
      return r;
    }
    const Joints next = sorted_by_distance(sols, q).front();
    double jump = 0;
    for (int i = 0; i < 6; ++i) jump = std::max(jump, std::abs(next[static_cast<size_t>(i)] - q[static_cast<size_t>(i)]));
    if (jump > 0.5 || std::abs(std::sin(next[4])) < 1e-3) {
      r.reason = Unreachable::kSingular;
      return r;
    }
    for (double v : next)
      if (std::abs(v) > o_.limits.joint_limit) {
        r.reason = Unreachable::kJointLimit;
        return r;
      }
    if (!configuration_clear(next)) {
      r.reason = Unreachable::kPathBlocked;
      return r;
    }
    q = next;
  }
  r.ok = true;
  r.duration = move_l_time(from, X_WF);
  r.waypoints = {q};
  q_ = q;
  return r;
}

}  // namespace fieldsense::runner::robot
