// Robot B behind a driver interface (docs/drivers.md), and the emulated UR
// that runs in virtual time: URScript-like moveJ/moveL timing, joint limits,
// and a keep-out check along the whole motion.
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "fieldsense/options.h"
#include "fieldsense/runner/robot/ur_kinematics.h"

namespace fieldsense::runner::robot {

/// Why a target cannot be reached.
enum class Unreachable { kNone, kOutOfReach, kJointLimit, kKeepOut, kSingular, kPathBlocked };
std::string to_string(Unreachable u);

/// The result of planning or commanding a move.
struct MoveResult {
  bool ok = false;
  Unreachable reason = Unreachable::kNone;
  double duration = 0;              ///< s, travel only (settling apart)
  Joints start{};                   ///< the joints where the move starts
  std::vector<Joints> waypoints;    ///< joint targets in order (via points, then the target)
  bool linear = false;              ///< a moveL (the flange on a line), not moveJ segments
};

/// What a real or emulated robot offers the runner. A real UR (e.g.
/// through ur_rtde) implements this without touching core.
class RobotDriver {
 public:
  virtual ~RobotDriver() = default;
  virtual Joints joints() const = 0;
  /// Flange pose in the world.
  virtual Eigen::Isometry3d flange_pose() const = 0;
  /// Plans without moving: can the camera pose X_WC be reached, how long.
  virtual MoveResult plan_camera(const Eigen::Isometry3d& X_WC) const = 0;
  /// moveJ to the joint target (URScript semantics); returns the duration.
  virtual MoveResult move_j(const Joints& q) = 0;
  /// Moves so the camera reaches X_WC (IK, nearest solution, via points).
  virtual MoveResult move_camera(const Eigen::Isometry3d& X_WC) = 0;
  /// moveL: the flange along a straight line (orientation slerped) to X_WF
  /// (flange pose in the world); returns the duration.
  virtual MoveResult move_l(const Eigen::Isometry3d& X_WF) = 0;
  virtual bool is_steady() const = 0;
  virtual void stop() = 0;
};

struct MotionLimits {
  double joint_speed = 1.05;    ///< rad/s, moveJ default (≤ π)
  double joint_accel = 1.4;     ///< rad/s²
  double linear_speed = 0.25;   ///< m/s, moveL
  double linear_accel = 1.2;    ///< m/s²
  double joint_limit = 2 * 3.14159265358979323846;  ///< ±rad
  /// The config keys (in the robot section), with their ranges.
  template <typename V, typename O>
  static void fields(V& v, O& o) {
    v.field("joint_speed", o.joint_speed, 0.0, 3.14159265358979, true);
    v.field("joint_accel", o.joint_accel, 0.0, 100.0, true);
  }
};

/// Duration of a trapezoidal (or triangular) profile over distance d.
double trapezoid_time(double d, double v, double a);
/// Distance covered t s into that profile (0 before it starts, |d| after it
/// ends): accelerating at a, cruising at v, braking at a.
double trapezoid_distance(double d, double v, double a, double t);

struct EmulatedUrOptions {
  std::string model = "ur5";
  Eigen::Isometry3d X_WBase = Eigen::Isometry3d::Identity();   ///< robot base in the world
  Eigen::Isometry3d X_FlangeCamera = Eigen::Isometry3d::Identity();  ///< camera (optical) on the flange
  MotionLimits limits;
  Joints home = {0, -1.5708, 1.5708, -1.5708, -1.5708, 0};
  std::vector<Eigen::AlignedBox3d> keep_out;  ///< world boxes the links, flange and camera must not enter
  double link_radius = 0.05;   ///< m: links as capsules of this radius
  double camera_radius = 0.06; ///< m: camera as a sphere at its origin
  double path_step = 0.02;     ///< rad between collision samples along a motion
  double line_step = 0.005;    ///< m between samples of a moveL
};

/// A UR in virtual time: moves complete instantly in wall time and report
/// their duration; the caller advances the clock.
class EmulatedUr final : public RobotDriver {
 public:
  explicit EmulatedUr(const EmulatedUrOptions& options);
  Joints joints() const override { return q_; }
  Eigen::Isometry3d flange_pose() const override;
  MoveResult plan_camera(const Eigen::Isometry3d& X_WC) const override;
  MoveResult move_j(const Joints& q) override;
  MoveResult move_camera(const Eigen::Isometry3d& X_WC) override;
  /// Samples the line every `line_step` m: at each sample the IK solution
  /// nearest the previous joints (a jump above 0.5 rad on any joint means a
  /// singularity or a branch change: kSingular), joint limits and keep-out.
  MoveResult move_l(const Eigen::Isometry3d& X_WF) override;
  bool is_steady() const override { return true; }
  void stop() override {}

  const UrModel& model() const { return model_; }
  const EmulatedUrOptions& options() const { return o_; }
  /// moveJ duration from a to b (the leading joint's trapezoid).
  double move_j_time(const Joints& a, const Joints& b) const;
  /// The joints `s` seconds into a moveJ move (move_camera, move_j): along
  /// each segment start → via points → target, every joint at the leading
  /// joint's trapezoid fraction (URScript's synchronised moveJ). The start
  /// before 0, the target after the duration; InputError for a moveL.
  Joints joints_during(const MoveResult& move, double s) const;
  /// moveL duration over a straight flange path a → b.
  double move_l_time(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) const;
  /// First keep-out collision along the joint-space segment a → b (sampled).
  bool segment_clear(const Joints& a, const Joints& b) const;
  bool configuration_clear(const Joints& q) const;
  /// Camera pose in the world for joints q.
  Eigen::Isometry3d camera_pose(const Joints& q) const;
  /// Replaces the keep-out boxes (the torch moves with time).
  void set_keep_out(std::vector<Eigen::AlignedBox3d> boxes) { o_.keep_out = std::move(boxes); }
  /// Puts the emulated arm at q without a motion (resuming a run).
  void set_joints(const Joints& q) { q_ = q; }
  /// plan_camera as if the arm were at `from` (a lookahead's second move).
  MoveResult plan_from(const Joints& from, const Eigen::Isometry3d& X_WC) const;

 private:
  UrModel model_;
  EmulatedUrOptions o_;
  Joints q_;
};

}  // namespace fieldsense::runner::robot
