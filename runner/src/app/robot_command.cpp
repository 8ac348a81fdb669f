// `fieldsense robot fk|ik`: check a cell's poses against the controller
// (Base frame, metres, rotation vectors as the UR controller reports them).
#include <nlohmann/json.hpp>

#include <ostream>

#include "commands.h"
#include "fieldsense/error.h"
#include "fieldsense/runner/robot/ur_kinematics.h"

namespace fieldsense::runner {

void add_robot_command(CLI::App& app, CommandContext& ctx) {
  CLI::App* robot = app.add_subcommand("robot", "UR kinematics in the controller's Base frame (docs/drivers.md)");
  robot->require_subcommand(1);
  struct Args {
    std::string model = "ur5";
    std::vector<double> q, pose, near;
  };
  auto args = std::make_shared<Args>();
  const auto models = CLI::IsMember({"ur5", "ur5e", "ur10"});
  CLI::App* fk = robot->add_subcommand("fk", "Flange pose for joint angles");
  fk->add_option("--model", args->model, "ur5 (CB3), ur5e or ur10 (CB3)")->check(models);
  fk->add_option("--q", args->q, "Joint angles q1,…,q6 (rad)")->required()->delimiter(',')->expected(6);
  fk->callback([&ctx, args] {
    ctx.action = [&ctx, args] {
      const robot::UrModel m = robot::UrModel::by_name(args->model);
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
  ik->add_option("--pose", args->pose, "x,y,z (m), rx,ry,rz (rotation vector, rad) in Base")->required()->delimiter(',')->expected(6);
  ik->add_option("--near", args->near, "Current joints q1,…,q6: solutions sorted by distance to them, angles unwrapped near them")
      ->delimiter(',')
      ->expected(6);
  ik->callback([&ctx, args] {
    ctx.action = [&ctx, args] {
      const robot::UrModel m = robot::UrModel::by_name(args->model);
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
      ctx.out << j.dump() << "\n";
      return 0;
    };
  });
}

}  // namespace fieldsense::runner
