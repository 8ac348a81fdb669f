// The policies on a hand-built problem whose answers are known in closed
// form: a diagonal belief over 12 points on a ring (the gain of a view is
// then ½ Σ log(1 + σᵢ²/V) over the points it sees), a camera that sees the
// points within 4 cm of its optical axis, and reachability by a callback
// that can refuse any pose.
#include "fieldsense/filter/filter.h"
#include "fieldsense/planning/policy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <Eigen/Cholesky>
#include <limits>
#include <set>

#include "fieldsense/error.h"
#include "fieldsense/sensing/camera.h"

namespace fieldsense::planning {
namespace {

constexpr int kPoints = 12;
constexpr double kVar = 4.0;  // K², every measurement

struct RingProblem {
  geometry::Vertices p = geometry::Vertices::Zero(kPoints, 3);
  filter::DenseKalmanFilter belief;
  std::mt19937_64 rng{7};
  std::set<int> unreachable_targets;  // target views refused by reach
  PlanningProblem problem;

  RingProblem() {
    Eigen::VectorXd mean(kPoints), var(kPoints);
    for (int k = 0; k < kPoints; ++k) {
      const double a = 2 * M_PI * k / kPoints;
      p.row(k) << 0.1 * std::cos(a), 0.1 * std::sin(a), 0.0;
      mean[k] = 500 + 37 * ((k * 5) % kPoints);  // hottest: k = 7 (5·7 mod 12 = 11)
      var[k] = 10 + 13 * ((k * 7) % kPoints);    // most uncertain: k = 5 (7·5 mod 12 = 11)
      problem.eligible.push_back(k);
    }
    belief.add_variables(mean, var);
    problem.belief = &belief;
    problem.positions = &p;
    problem.center = Eigen::Vector3d::Zero();
    problem.reach = [this](const Eigen::Isometry3d& X_WC) -> std::optional<double> {
      for (int k : unreachable_targets)
        if ((X_WC.translation() - aim(k)).norm() < 1e-9) return std::nullopt;
      return 1.0 + X_WC.translation().norm();  // s
    };
    problem.observe = [this](const Eigen::Isometry3d& X_WC) { return seen(X_WC); };
    problem.rng = &rng;
  }
  // The camera centre of the target view of point k at the default stand-off.
  Eigen::Vector3d aim(int k) const { return paper_view(p.row(k).transpose(), problem.center, ViewOptions{}.standoff).X_WC.translation(); }
  // The points within 4 cm of the optical axis (a line through the camera).
  sensing::Observation seen(const Eigen::Isometry3d& X_WC) const {
    const Eigen::Vector3d o = X_WC.translation(), d = X_WC.linear().col(2).normalized();
    sensing::Observation s;
    for (int k = 0; k < kPoints; ++k)
      if ((p.row(k).transpose() - o).cross(d).norm() < 0.04) s.indices.push_back(k);
    s.variance = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(s.indices.size()), kVar);
    return s;
  }
  // The closed form of a view's gain on the diagonal belief.
  double gain(const Eigen::Isometry3d& X_WC) const {
    double g = 0;
    const Eigen::VectorXd var = belief.marginal_variances();
    for (int k : seen(X_WC).indices) g += 0.5 * std::log(1 + var[k] / kVar);
    return g;
  }
};

TEST(Policy, EveryNameMakesItsPolicyAndOthersAreRefused) {
  for (const std::string& name : policy_names()) EXPECT_EQ(make_policy(name)->name(), name);
  EXPECT_EQ(policy_names().size(), 7u);
  try {
    make_policy("hottest");
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("policy = hottest: must be one of fixed, random, max_value"), std::string::npos) << e.what();
  }
  ViewOptions bad;
  bad.standoff = 0;
  EXPECT_THROW(make_policy("fixed", bad), InputError);
}

// The paper's rules aim at the hottest / most uncertain point, and at the
// next one when its view is out of reach.
TEST(Policy, PaperRulesAimAtTheBestReachablePoint) {
  RingProblem r;
  EXPECT_EQ(make_policy("max_value")->choose(r.problem)->view.target, 7);
  EXPECT_EQ(make_policy("max_uncertainty")->choose(r.problem)->view.target, 5);
  r.unreachable_targets = {5};
  const std::optional<ViewChoice> c = make_policy("max_uncertainty")->choose(r.problem);
  EXPECT_EQ(c->view.target, 10);  // variances 10 + 13·(7k mod 12): k = 10 (70 mod 12 = 10) after k = 5's 11
  EXPECT_DOUBLE_EQ(c->view.travel_time, 1.0 + r.aim(10).norm());
  EXPECT_TRUE(std::isnan(c->predicted_gain));
  for (int k = 0; k < kPoints; ++k) r.unreachable_targets.insert(k);
  EXPECT_FALSE(make_policy("max_value")->choose(r.problem));
}

// The information policies' choice is the argmax of the closed-form gain
// (max_information) or of gain per second of travel and settle
// (information_rate) over every candidate.
TEST(Policy, InformationPoliciesPickTheClosedFormBest) {
  RingProblem r;
  r.problem.current_view = sensing::look_at(Eigen::Vector3d(0, 0, 0.5), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX());
  const std::vector<CandidateView> all = spread_candidates(r.problem, ViewOptions{});
  ASSERT_EQ(all.size(), static_cast<size_t>(kPoints + ViewOptions{}.sphere_views + 1));
  double best_ig = -1, best_rate = -1;
  for (const auto& v : all) {
    const double g = r.gain(v.X_WC), t = *r.problem.reach(v.X_WC) + r.problem.settle_time;
    best_ig = std::max(best_ig, g);
    best_rate = std::max(best_rate, g / t);
  }
  const std::optional<ViewChoice> info = make_policy("max_information")->choose(r.problem);
  EXPECT_NEAR(info->predicted_gain, best_ig, 1e-12);
  EXPECT_NEAR(r.gain(info->view.X_WC), best_ig, 1e-12);
  const std::optional<ViewChoice> rate = make_policy("information_rate")->choose(r.problem);
  EXPECT_NEAR(rate->predicted_gain / (rate->view.travel_time + r.problem.settle_time), best_rate, 1e-12);
  EXPECT_GT(best_ig, 0.0);
}

// error_rate: the argmax of the closed-form error reduction per second,
// Σ (σᵢ − √(σᵢ² V / (σᵢ² + V))) over the points seen (the belief is
// diagonal: nothing else changes); it reports the chosen view's gain, and
// plans one view ahead only.
TEST(Policy, ErrorRatePicksTheClosedFormBest) {
  RingProblem r;
  r.problem.current_view = sensing::look_at(Eigen::Vector3d(0, 0, 0.5), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX());
  const Eigen::VectorXd var = r.belief.marginal_variances();
  const auto reduction = [&](const Eigen::Isometry3d& X_WC) {
    double e = 0;
    for (int k : r.seen(X_WC).indices) e += std::sqrt(var[k]) - std::sqrt(var[k] * kVar / (var[k] + kVar));
    return e;
  };
  double best = -1;
  for (const auto& v : spread_candidates(r.problem, ViewOptions{}))
    best = std::max(best, reduction(v.X_WC) / (*r.problem.reach(v.X_WC) + r.problem.settle_time));
  const std::optional<ViewChoice> c = make_policy("error_rate")->choose(r.problem);
  ASSERT_TRUE(c);
  EXPECT_NEAR(reduction(c->view.X_WC) / (c->view.travel_time + r.problem.settle_time), best, 1e-12);
  EXPECT_NEAR(c->predicted_gain, r.gain(c->view.X_WC), 1e-12);
  EXPECT_GT(best, 0.0);
  ViewOptions two;
  two.lookahead = 2;
  EXPECT_THROW(make_policy("error_rate", two), InputError);
}

// planning.lookahead 2: the first view of the best two-view plan, by brute
// force over every pair in closed form (diagonal belief: a point seen m
// times gains ½ log(1 + m σ²/V)); second moves cost 30 s per metre between
// the camera centres, and 1,000 s more from the one-step best view (as if
// the arm had to unwind there), so following the one-step rule fails.
TEST(Policy, LookaheadPicksTheFirstViewOfTheBestTwoViewPlan) {
  RingProblem r;
  r.problem.current_view = sensing::look_at(Eigen::Vector3d(0, 0, 0.5), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX());
  const std::vector<CandidateView> all = filter_views(spread_candidates(r.problem, ViewOptions{}), r.problem.reach);
  const Eigen::VectorXd var = r.belief.marginal_variances();
  const double s = r.problem.settle_time;
  for (const std::string name : {"information_rate", "max_information"}) {
    SCOPED_TRACE(name);
    const bool rate = name == "information_rate";
    const std::optional<ViewChoice> one_step = make_policy(name)->choose(r.problem);
    ASSERT_TRUE(one_step);
    const Eigen::Vector3d stuck = one_step->view.X_WC.translation();
    const auto between = [&](const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
      return 30 * (a.translation() - b.translation()).norm() + ((a.translation() - stuck).norm() < 1e-12 ? 1000 : 0);
    };
    r.problem.travel_between = [&](const Eigen::Isometry3d& from, const std::vector<CandidateView>& to) {
      std::vector<std::optional<double>> t;
      for (const auto& v : to) t.emplace_back(between(from, v.X_WC));
      return t;
    };
    double best = -1, plan_of_one_best = -1;
    std::vector<double> plan(all.size(), -1);
    for (size_t a = 0; a < all.size(); ++a) {
      const double ta = all[a].travel_time + s;
      for (const auto& b : all) {
        std::vector<int> m(kPoints, 0);
        for (int k : r.seen(all[a].X_WC).indices) ++m[static_cast<size_t>(k)];
        for (int k : r.seen(b.X_WC).indices) ++m[static_cast<size_t>(k)];
        double g = 0;
        for (int k = 0; k < kPoints; ++k) g += 0.5 * std::log(1 + m[static_cast<size_t>(k)] * var[k] / kVar);
        const double value = rate ? g / (ta + between(all[a].X_WC, b.X_WC) + s) : g;
        plan[a] = std::max(plan[a], value);
      }
      best = std::max(best, plan[a]);
      if ((all[a].X_WC.translation() - stuck).norm() < 1e-12) plan_of_one_best = plan[a];
    }
    ViewOptions o;
    o.lookahead = 2;
    o.lookahead_views = 1000;  // every view a first one
    const std::optional<ViewChoice> c = make_policy(name, o)->choose(r.problem);
    ASSERT_TRUE(c);
    size_t chosen = all.size();
    for (size_t a = 0; a < all.size(); ++a)
      if ((all[a].X_WC.matrix() - c->view.X_WC.matrix()).norm() < 1e-12) chosen = a;
    ASSERT_LT(chosen, all.size());
    EXPECT_NEAR(plan[chosen], best, 1e-12);
    EXPECT_NEAR(c->predicted_gain, r.gain(c->view.X_WC), 1e-12);  // the first view's own gain
    if (rate) {  // max_information counts no time: the penalty does not move it
      EXPECT_LT(plan_of_one_best, best - 1e-6) << "the one-step best would also be the plan's: the test would not tell";
      EXPECT_GT((c->view.X_WC.translation() - stuck).norm(), 1e-9);
    }
    r.problem.travel_between = nullptr;
  }
}

// With frames on the way (PlanningProblem::on_the_way), a view is scored by
// what it and its path see together: on the diagonal belief a point seen m
// times gains ½ log(1 + m σ²/V). The path here: the view of the point
// opposite the one the view looks at, and the top view.
TEST(Policy, InformationPoliciesScoreWhatThePathSeesToo) {
  RingProblem r;
  const Eigen::Isometry3d top = sensing::look_at(Eigen::Vector3d(0, 0, 0.5), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX());
  const auto path = [&](const Eigen::Isometry3d& X_WC) {
    Eigen::Isometry3d opposite = X_WC;
    opposite.translation().head<2>() *= -1;
    opposite.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix() * X_WC.linear();
    return std::vector<PathFrame>{{0.5, opposite}, {1.0, top}};
  };
  r.problem.on_the_way = path;
  const Eigen::VectorXd var = r.belief.marginal_variances();
  const auto together = [&](const Eigen::Isometry3d& X_WC) {
    std::vector<int> times(kPoints, 0);
    for (int k : r.seen(X_WC).indices) ++times[static_cast<size_t>(k)];
    for (const auto& f : path(X_WC))
      for (int k : r.seen(f.X_WC).indices) ++times[static_cast<size_t>(k)];
    double g = 0;
    for (int k = 0; k < kPoints; ++k) g += 0.5 * std::log(1 + times[static_cast<size_t>(k)] * var[k] / kVar);
    return g;
  };
  double best = -1, best_alone = -1;
  int twice = 0;  // views whose path sees a point again (a gain unlike the sum of the parts')
  for (const auto& v : spread_candidates(r.problem, ViewOptions{})) {
    best = std::max(best, together(v.X_WC));
    best_alone = std::max(best_alone, r.gain(v.X_WC));
    std::set<int> seen;
    for (int k : r.seen(v.X_WC).indices) twice += !seen.insert(k).second;
    for (const auto& f : path(v.X_WC))
      for (int k : r.seen(f.X_WC).indices) twice += !seen.insert(k).second;
  }
  EXPECT_GT(twice, 0);
  EXPECT_GT(best, best_alone + 0.1);
  const std::optional<ViewChoice> info = make_policy("max_information")->choose(r.problem);
  ASSERT_TRUE(info);
  EXPECT_NEAR(info->predicted_gain, best, 1e-12);
  EXPECT_NEAR(together(info->view.X_WC), best, 1e-12);
}

// sensing::combine: the union of the points, ascending, information added
// where a point is in more than one; malformed parts refused.
TEST(Policy, CombinedObservationsAddTheirInformation) {
  sensing::Observation a{{1, 4, 7}, Eigen::Vector3d(2.0, 4.0, 1.0)}, b{{0, 4}, Eigen::Vector2d(3.0, 4.0)};
  const sensing::Observation c = sensing::combine({a, b, a});
  EXPECT_EQ(c.indices, (std::vector<int>{0, 1, 4, 7}));
  ASSERT_EQ(c.variance.size(), 4);
  EXPECT_NEAR(c.variance[0], 3.0, 1e-15);
  EXPECT_NEAR(c.variance[1], 1.0, 1e-15);        // 1 / (1/2 + 1/2)
  EXPECT_NEAR(c.variance[2], 4.0 / 3.0, 1e-15);  // 1 / (3 · 1/4)
  EXPECT_NEAR(c.variance[3], 0.5, 1e-15);
  EXPECT_TRUE(sensing::combine({}).indices.empty());
  sensing::Observation bad{{2}, Eigen::Vector2d(1.0, 1.0)};
  EXPECT_THROW(sensing::combine({a, bad}), InputError);
  bad.variance = Eigen::VectorXd::Constant(1, 0.0);
  EXPECT_THROW(sensing::combine({bad}), InputError);
}

// Persistent reading errors (sensing::NoiseModel::correlation_time): an
// Ornstein–Uhlenbeck error read at times t₁ < … < t_N holds 1ᵀΣ⁻¹1 of
// information about a constant, Σᵢⱼ = V e^{−|tᵢ−tⱼ|/τ}; each reading counted
// with its variance times (1 + ρ)/(1 − ρ), ρ of the time since the one
// before, adds up to exactly that (the OU conditionals), for any spacing.
TEST(Policy, PersistentReadingsCountAsTheCorrelatedErrorsInformation) {
  sensing::NoiseModel noise;
  noise.correlation_time = 2.0;
  EXPECT_EQ(noise.persistence(std::numeric_limits<double>::infinity()), 1.0);
  EXPECT_NEAR(noise.persistence(2.0 * std::log(3.0)), 2.0, 1e-12);  // ρ = 1/3
  EXPECT_EQ(sensing::NoiseModel{}.persistence(0.1), 1.0);           // τ = 0: independent
  const double V = 4.0;
  const std::vector<double> times = {0.0, 0.15, 0.45, 1.6, 1.75, 6.0};
  Eigen::MatrixXd Sigma(6, 6);
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) Sigma(i, j) = V * std::exp(-std::abs(times[static_cast<size_t>(i)] - times[static_cast<size_t>(j)]) / 2.0);
  const double exact = Eigen::VectorXd::Ones(6).dot(Sigma.ldlt().solve(Eigen::VectorXd::Ones(6)));
  // Point 3 read in every part; point 1 in the first and the last only;
  // point 0 once, and before, at measured_at = −0.5.
  std::vector<sensing::Observation> parts;
  for (size_t k = 0; k < times.size(); ++k) {
    sensing::Observation o;
    if (k == 0) o.indices.push_back(0);
    if (k == 0 || k + 1 == times.size()) o.indices.push_back(1);
    o.indices.push_back(3);
    o.variance = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(o.indices.size()), V);
    parts.push_back(o);
  }
  const std::vector<double> measured_at = {-0.5, -std::numeric_limits<double>::infinity(), 0.0, -std::numeric_limits<double>::infinity()};
  const sensing::Observation c = sensing::combine(parts, times, measured_at, noise);
  ASSERT_EQ(c.indices, (std::vector<int>{0, 1, 3}));
  EXPECT_NEAR(1 / c.variance[2], exact, 1e-12 * exact);
  const double rho0 = std::exp(-0.5 / 2.0), rho1 = std::exp(-6.0 / 2.0);
  EXPECT_NEAR(c.variance[0], V * (1 + rho0) / (1 - rho0), 1e-12);
  EXPECT_NEAR(1 / c.variance[1], (1 + (1 - rho1) / (1 + rho1)) / V, 1e-12);
  // τ = 0 is the plain sum of the information; bad times are refused.
  const sensing::Observation plain = sensing::combine(parts, times, {}, sensing::NoiseModel{});
  EXPECT_NEAR(plain.variance[2], V / 6, 1e-12);
  EXPECT_THROW(sensing::combine(parts, {0.0, 1.0}, {}, noise), InputError);
  EXPECT_THROW(sensing::combine(parts, {0.0, 0.15, 0.1, 1.6, 1.75, 6.0}, {}, noise), InputError);
  EXPECT_THROW(sensing::combine(parts, times, {0.0}, noise), InputError);

  // The information policies score a view's readings the same way: on the
  // diagonal belief the gain of a point read `since` after its last
  // reading is ½ log(1 + σ²/(V f)); points read just now are worth less.
  RingProblem r;
  r.problem.noise = noise;
  r.problem.now = 10.0;
  r.problem.measured_at.assign(kPoints, -std::numeric_limits<double>::infinity());
  for (int k = 0; k < kPoints; k += 2) r.problem.measured_at[static_cast<size_t>(k)] = 9.9;  // the even points
  const Eigen::VectorXd var = r.belief.marginal_variances();
  const auto gain = [&](const CandidateView& v) {
    double g = 0;
    const double arrival = r.problem.now + *r.problem.reach(v.X_WC) + r.problem.settle_time;
    for (int k : r.seen(v.X_WC).indices) {
      const double f = noise.persistence(arrival - r.problem.measured_at[static_cast<size_t>(k)]);
      g += 0.5 * std::log(1 + var[k] / (kVar * f));
    }
    return g;
  };
  double best = -1, best_independent = -1;
  for (const auto& v : spread_candidates(r.problem, ViewOptions{})) best = std::max(best, gain(v)), best_independent = std::max(best_independent, r.gain(v.X_WC));
  const std::optional<ViewChoice> info = make_policy("max_information")->choose(r.problem);
  ASSERT_TRUE(info);
  EXPECT_NEAR(info->predicted_gain, best, 1e-12);
  EXPECT_NEAR(gain(info->view), best, 1e-12);
  EXPECT_LT(best, best_independent - 0.05);
}

// fixed keeps the first reachable hemisphere view (or the one fixed_view names) for good, and carries it
// through a checkpoint; random picks among the reachable candidates,
// repeatably for a given generator.
TEST(Policy, FixedKeepsItsPoseAndRandomIsRepeatable) {
  RingProblem r;
  const std::unique_ptr<Policy> fixed = make_policy("fixed");
  const Eigen::Isometry3d first = fixed->choose(r.problem)->view.X_WC;
  EXPECT_TRUE(first.isApprox(sphere_views(r.problem.center, ViewOptions{}.standoff, 24, true)[0].X_WC));
  r.problem.center = Eigen::Vector3d(0.01, 0, 0);  // the part changes: the camera stays
  EXPECT_TRUE(fixed->choose(r.problem)->view.X_WC.isApprox(first));
  const std::unique_ptr<Policy> resumed = make_policy("fixed");
  resumed->restore(fixed->state());
  EXPECT_TRUE(resumed->choose(r.problem)->view.X_WC.isApprox(first));
  EXPECT_THROW(resumed->restore({1, 2, 3}), InputError);
  EXPECT_THROW(make_policy("random")->restore({1}), InputError);

  // planning.fixed_view picks one of the fixed_search views by number,
  // reachable or not; a number past them is refused, naming both keys.
  ViewOptions numbered;
  numbered.fixed_search = 5, numbered.fixed_view = 3;
  EXPECT_TRUE(make_policy("fixed", numbered)->choose(r.problem)->view.X_WC.isApprox(
      sphere_views(r.problem.center, numbered.standoff, 5, true)[3].X_WC));
  numbered.fixed_view = 5;
  try {
    make_policy("fixed", numbered);
    ADD_FAILURE() << "fixed_view 5 of 5 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("planning.fixed_view = 5: must be < planning.fixed_search = 5"), std::string::npos) << e.what();
  }

  const std::vector<CandidateView> all = spread_candidates(r.problem, ViewOptions{});
  std::mt19937_64 again{7};
  const std::unique_ptr<Policy> random = make_policy("random");
  for (int i = 0; i < 20; ++i) {
    const Eigen::Isometry3d pick = random->choose(r.problem)->view.X_WC;
    const int k = std::uniform_int_distribution<int>(0, static_cast<int>(all.size()) - 1)(again);
    EXPECT_TRUE(pick.isApprox(all[static_cast<size_t>(k)].X_WC)) << i;
  }
}

}  // namespace
}  // namespace fieldsense::planning
