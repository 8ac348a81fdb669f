// `fieldsense robot fk|ik` print exactly what the kinematics library computes.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "cli_runner.h"
#include "fieldsense/runner/robot/ur_kinematics.h"

namespace fieldsense::runner {
namespace {

TEST(RobotCommand, FkAndIkRoundTrip) {
  const auto fk = testing::run({"robot", "fk", "--model", "ur5e", "--q", "0.3,-1.2,1.4,-1.5,-1.6,0.4"});
  ASSERT_EQ(fk.code, 0) << fk.err;
  const auto j = nlohmann::json::parse(fk.out);
  const robot::Joints q = {0.3, -1.2, 1.4, -1.5, -1.6, 0.4};
  const Eigen::Isometry3d X = robot::forward_kinematics(robot::UrModel::ur5e(), q);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(j["position"][c].get<double>(), X.translation()[c], 1e-15);
  const Eigen::Vector3d r(j["rotvec"][0].get<double>(), j["rotvec"][1].get<double>(), j["rotvec"][2].get<double>());
  EXPECT_LT((robot::from_rotation_vector(r) - X.linear()).norm(), 1e-12);
  char pose[256];
  std::snprintf(pose, sizeof pose, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", X.translation().x(), X.translation().y(),
                X.translation().z(), r.x(), r.y(), r.z());
  const auto ik = testing::run({"robot", "ik", "--model", "ur5e", "--pose", pose, "--near", "0.3,-1.2,1.4,-1.5,-1.6,0.4"});
  ASSERT_EQ(ik.code, 0) << ik.err;
  const auto s = nlohmann::json::parse(ik.out)["solutions"];
  ASSERT_GE(s.size(), 2u);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(s[0][i].get<double>(), q[static_cast<size_t>(i)], 1e-9);  // nearest first
  const auto bad = testing::run({"robot", "fk", "--model", "ur3", "--q", "0,0,0,0,0,0"});
  EXPECT_EQ(bad.code, 2);
}

// No solution is an error that says why (out of reach; inside the shoulder
// offset), and non-finite joints or poses are refused, naming the element.
TEST(RobotCommand, UnreachableAndNonFiniteInputSayWhy) {
  const auto far = testing::run({"robot", "ik", "--model", "ur5", "--pose", "3,0,0.5,0,3.14159,0"});
  EXPECT_EQ(far.code, 1);
  EXPECT_EQ(nlohmann::json::parse(far.out)["solutions"].size(), 0u);
  // UR5: wrist centre at (3, 0, 0.5 + d6) — 3.00 m from the shoulder at d1.
  EXPECT_NE(far.err.find("beyond the arm's 0.912 m"), std::string::npos) << far.err;
  const auto axis = testing::run({"robot", "ik", "--model", "ur5", "--pose", "0.01,0,0.5,0,3.14159,0"});
  EXPECT_EQ(axis.code, 1);
  EXPECT_NE(axis.err.find("inside the shoulder offset d4 = 0.109 m"), std::string::npos) << axis.err;
  const auto nan_pose = testing::run({"robot", "ik", "--pose", "nan,0,0,0,0,0"});
  EXPECT_EQ(nan_pose.code, 1);
  EXPECT_NE(nan_pose.err.find("--pose[0] = nan"), std::string::npos) << nan_pose.err;
  const auto inf_q = testing::run({"robot", "fk", "--q", "0,0,inf,0,0,0"});
  EXPECT_EQ(inf_q.code, 1);
  EXPECT_NE(inf_q.err.find("--q[2] = inf"), std::string::npos) << inf_q.err;
}

}  // namespace
}  // namespace fieldsense::runner
