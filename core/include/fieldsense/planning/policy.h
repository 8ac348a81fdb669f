// The view-selection policies (paper Algorithm 1's "choose the next view"):
// one interface, one class per policy, created by name. A policy sees the
// belief predicted to the camera's arrival, the state's geometry and two
// callbacks — where a camera can go (and how long it takes) and what a pose
// would see — and knows nothing of robots or cameras.
//
// Adding a policy: a class deriving from Policy in its own source file under
// core/src/planning/policies/, and its name and factory in the registry
// (core/src/planning/policy.cpp).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "fieldsense/filter/belief.h"
#include "fieldsense/geometry/mesh.h"
#include "fieldsense/options.h"
#include "fieldsense/planning/planner.h"
#include "fieldsense/sensing/visibility.h"

namespace fieldsense::planning {

/// Where the candidate views come from (the config's planning.* keys and
/// the policies' fixed constants).
struct ViewOptions {
  double standoff = 0.3;  ///< m, distance of a target view's camera from its point (and the hemisphere's radius)
  int targets = 24;       ///< target views, aimed at exterior points evenly spread (information policies, random)
  int sphere_views = 24;  ///< views on the upper hemisphere around the part (0: the target views only)
  /// The paper's rules: the best-scoring points tried in order until one
  /// has a reachable view (not a config key).
  int ranked_targets = 20;
  /// fixed: the hemisphere views (at `standoff` around the part's centre,
  /// from the top down) searched, once, for the static camera.
  int fixed_search = 24;
  /// fixed: which of them (0-based); −1, the first reachable one. A view
  /// that cannot be reached leaves the camera where it is, without captures.
  int fixed_view = -1;
  /// max_information, information_rate: 1 scores each view alone; 2 scores
  /// a view by the best two-view plan it starts (itself, then any
  /// candidate, the second's gain conditioned on the first: total gain, or
  /// total gain per second of both moves and settles), over its
  /// `lookahead_views` best views by the one-step score.
  int lookahead = 1;
  int lookahead_views = 8;
  /// max_information, information_rate (one step): the relative gap of
  /// best_view_bounded. 0: the exact best view; g > 0: a view whose score
  /// is at least 1/(1 + g) of the best, found with fewer columns.
  double relative_gap = 0.0;
  /// The config keys under planning, with their ranges.
  template <typename V, typename O>
  static void fields(V& v, O& o) {
    v.field("standoff", o.standoff, 0.0, 2.0, true);
    v.field("targets", o.targets, 1, 10000);
    v.field("sphere_views", o.sphere_views, 0, 100000);
    v.field("fixed_search", o.fixed_search, 1, 10000);
    v.field("fixed_view", o.fixed_view, -1, 9999);
    v.field("lookahead", o.lookahead, 1, 2);
    v.field("lookahead_views", o.lookahead_views, 1, 1000);
    v.field("relative_gap", o.relative_gap, 0.0, 1.0);
  }
  /// Throws InputError naming the key ("planning.standoff = 0: must be
  /// finite and in (0, 2]").
  void validate() const;
};

/// What a policy decides on at one planning instant.
/// A frame captured on the way to a view: its camera pose (optical) and
/// when, in seconds from the plan.
struct PathFrame {
  double offset = 0;
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
};

struct PlanningProblem {
  const filter::Filter* belief = nullptr;         ///< predicted to the camera's arrival
  const geometry::Vertices* positions = nullptr;  ///< the state's points, world frame (n × 3)
  std::vector<int> eligible;                      ///< state indices of the exterior points (view targets)
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  ///< of the part's present points
  std::optional<Eigen::Isometry3d> current_view;  ///< the camera's pose now: staying is a candidate
  ReachabilityFn reach;                           ///< travel time to a pose, nothing if unreachable
  /// What a camera pose would see (the information policies' gains).
  std::function<sensing::Observation(const Eigen::Isometry3d& X_WC)> observe;
  /// The frames a move to X_WC would capture on the way, in time order
  /// (unset or empty: none): the information policies score a view by what
  /// it and its path see together (sensing::combine over time).
  std::function<std::vector<PathFrame>(const Eigen::Isometry3d& X_WC)> on_the_way;
  /// Travel times from the pose `from` (reached from the camera's current
  /// pose) to each of `to`, nothing where unreachable (planning.lookahead 2;
  /// unset: one step only).
  std::function<std::vector<std::optional<double>>(const Eigen::Isometry3d& from, const std::vector<CandidateView>& to)>
      travel_between;
  double settle_time = 0.5;          ///< s, after each move (information_rate's cost)
  /// When a reading's error persists (noise.correlation_time > 0), a view's
  /// readings count by the time since their point's previous one: at
  /// `measured_at` (per state point, s, −inf: never; empty: never), the
  /// frames on the way at now + their offset, the view at now + travel +
  /// settle.
  double now = 0;                    ///< s
  std::vector<double> measured_at;
  sensing::NoiseModel noise;
  std::mt19937_64* rng = nullptr;    ///< random's generator (its state is the caller's to checkpoint)
};

/// A policy's choice.
struct ViewChoice {
  CandidateView view;  ///< with its travel time
  /// Information gain of the view on the problem's belief, where the policy
  /// computed it (NaN otherwise).
  double predicted_gain = std::nan("");
};

class Policy {
 public:
  virtual ~Policy() = default;
  virtual std::string name() const = 0;
  /// The next view, or nothing when no candidate is reachable now.
  virtual std::optional<ViewChoice> choose(const PlanningProblem& problem) = 0;
  /// What the policy carries from one choice to the next, as numbers, for
  /// a checkpoint (none by default); `restore` takes it back.
  virtual std::vector<double> state() const { return {}; }
  /// Throws InputError when `state` is not one this policy wrote.
  virtual void restore(const std::vector<double>& state);
};

/// The policy called `name` (one of policy_names()); InputError naming the
/// value and the choices otherwise, or when the options are invalid.
std::unique_ptr<Policy> make_policy(const std::string& name, const ViewOptions& options = {});
/// fixed, random, max_value, max_uncertainty, max_information, information_rate.
const std::vector<std::string>& policy_names();

/// paper_view aimed at state point k from the problem's centre, nothing
/// when k is the centre itself (no direction to look from).
std::optional<CandidateView> target_view(const PlanningProblem& problem, int k, double standoff);
/// The spread candidate set: target views on every s-th eligible point,
/// s = max(1, ⌊|eligible| / targets⌋) (so between `targets` and twice as
/// many), the hemisphere views, then the current view (staying costs no
/// travel).
std::vector<CandidateView> spread_candidates(const PlanningProblem& problem, const ViewOptions& options);

}  // namespace fieldsense::planning
