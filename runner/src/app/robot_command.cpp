// `fieldsense robot fk|ik`: check a cell's poses against the controller
// (Base frame, metres, rotation vectors as the UR controller reports them).
#include <cmath>
#include <numbers>
#include <nlohmann/json.hpp>

#include <ostream>

#include <spdlog/logger.h>

#include "commands.h"
#include "fieldsense/runner/cli.h"
#include "fieldsense/error.h"
#include "fieldsense/runner/robot/ur_kinematics.h"

namespace fieldsense::runner {

namespace {

// UR joints turn ±360°: an angle outside that is no posture of the arm.
void check_joint_angles(const std::string& flag, const std::vector<double>& q) {
  for (size_t i = 0; i < q.size(); ++i)
    if (!(std::abs(q[i]) <= 2 * std::numbers::pi + 1e-9))
      throw InputError(flag + "[" + std::to_string(i) + "] = " + std::to_string(q[i]) + " rad: expected a finite angle within ±2π (a UR joint turns ±360°)");
}

}  // namespace

void add_robot_command(CLI::App& app, CommandContext& ctx) {
  CLI::App* robot = app.add_subcommand("robot", "UR kinematics in the controller's Base frame (docs/drivers.md)");
  robot->require_subcommand(1);
  struct Args {
    std::string model = "ur5";
    std::vector<double> q, pose, near;
  };
  auto args = std::make_shared<Args>();
  // Each comma-separated value given (CLI11 reads an empty one as 0).
  const CLI::Validator given([](std::string& v) { return v.empty() ? std::string("an empty value") : std::string(); }, "", "GIVEN");
  const auto models = CLI::IsMember({"ur5", "ur5e", "ur10"});
  CLI::App* fk = robot->add_subcommand("fk", "Flange pose for joint angles");
  fk->add_option("--model", args->model, "ur5 (CB3), ur5e or ur10 (CB3)")->check(models);
  fk->add_option("--q", args->q, "Joint angles q1,…,q6 (rad)")->required()->delimiter(',')->expected(6)->check(given);
  fk->callback([&ctx, args] {
    ctx.action = [&ctx, args] {
      const robot::UrModel m = robot::UrModel::by_name(args->model);
      check_joint_angles("robot fk: --q", args->q);
      robot::Joints q;
      std::copy(args->q.begin(), args->q.end(), q.begin());
      const Eigen::Isometry3d X = robot::forward_kinematics(m, q);
      const Eigen::Vector3d r = robot::rotation_vector(X.linear());
      nlohmann::json j;
      j["position"] = {X.translation().x(), X.translation().y(), X.translation().z()};
      j["rotvec"] = {r.x(), r.y(), r.z()};
      nlohmann::json M = nlohmann::json::array();
      for (int i = 0; i < 4; ++i) M.push_back({X(i, 0), X(i, 1), X(i, 2), X(i, 3)});
      j["matrix"] = M;
      ctx.out << j.dump() << "\n";
      return 0;
    };
  });
  CLI::App* ik = robot->add_subcommand("ik", "All joint solutions for a flange pose");
  ik->add_option("--model", args->model, "ur5 (CB3), ur5e or ur10 (CB3)")->check(models);
  ik->add_option("--pose", args->pose, "x,y,z (m), rx,ry,rz (rotation vector, rad) in Base")->required()->delimiter(',')->expected(6)->check(given);
  ik->add_option("--near", args->near, "Current joints q1,…,q6: solutions sorted by distance to them, angles unwrapped near them")
      ->delimiter(',')
      ->expected(6)
      ->check(given);
  ik->callback([&ctx, args] {
    ctx.action = [&ctx, args] {
      const robot::UrModel m = robot::UrModel::by_name(args->model);
      for (size_t i = 0; i < 3; ++i)
        if (!(std::abs(args->pose[i]) <= 1000))
          throw InputError("robot ik: --pose[" + std::to_string(i) + "] = " + std::to_string(args->pose[i]) +
                           " m: expected a finite position within ±1000 m of Base");
      const double angle = Eigen::Vector3d(args->pose[3], args->pose[4], args->pose[5]).norm();
      if (!(std::isfinite(args->pose[3]) && std::isfinite(args->pose[4]) && std::isfinite(args->pose[5]) && angle <= 2 * std::numbers::pi))
        throw InputError("robot ik: --pose rotation vector (" + std::to_string(args->pose[3]) + ", " + std::to_string(args->pose[4]) + ", " +
                         std::to_string(args->pose[5]) + "): expected finite values, its length (the angle) at most 2π rad");
      check_joint_angles("robot ik: --near", args->near);
      Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
      X.translation() << args->pose[0], args->pose[1], args->pose[2];
      X.linear() = robot::from_rotation_vector(Eigen::Vector3d(args->pose[3], args->pose[4], args->pose[5]));
      robot::Joints near{};
      if (!args->near.empty()) std::copy(args->near.begin(), args->near.end(), near.begin());
      std::vector<robot::Joints> sols = robot::inverse_kinematics(m, X, near[5]);
      if (!args->near.empty()) sols = robot::sorted_by_distance(sols, near);
      nlohmann::json j;
      j["solutions"] = nlohmann::json::array();
      for (const auto& q : sols) j["solutions"].push_back(std::vector<double>(q.begin(), q.end()));
      if (sols.empty()) {
        // Why: the wrist centre (d6 behind the flange along its z) must be
        // at least d4 from the base's z axis (the shoulder offset), and the
        // shoulder-to-wrist distance within what the two links span.
        const Eigen::Vector3d p5 = X.translation() - m.d6 * X.linear().col(2);
        const double radial = p5.head<2>().norm();
        const double span = std::abs(m.a2) + std::abs(m.a3) + m.d5;
        const double dist = (p5 - Eigen::Vector3d(0, 0, m.d1)).norm();
        char why[256];
        if (radial < m.d4)
          std::snprintf(why, sizeof why, "its wrist centre is %.3f m from the base's z axis, inside the shoulder offset d4 = %.3f m",
                        radial, m.d4);
        else if (dist > span)
          std::snprintf(why, sizeof why, "its wrist centre is %.3f m from the shoulder, beyond the arm's %.3f m", dist, span);
        else
          std::snprintf(why, sizeof why, "the elbow cannot place the wrist there with this orientation");
        j["reason"] = why;
        ctx.out << j.dump() << "\n";
        ctx.log->error("robot ik: no " + args->model + " joint solution for the pose: " + std::string(why));
        return kExitError;
      }
      ctx.out << j.dump() << "\n";
      return 0;
    };
  });
}

}  // namespace fieldsense::runner
