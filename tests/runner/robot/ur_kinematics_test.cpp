// References: the closed-form flange position at q = 0, FK∘IK round trips
// on a grid of joint values and random ones, and the published DH tables.
#include "fieldsense/runner/robot/ur_kinematics.h"

#include <gtest/gtest.h>

#include <numbers>
#include <optional>
#include <random>

#include "fieldsense/error.h"

namespace fieldsense::runner::robot {
namespace {

constexpr double kPi = std::numbers::pi;

std::vector<UrModel> models() { return {UrModel::ur5(), UrModel::ur5e(), UrModel::ur10()}; }

double pose_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm() + (a.linear() - b.linear()).norm();
}

TEST(UrKinematics, ZeroPoseIsTheClosedForm) {
  for (const UrModel& m : models()) {
    const Eigen::Isometry3d X = forward_kinematics(m, {0, 0, 0, 0, 0, 0});
    EXPECT_LT((X.translation() - Eigen::Vector3d(m.a2 + m.a3, -(m.d4 + m.d6), m.d1 - m.d5)).norm(), 1e-12) << m.name;
  }
  EXPECT_THROW(UrModel::by_name("ur3"), InputError);
}

// Every IK solution reproduces the pose, and the joints we started from are among them.
void round_trip(const UrModel& m, const Joints& q, int& checked) {
  const Eigen::Isometry3d X = forward_kinematics(m, q);
  const std::vector<Joints> sols = inverse_kinematics(m, X, q[5]);
  ASSERT_FALSE(sols.empty()) << m.name;
  bool found = false;
  for (const Joints& s : sols) {
    EXPECT_LT(pose_error(forward_kinematics(m, s), X), 1e-9) << m.name;
    double dmax = 0;
    for (int i = 0; i < 6; ++i)
      dmax = std::max(dmax, std::abs(std::remainder(s[static_cast<size_t>(i)] - q[static_cast<size_t>(i)], 2 * kPi)));
    found = found || dmax < 1e-6;
  }
  EXPECT_TRUE(found) << m.name;
  ++checked;
}

TEST(UrKinematics, RoundTripsOnMultiplesOfHalfPiAndRandomJoints) {
  int checked = 0;
  for (const UrModel& m : models()) {
    // Multiples of π/2, skipping the singular ones (sin q5 = 0 is the wrist
    // singularity; q3 = 0 or π the elbow; wrist centre on the base axis).
    for (int a = -2; a <= 2; ++a)
      for (int b = -2; b <= 2; ++b)
        for (int c = -1; c <= 1; c += 2)
          for (int d = -2; d <= 2; ++d)
            for (int e = -1; e <= 1; e += 2)
              for (int f = -2; f <= 2; f += 2) {
                const Joints q = {a * kPi / 2, b * kPi / 2, c * kPi / 2, d * kPi / 2, e * kPi / 2, f * kPi / 2};
                round_trip(m, q, checked);
              }
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-kPi, kPi);
    for (int k = 0; k < 1000; ++k) {
      Joints q;
      for (double& v : q) v = u(rng);
      if (std::abs(std::sin(q[4])) < 1e-3 || std::abs(std::sin(q[2])) < 1e-3) continue;
      round_trip(m, q, checked);
    }
  }
  EXPECT_GT(checked, 3000);
}

TEST(UrKinematics, NearestSolutionAndRotationVectors) {
  const UrModel m = UrModel::ur5();
  const Joints q = {0.3, -1.2, 1.4, -1.5, -1.6, 0.4};
  const auto sols = sorted_by_distance(inverse_kinematics(m, forward_kinematics(m, q), q[5]), q);
  ASSERT_FALSE(sols.empty());
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(sols[0][static_cast<size_t>(i)], q[static_cast<size_t>(i)], 1e-9);
  const Eigen::Vector3d r(0.1, -0.7, 1.9);
  EXPECT_LT((rotation_vector(from_rotation_vector(r)) - r).norm(), 1e-12);
  // Unreachable: beyond the arm's reach.
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() << 2.0, 0, 0.2;
  EXPECT_TRUE(inverse_kinematics(m, far).empty());
}

}  // namespace
}  // namespace fieldsense::runner::robot

#include "fieldsense/runner/robot/robot_driver.h"

namespace fieldsense::runner::robot {
namespace {

TEST(EmulatedUr, MoveJFollowsTheLeadingJointTrapezoid) {
  EmulatedUrOptions o;
  EmulatedUr ur(o);
  const double v = o.limits.joint_speed, a = o.limits.joint_accel;
  // Long move: cruise reached, t = d/v + v/a.
  Joints q = o.home;
  q[0] += 2.0;
  q[1] += 0.5;  // not leading
  EXPECT_NEAR(ur.move_j_time(o.home, q), 2.0 / v + v / a, 1e-12);
  // Short move: triangular, t = 2√(d/a).
  Joints s = o.home;
  s[3] += 0.2;
  EXPECT_NEAR(ur.move_j_time(o.home, s), 2 * std::sqrt(0.2 / a), 1e-12);
  const MoveResult r = ur.move_j(q);
  ASSERT_TRUE(r.ok);
  EXPECT_NEAR(r.duration, 2.0 / v + v / a, 1e-12);
  EXPECT_EQ(ur.joints(), q);
  EXPECT_NEAR(trapezoid_time(0.5, 0.25, 1.2), 0.5 / 0.25 + 0.25 / 1.2, 1e-12);  // moveL defaults
}

// Where the arm is during a move: every joint at the leading joint's
// trapezoid fraction, segment after segment; the profile's phases by hand.
TEST(EmulatedUr, JointsDuringAMoveFollowTheTrapezoidThroughItsViaPoints) {
  EmulatedUrOptions o;
  EmulatedUr ur(o);
  const double v = o.limits.joint_speed, a = o.limits.joint_accel;
  Joints q = o.home;
  q[0] += 2.0;  // leading: cruises (2 > v²/a)
  q[1] += 0.5;
  const MoveResult m = ur.move_j(q);
  ASSERT_TRUE(m.ok);
  EXPECT_EQ(m.start, o.home);
  const double ramp = v / a, T = m.duration;
  const auto expect_at = [&](double s, double covered) {
    const Joints at = ur.joints_during(m, s);
    for (size_t i = 0; i < 6; ++i) EXPECT_NEAR(at[i], o.home[i] + covered / 2.0 * (q[i] - o.home[i]), 1e-12) << "s = " << s << ", joint " << i;
  };
  expect_at(-1, 0);
  expect_at(0.5, 0.5 * a * 0.25);                              // accelerating
  expect_at(ramp + 0.4, 0.5 * a * ramp * ramp + v * 0.4);       // cruising
  expect_at(T - 0.3, 2.0 - 0.5 * a * 0.09);                     // braking
  expect_at(T, 2.0);
  expect_at(T + 5, 2.0);
  EXPECT_NEAR(trapezoid_distance(2.0, v, a, ramp), 0.5 * v * v / a, 1e-12);
  // A triangular profile, and a move through via points: each segment in
  // turn, symmetric (halfway at half its time), the via point at its end.
  Joints w1 = q, w2 = q;
  w1[3] += 0.2;  // triangular (0.2 < v²/a)
  w2[3] += 0.2, w2[0] -= 1.0;
  MoveResult via;
  via.start = q, via.waypoints = {w1, w2};
  const double T1 = ur.move_j_time(q, w1), T2 = ur.move_j_time(w1, w2);
  EXPECT_NEAR(T1, 2 * std::sqrt(0.2 / a), 1e-12);
  EXPECT_NEAR(ur.joints_during(via, T1 / 2)[3], q[3] + 0.1, 1e-12);
  EXPECT_NEAR(ur.joints_during(via, 0.25 * T1)[3], q[3] + 0.5 * a * std::pow(0.25 * T1, 2), 1e-12);
  EXPECT_EQ(ur.joints_during(via, T1), w1);
  EXPECT_NEAR(ur.joints_during(via, T1 + T2 / 2)[0], q[0] - 0.5, 1e-12);
  EXPECT_EQ(ur.joints_during(via, T1 + T2), w2);
  // A moveL's joints are not interpolated in joint space: refused.
  MoveResult line = via;
  line.linear = true;
  EXPECT_THROW(ur.joints_during(line, 0.1), InputError);
}

// Blocked direct paths take the fastest clear via-point path: every segment
// clear, the duration the segments' sum, never slower than the full retract
// (home's shoulder and elbow, base turned) when that is clear, and faster
// than it on some of the cases (random targets behind a box).
TEST(EmulatedUr, ViaPointsAreTheFastestClearPathNotAlwaysTheRetract) {
  EmulatedUrOptions o;
  EmulatedUr free_ur(o);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  int via = 0, shorter = 0;
  for (int trial = 0; trial < 300; ++trial) {
    Joints a = o.home, b = o.home;
    for (size_t i = 0; i < 6; ++i) a[i] += 0.6 * u(rng), b[i] += 0.6 * u(rng);
    a[0] += 1.2 * u(rng), b[0] += 1.2 * u(rng);
    const Eigen::Vector3d pa = free_ur.camera_pose(a).translation(), pb = free_ur.camera_pose(b).translation();
    const Eigen::Vector3d mid = 0.5 * (pa + pb);
    EmulatedUrOptions w = o;
    w.keep_out.push_back(Eigen::AlignedBox3d(mid - Eigen::Vector3d::Constant(0.03), mid + Eigen::Vector3d::Constant(0.03)));
    w.home = a;  // the arm starts at a (home's shoulder and elbow stay the retract's)
    w.home[1] = o.home[1], w.home[2] = o.home[2];
    if (!EmulatedUr(o).configuration_clear(w.home)) continue;
    std::optional<EmulatedUr> made;
    try {
      made.emplace(w);
    } catch (const InputError&) {  // the retract posture inside the box
      continue;
    }
    EmulatedUr& ur = *made;
    if (!ur.configuration_clear(a) || !ur.configuration_clear(b)) continue;
    ur.set_joints(a);
    const MoveResult m = ur.plan_camera(ur.camera_pose(b));
    if (!m.ok || m.waypoints.size() < 2) continue;
    ++via;
    Joints from = a;
    double sum = 0;
    for (const Joints& p : m.waypoints) {
      EXPECT_TRUE(ur.segment_clear(from, p)) << "trial " << trial;
      sum += ur.move_j_time(from, p);
      from = p;
    }
    EXPECT_NEAR(m.duration, sum, 1e-12);
    const Joints& q = m.waypoints.back();
    Joints up = w.home, over = w.home;
    up[0] = a[0], over[0] = q[0];
    if (ur.segment_clear(a, up) && ur.segment_clear(up, over) && ur.segment_clear(over, q)) {
      const double retract = ur.move_j_time(a, up) + ur.move_j_time(up, over) + ur.move_j_time(over, q);
      EXPECT_LE(m.duration, retract + 1e-12) << "trial " << trial;
      shorter += m.duration < retract - 1e-6;
    }
  }
  EXPECT_GE(via, 5);
  EXPECT_GE(shorter, 1);
}

TEST(EmulatedUr, MoveLIsAStraightLineWithTheLinearTrapezoid) {
  EmulatedUrOptions o;
  EmulatedUr ur(o);
  const Joints q = {0.4, -1.3, 1.2, -1.4, -1.5, 0.2};
  ASSERT_TRUE(ur.move_j(q).ok);
  const Eigen::Isometry3d a = ur.flange_pose();
  Eigen::Isometry3d b = a;
  b.translation() += Eigen::Vector3d(0.10, -0.05, 0.08);
  const MoveResult r = ur.move_l(b);
  ASSERT_TRUE(r.ok) << to_string(r.reason);
  const double d = std::sqrt(0.10 * 0.10 + 0.05 * 0.05 + 0.08 * 0.08);
  const double v = o.limits.linear_speed, acc = o.limits.linear_accel;
  EXPECT_NEAR(r.duration, d >= v * v / acc ? d / v + v / acc : 2 * std::sqrt(d / acc), 1e-12);
  EXPECT_LT(pose_error(ur.flange_pose(), b), 1e-9);
  // The joints moved continuously (the nearest branch), not to another solution.
  double jump = 0;
  for (int i = 0; i < 6; ++i) jump = std::max(jump, std::abs(ur.joints()[static_cast<size_t>(i)] - q[static_cast<size_t>(i)]));
  EXPECT_LT(jump, 1.0);
  // A keep-out box on the line blocks it, and the robot stays where it was.
  const Eigen::Vector3d mid = o.X_WBase * (0.5 * (a.translation() + b.translation()));
  EmulatedUr boxed(o);
  ASSERT_TRUE(boxed.move_j(q).ok);
  boxed.set_keep_out({Eigen::AlignedBox3d(mid - Eigen::Vector3d::Constant(0.01), mid + Eigen::Vector3d::Constant(0.01))});
  const MoveResult blocked = boxed.move_l(b);
  EXPECT_FALSE(blocked.ok);
  EXPECT_EQ(blocked.reason, Unreachable::kPathBlocked);
  EXPECT_EQ(boxed.joints(), q);
  // Beyond the reach.
  Eigen::Isometry3d far = a;
  far.translation() << 2.5, 0, 0.3;
  EXPECT_EQ(ur.move_l(far).reason, Unreachable::kOutOfReach);
}

TEST(EmulatedUr, CameraTargetsReasonsAndKeepOut) {
  EmulatedUrOptions o;
  EmulatedUr free_ur(o);
  // A camera pose the arm reaches: the flange pose of some joints.
  const Joints q = {0.4, -1.3, 1.2, -1.4, -1.5, 0.2};
  const Eigen::Isometry3d target = free_ur.camera_pose(q);
  const MoveResult r = free_ur.plan_camera(target);
  ASSERT_TRUE(r.ok) << to_string(r.reason);
  EXPECT_LT((free_ur.camera_pose(r.waypoints.back()).matrix() - target.matrix()).norm(), 1e-9);
  EXPECT_GT(r.duration, 0);
  // Out of reach.
  Eigen::Isometry3d far = target;
  far.translation() << 3, 0, 0.3;
  EXPECT_EQ(free_ur.plan_camera(far).reason, Unreachable::kOutOfReach);
  // A keep-out box around the target camera position: rejected as keep-out.
  EmulatedUrOptions k = o;
  k.keep_out.push_back(Eigen::AlignedBox3d(target.translation() - Eigen::Vector3d::Constant(0.05),
                                           target.translation() + Eigen::Vector3d::Constant(0.05)));
  EmulatedUr boxed(k);
  EXPECT_EQ(boxed.plan_camera(target).reason, Unreachable::kKeepOut);
  // A wall between home and the target: the direct path is blocked; the
  // result is a via-point path or a "path blocked" rejection, never a
  // path through the wall.
  EmulatedUrOptions w = o;
  const Eigen::Vector3d mid = 0.5 * (free_ur.camera_pose(o.home).translation() + target.translation());
  w.keep_out.push_back(Eigen::AlignedBox3d(mid - Eigen::Vector3d(0.02, 0.02, 0.02), mid + Eigen::Vector3d(0.02, 0.02, 0.02)));
  EmulatedUr walled(w);
  if (walled.configuration_clear(q)) {
    const MoveResult m = walled.plan_camera(target);
    if (m.ok) {
      Joints from = w.home;
      for (const Joints& p : m.waypoints) {
        EXPECT_TRUE(walled.segment_clear(from, p));
        from = p;
      }
    } else {
      EXPECT_EQ(m.reason, Unreachable::kPathBlocked);
    }
  }
}

}  // namespace
}  // namespace fieldsense::runner::robot
