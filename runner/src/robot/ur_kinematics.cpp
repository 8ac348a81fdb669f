#include "fieldsense/runner/robot/ur_kinematics.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "fieldsense/error.h"

namespace fieldsense::runner::robot {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kAlpha[6] = {kPi / 2, 0, 0, kPi / 2, -kPi / 2, 0};

// Standard DH: Rz(θ) Tz(d) Tx(a) Rx(α).
Eigen::Matrix4d dh(double theta, double d, double a, double alpha) {
  const double ct = std::cos(theta), st = std::sin(theta), ca = std::cos(alpha), sa = std::sin(alpha);
  Eigen::Matrix4d T;
  T << ct, -st * ca, st * sa, a * ct, st, ct * ca, -ct * sa, a * st, 0, sa, ca, d, 0, 0, 0, 1;
  return T;
}

std::array<double, 6> dh_a(const UrModel& m) { return {0, m.a2, m.a3, 0, 0, 0}; }
std::array<double, 6> dh_d(const UrModel& m) { return {m.d1, 0, 0, m.d4, m.d5, m.d6}; }

double wrap(double x) {
  x = std::fmod(x + kPi, 2 * kPi);
  if (x <= 0) x += 2 * kPi;
  return x - kPi;
}

}  // namespace

UrModel UrModel::ur5() { return {"ur5", 0.089159, -0.425, -0.39225, 0.10915, 0.09465, 0.0823}; }
UrModel UrModel::ur5e() { return {"ur5e", 0.1625, -0.425, -0.3922, 0.1333, 0.0997, 0.0996}; }
UrModel UrModel::ur10() { return {"ur10", 0.1273, -0.612, -0.5723, 0.163941, 0.1157, 0.0922}; }
UrModel UrModel::by_name(const std::string& name) {
  if (name == "ur5") return ur5();
  if (name == "ur5e") return ur5e();
  if (name == "ur10") return ur10();
  throw InputError("robot.model = " + name + ": must be one of ur5, ur5e, ur10");
}

std::array<Eigen::Vector3d, 7> joint_origins(const UrModel& m, const Joints& q) {
  const auto a = dh_a(m), d = dh_d(m);
  std::array<Eigen::Vector3d, 7> o;
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  o[0] = Eigen::Vector3d::Zero();
  for (int i = 0; i < 6; ++i) {
    T = T * dh(q[static_cast<size_t>(i)], d[static_cast<size_t>(i)], a[static_cast<size_t>(i)], kAlpha[i]);
    o[static_cast<size_t>(i) + 1] = T.block<3, 1>(0, 3);
  }
  return o;
}

Eigen::Isometry3d forward_kinematics(const UrModel& m, const Joints& q) {
  const auto a = dh_a(m), d = dh_d(m);
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  for (int i = 0; i < 6; ++i) T = T * dh(q[static_cast<size_t>(i)], d[static_cast<size_t>(i)], a[static_cast<size_t>(i)], kAlpha[i]);
  Eigen::Isometry3d X;
  X.matrix() = T;
  return X;
}

std::vector<Joints> inverse_kinematics(const UrModel& m, const Eigen::Isometry3d& X, double q6_hint) {
  const auto a = dh_a(m), d = dh_d(m);
  const Eigen::Vector3d p = X.translation();
  const Eigen::Vector3d xa = X.linear().col(0), ya = X.linear().col(1), za = X.linear().col(2);
  std::vector<Joints> out;
  // θ1: the wrist centre p5 = p − d6 z lies at distance d4 from the plane of the arm.
  const Eigen::Vector3d p5 = p - m.d6 * za;
  const double r = std::hypot(p5.x(), p5.y());
  if (r < std::abs(m.d4) - 1e-12) return out;  // inside the shoulder cylinder: unreachable
  const double psi = std::atan2(p5.y(), p5.x());
  const double phi = std::acos(std::clamp(m.d4 / r, -1.0, 1.0));
  for (int s1 : {1, -1}) {
    const double q1 = psi + s1 * phi + kPi / 2;
    const double c1 = std::cos(q1), sn1 = std::sin(q1);
    // θ5 from the flange's offset along z1 = (sin θ1, −cos θ1, 0).
    const double c5 = (p.x() * sn1 - p.y() * c1 - m.d4) / m.d6;
    if (std::abs(c5) > 1 + 1e-9) continue;
    const double a5 = std::acos(std::clamp(c5, -1.0, 1.0));
    for (int s5 : {1, -1}) {
      const double q5 = s5 * a5;
      const double sn5 = std::sin(q5);
      // θ6 from z1 seen in the flange frame: z1·x6 = s5 c6, z1·y6 = −s5 s6.
      double q6 = q6_hint;
      if (std::abs(sn5) > 1e-10) {
        const double zx = xa.x() * sn1 - xa.y() * c1, zy = ya.x() * sn1 - ya.y() * c1;
        q6 = std::atan2(-zy / sn5, zx / sn5);
      }
      // The planar 3R arm (joints 2–4) in frame 1.
      Eigen::Matrix4d T01 = dh(q1, d[0], a[0], kAlpha[0]);
      Eigen::Matrix4d T45 = dh(q5, d[4], a[4], kAlpha[4]);
      Eigen::Matrix4d T56 = dh(q6, d[5], a[5], kAlpha[5]);
      const Eigen::Matrix4d T14 = T01.inverse() * X.matrix() * (T45 * T56).inverse();
      const double px = T14(0, 3), py = T14(1, 3);
      const double c3 = (px * px + py * py - m.a2 * m.a2 - m.a3 * m.a3) / (2 * m.a2 * m.a3);
      if (std::abs(c3) > 1 + 1e-9) continue;
      const double a3 = std::acos(std::clamp(c3, -1.0, 1.0));
      for (int s3 : {1, -1}) {
        const double q3 = s3 * a3;
        const double q2 = std::atan2(py, px) - std::atan2(m.a3 * std::sin(q3), m.a2 + m.a3 * std::cos(q3));
        const double q234 = std::atan2(T14(1, 0), T14(0, 0));
        const double q4 = q234 - q2 - q3;
        Joints q = {wrap(q1), wrap(q2), wrap(q3), wrap(q4), wrap(q5), wrap(q6)};
        bool dup = false;
        for (const Joints& o : out) {
          double dmax = 0;
          for (int i = 0; i < 6; ++i) dmax = std::max(dmax, std::abs(wrap(o[static_cast<size_t>(i)] - q[static_cast<size_t>(i)])));
          dup = dup || dmax < 1e-9;
        }
        if (!dup) out.push_back(q);
      }
    }
  }
  return out;
}

std::vector<Joints> sorted_by_distance(const std::vector<Joints>& solutions, const Joints& current) {
  std::vector<std::pair<double, Joints>> scored;
  for (Joints q : solutions) {
    double worst = 0;
    for (int i = 0; i < 6; ++i) {
      double& v = q[static_cast<size_t>(i)];
      const double c = current[static_cast<size_t>(i)];
      v = c + wrap(v - c);  // nearest equivalent angle
      if (v > 2 * kPi) v -= 2 * kPi;
      if (v < -2 * kPi) v += 2 * kPi;
      worst = std::max(worst, std::abs(v - c));
    }
    scored.emplace_back(worst, q);
  }
  std::stable_sort(scored.begin(), scored.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<Joints> out;
  for (auto& s : scored) out.push_back(s.second);
  return out;
}

Eigen::Vector3d rotation_vector(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.axis() * aa.angle();
}

Eigen::Matrix3d from_rotation_vector(const Eigen::Vector3d& r) {
  const double angle = r.norm();
  if (angle < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, r / angle).toRotationMatrix();
}

}  // namespace fieldsense::runner::robot
