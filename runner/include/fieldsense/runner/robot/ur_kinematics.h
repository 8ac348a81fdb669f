// Universal Robots kinematics (docs/drivers.md): standard DH with
// α = [π/2, 0, 0, π/2, −π/2, 0] and the official tables; forward
// kinematics to the flange (tool0) in the controller's Base frame, and the
// analytic inverse with all (up to 8) solutions.
//
// Frames: "Base" is the controller's base frame (what the teach pendant and
// URScript report). ROS' `base_link` is Base rotated by π about z
// (X_BaseLink = Rz(π)); fieldsense uses Base everywhere.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

namespace fieldsense::runner::robot {

using Joints = std::array<double, 6>;

struct UrModel {
  std::string name;
  double d1, a2, a3, d4, d5, d6;  ///< m
  static UrModel ur5();   ///< UR5 (CB3)
  static UrModel ur5e();
  static UrModel ur10();  ///< UR10 (CB3)
  /// "ur5", "ur5e", "ur10"; InputError naming the value otherwise.
  static UrModel by_name(const std::string& name);
};

/// X_Base,tool0 for joint angles q (rad).
Eigen::Isometry3d forward_kinematics(const UrModel& m, const Joints& q);
/// The origins of the DH frames 0…6 in Base (for collision checks of the links).
std::array<Eigen::Vector3d, 7> joint_origins(const UrModel& m, const Joints& q);

/// All analytic solutions in (−π, π], without duplicates. Near the wrist
/// singularity (sin θ5 ≈ 0) θ6 is free: `q6_hint` is used.
std::vector<Joints> inverse_kinematics(const UrModel& m, const Eigen::Isometry3d& X_BT, double q6_hint = 0.0);

/// Each joint shifted by a multiple of 2π into [−2π, 2π] as close as possible
/// to `current`; the solution with the smallest largest joint move first.
std::vector<Joints> sorted_by_distance(const std::vector<Joints>& solutions, const Joints& current);

/// The rotation vector (axis · angle, rad) of a rotation, as the UR
/// controller reports poses.
Eigen::Vector3d rotation_vector(const Eigen::Matrix3d& R);
Eigen::Matrix3d from_rotation_vector(const Eigen::Vector3d& r);

}  // namespace fieldsense::runner::robot
