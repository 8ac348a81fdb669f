// Choosing the next view (docs/planning.md): candidate camera poses, the
// exact information gain of each in parallel, and the policies — the
// paper's two rules (Algorithm 3) and the information-driven ones. No robot
// code: reachability and travel time come in through a callback.
//
// The belief given to these functions should be the one predicted to the
// time the camera will arrive (the runner predicts a copy of its filter).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "fieldsense/filter/belief.h"
#include "fieldsense/geometry/mesh.h"
#include "fieldsense/sensing/visibility.h"

namespace fieldsense::planning {

struct CandidateView {
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();  ///< optical camera pose
  int target = -1;            ///< the point a paper-rule view aims at (-1 for sampled views)
  double travel_time = 0;     ///< s, from the reachability callback
};

/// Paper Algorithm 3's view of point p_WT: sensor at c + α (p_WT − c),
/// looking along −d/‖d‖ (back through the point towards the centre c), α
/// chosen so that the stand-off ‖sensor − p_WT‖ is `standoff`.
CandidateView paper_view(const Eigen::Vector3d& p_WT, const Eigen::Vector3d& center, double standoff = 0.4,
                         const Eigen::Vector3d& up_W = Eigen::Vector3d::UnitZ());

/// `count` views on a sphere (or the upper hemisphere, z ≥ centre) of
/// radius `radius` around `center`, looking at it: a Fibonacci lattice.
std::vector<CandidateView> sphere_views(const Eigen::Vector3d& center, double radius, int count, bool hemisphere,
                                        const Eigen::Vector3d& up_W = Eigen::Vector3d::UnitZ());

/// The belief to score views on: `belief` predicted `horizon` seconds ahead
/// (the camera's expected arrival) with one lumped implicit step of the
/// last step's linearization, M_τ = I + (τ/dt)(M − I), W_τ = (τ/dt) W; the
/// mean stays as it is (the gains depend on the covariance alone; points
/// entering or leaving meanwhile are not anticipated). A copy; `belief` is
/// left as it is. InputError when M or W does not fit the belief.
std::unique_ptr<filter::Filter> predict_to_arrival(const filter::Filter& belief, const Eigen::SparseMatrix<double>& M,
                                                   const Eigen::VectorXd& W, double dt, double horizon);

/// `belief` given readings of `seen` (their variances as the observation's):
/// a copy updated on the readings the belief expects (z = C x̂, so the mean
/// stays and the covariance is conditioned — the gains depend on the
/// covariance alone; exact for the Kalman filters). What a policy scores
/// its views on when other cameras read `seen` at the same time. InputError
/// when an index is outside the belief.
std::unique_ptr<filter::Filter> given_readings(const filter::Filter& belief, const sensing::Observation& seen);

/// Travel time (s) to a camera pose, or nothing if it cannot be reached.
using ReachabilityFn = std::function<std::optional<double>(const Eigen::Isometry3d& X_WC)>;

/// Keeps the views whose camera centre lies outside every keep-out box and
/// that `reach` accepts (their travel time recorded), in order, up to
/// `max_count` of them (the rest are not tried); `reach` may be empty.
std::vector<CandidateView> filter_views(const std::vector<CandidateView>& views, const ReachabilityFn& reach,
                                        const std::vector<Eigen::AlignedBox3d>& keep_out = {},
                                        size_t max_count = static_cast<size_t>(-1));

/// Exact information gains IG_v = ½ log det(I + V^{-1/2} C_v P C_vᵀ V^{-1/2})
/// of many views on one belief: one covariance block over the union of the
/// observed points, then one small Cholesky per view, in parallel (OpenMP;
/// results do not depend on the thread count).
std::vector<double> information_gains(const filter::Filter& belief, const std::vector<sensing::Observation>& views);

/// The expected error reduction of each view, K: Σ_{i∈U} (σ_i − σ_i|v)
/// over the union U of every view's points, σ_i the marginal standard
/// deviation and σ_i|v the one after the view's readings (exact: the
/// Kalman update of the block over U, P_UU − P_Uv (P_vv + V)⁻¹ P_vU, from
/// one Cholesky and one triangular solve per view). A Gaussian error's
/// expected magnitude is √(2/π) σ, so this is the drop of the summed
/// expected absolute errors over U, over √(2/π); unlike the information
/// gain it weighs a point by how far off it can be, not by the ratio of
/// its variances. Each view is computed by one thread with a fixed
/// operation order: bit-identical for any thread count. InputError for a
/// bad variance or index.
std::vector<double> error_reductions(const filter::Filter& belief, const std::vector<sensing::Observation>& views);

/// Exact gains of each view given that another is observed first:
/// G(g, v) = IG(views[v] | given[g]) = IG(given[g] ∪ views[v]) − IG(given[g])
/// (the chain rule; the two views' readings with independent noise, a
/// point in both read twice). One covariance block over the union of all
/// their points, conditioned on each given view in turn (an exact Kalman
/// update of the block), then the views scored on it as in
/// information_gains.
Eigen::MatrixXd conditional_information_gains(const filter::Filter& belief, const std::vector<sensing::Observation>& given,
                                              const std::vector<sensing::Observation>& views);

/// Lazy-greedy batch of `count` views maximizing the joint information gain
/// (submodular for independent view noise): returns the chosen view indices
/// in selection order and each one's marginal gain.
struct BatchSelection {
  std::vector<int> views;
  std::vector<double> gains;
};
BatchSelection greedy_batch(const filter::Filter& belief, const std::vector<sensing::Observation>& views, int count);

/// The scores the policies rank by (policy.h has the policies themselves).
enum class Rule { kMaxValue, kMaxUncertainty, kMaxInformation, kInformationRate, kErrorRate };
Rule parse_rule(const std::string& name);  ///< "max_value", ...; InputError naming the value otherwise
std::string to_string(Rule r);

/// The paper's rules: the state indices among `eligible` (all if empty)
/// with the highest mean (kMaxValue) or marginal variance
/// (kMaxUncertainty), best first, at most `count` of them.
std::vector<int> paper_targets(const filter::Filter& belief, Rule rule, const std::vector<int>& eligible, size_t count);
/// The first of paper_targets (−1 if there is none).
int paper_target(const filter::Filter& belief, Rule rule, const std::vector<int>& eligible = {});

/// What best_view ranks by: `gain` (kMaxInformation) or gain per second of
/// `seconds` (kInformationRate, and kErrorRate, whose gain is the error
/// reduction); InputError for the paper's rules.
double view_score(double gain, double seconds, Rule rule);

/// Index of the best view by information (kMaxInformation: argmax IG) or
/// information rate (kInformationRate: IG / (travel_time + settle)); ties go
/// to the lower index. −1 if there are no views.
int best_view(const std::vector<double>& gains, const std::vector<CandidateView>& views, Rule rule,
              double settle_time = 0.5);

/// What best_view_bounded found: the view best_view would pick from
/// information_gains (the same view up to rounding; ties to the lower
/// index) and its exact gain, and how much scoring it took.
struct BoundedChoice {
  int view = -1;                ///< index into the views; −1 if there are none
  double gain = std::nan("");   ///< its exact information gain
  int scored = 0;               ///< views whose exact scoring was started
  int completed = 0;            ///< of those, scored to the end (the rest stopped by their bound)
  long columns = 0;             ///< covariance columns solved for (of the union's points)
};

/// The best view by information (kMaxInformation) or information rate
/// (kInformationRate, gain per second of travel_time + settle_time) without
/// scoring every view to the end. A view's gain is at most
/// ½ Σ log(1 + P_ii / V_ii) (Hadamard's inequality, from the marginal
/// variances); views are taken in the order of that bound on their score,
/// only while it can still beat the best score found. Each view's Cholesky
/// is left-looking, a panel at a time on points whose covariance columns
/// are solved, and stops as soon as its gain so far plus the same bound on
/// the conditioned rest (the chain rule) cannot win. Columns
/// (cross_covariance) are solved only where a view needs them, each point
/// once. Batch and panel sizes are fixed: the steps, the counts and the
/// result do not depend on the thread count. With a relative gap g > 0 a
/// view is scored only while its bound exceeds (1 + g) × the best score
/// found (branch and bound's relative gap): the choice's score is at least
/// 1/(1 + g) of the best, its gain exact; g = 0 is the exact best.
/// InputError for the paper's rules, error_rate, a size mismatch, a bad
/// variance or index, or a gap outside [0, 1].
BoundedChoice best_view_bounded(const filter::Filter& belief, const std::vector<sensing::Observation>& views,
                                const std::vector<CandidateView>& candidates, Rule rule, double settle_time = 0.5,
                                double relative_gap = 0.0);

}  // namespace fieldsense::planning
