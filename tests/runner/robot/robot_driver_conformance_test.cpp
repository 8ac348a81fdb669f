// What every robot::RobotDriver must do (a real UR behind ur_rtde as much
// as the emulated one): one typed suite run on each driver (a new driver
// joins the list of types). The drivers are made with the camera at the
// flange, so a camera target is a flange pose; references are the
// driver's own joint moves (a pose reached by move_j is reachable by
// move_camera) and a pose far out of every arm's reach.
#include <gtest/gtest.h>

#include <memory>

#include "fieldsense/runner/robot/robot_driver.h"

namespace fieldsense::runner::robot {
namespace {

template <const char* Model>
struct EmulatedModel {
  static std::unique_ptr<RobotDriver> make() {
    EmulatedUrOptions o;
    o.model = Model;
    return std::make_unique<EmulatedUr>(o);
  }
};
constexpr char kUr5[] = "ur5";
constexpr char kUr10[] = "ur10";

template <typename Kind>
class RobotDriverConformance : public ::testing::Test {};
using Kinds = ::testing::Types<EmulatedModel<kUr5>, EmulatedModel<kUr10>>;
TYPED_TEST_SUITE(RobotDriverConformance, Kinds);

double pose_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) { return (a.matrix() - b.matrix()).norm(); }

// A pose the arm reached by a joint move is reached again by a camera move
// from elsewhere, in the time planning said, and planning moves nothing.
TYPED_TEST(RobotDriverConformance, PlanningAgreesWithMovingAndReachesThePose) {
  const std::unique_ptr<RobotDriver> ur = TypeParam::make();
  const Joints home = ur->joints();
  for (const Joints& q : {Joints{0.4, -1.3, 1.2, -1.4, -1.5, 0.2}, Joints{-0.6, -1.0, 1.6, -2.0, -1.4, 0.8}}) {
    ASSERT_TRUE(ur->move_j(q).ok);
    EXPECT_TRUE(ur->is_steady());
    const Eigen::Isometry3d target = ur->flange_pose();
    ASSERT_TRUE(ur->move_j(home).ok);
    const Joints before = ur->joints();
    const MoveResult plan = ur->plan_camera(target);
    EXPECT_EQ(ur->joints(), before);  // planning moved nothing
    ASSERT_TRUE(plan.ok) << to_string(plan.reason);
    EXPECT_GT(plan.duration, 0);
    ASSERT_FALSE(plan.waypoints.empty());
    const MoveResult move = ur->move_camera(target);
    ASSERT_TRUE(move.ok);
    EXPECT_DOUBLE_EQ(move.duration, plan.duration);
    EXPECT_EQ(ur->joints(), move.waypoints.back());
    EXPECT_LT(pose_error(ur->flange_pose(), target), 1e-9);
    ASSERT_TRUE(ur->move_j(home).ok);
  }
}

// A move to where the robot is takes no time; a pose out of reach is
// refused with its reason and the robot stays where it was.
TYPED_TEST(RobotDriverConformance, NullAndImpossibleMoves) {
  const std::unique_ptr<RobotDriver> ur = TypeParam::make();
  const Joints q = ur->joints();
  const Eigen::Isometry3d X = ur->flange_pose();
  const MoveResult stay = ur->move_j(q);
  EXPECT_TRUE(stay.ok);
  EXPECT_NEAR(stay.duration, 0, 1e-12);
  Eigen::Isometry3d far = X;
  far.translation() << 30, 0, 0.3;
  const MoveResult plan = ur->plan_camera(far), move = ur->move_camera(far);
  EXPECT_FALSE(plan.ok);
  EXPECT_FALSE(move.ok);
  EXPECT_EQ(plan.reason, Unreachable::kOutOfReach);
  EXPECT_EQ(move.reason, plan.reason);
  EXPECT_EQ(ur->joints(), q);
  EXPECT_LT(pose_error(ur->flange_pose(), X), 1e-12);
  ur->stop();
  EXPECT_TRUE(ur->is_steady());
  EXPECT_EQ(ur->joints(), q);
}

// moveL goes to the flange pose it is given, and back.
TYPED_TEST(RobotDriverConformance, LinearMovesReachTheFlangePose) {
  const std::unique_ptr<RobotDriver> ur = TypeParam::make();
  const Eigen::Isometry3d X0 = ur->flange_pose();
  Eigen::Isometry3d X1 = X0;
  X1.translation() += Eigen::Vector3d(0.05, -0.03, 0.02);
  const MoveResult there = ur->move_l(X1);
  ASSERT_TRUE(there.ok) << to_string(there.reason);
  EXPECT_GT(there.duration, 0);
  EXPECT_LT(pose_error(ur->flange_pose(), X1), 1e-9);
  ASSERT_TRUE(ur->move_l(X0).ok);
  EXPECT_LT(pose_error(ur->flange_pose(), X0), 1e-9);
}

}  // namespace
}  // namespace fieldsense::runner::robot
