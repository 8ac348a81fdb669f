// max_information and information_rate: the reachable view of the spread
// candidate set with the best exact information gain on the belief, or gain
// per second of travel and settle (best_view_bounded: the views that
// cannot win are not scored to the end); error_rate: the best expected
// error reduction per second (error_reductions, every view scored). A
// view's observation includes the frames its path captures, when the
// problem says which; with persistent reading errors each reading counts by
// the time since its point's previous one. With planning.lookahead 2 a view
// is scored by the best two-view plan it starts.
#include "policies.h"

#include <algorithm>

#include "fieldsense/error.h"

namespace fieldsense::planning::policies {
namespace {

class InformationPolicy final : public Policy {
 public:
  InformationPolicy(const ViewOptions& options, Rule rule) : options_(options), rule_(rule) {
    if (rule_ == Rule::kErrorRate && options_.lookahead >= 2)
      throw InputError("planning.lookahead = " + std::to_string(options_.lookahead) + ": error_rate plans one view ahead (1)");
  }
  std::string name() const override { return to_string(rule_); }

  std::optional<ViewChoice> choose(const PlanningProblem& problem) override {
    const std::vector<CandidateView> reachable = filter_views(spread_candidates(problem, options_), problem.reach);
    if (reachable.empty()) return std::nullopt;
    std::vector<sensing::Observation> seen, settled;
    seen.reserve(reachable.size());
    settled.reserve(reachable.size());
    for (const auto& v : reachable) {
      std::vector<sensing::Observation> parts;
      std::vector<double> times;
      if (problem.on_the_way)
        for (const PathFrame& f : problem.on_the_way(v.X_WC)) parts.push_back(problem.observe(f.X_WC)), times.push_back(problem.now + f.offset);
      settled.push_back(problem.observe(v.X_WC));
      parts.push_back(settled.back());
      times.push_back(problem.now + v.travel_time + problem.settle_time);
      seen.push_back(sensing::combine(parts, times, problem.measured_at, problem.noise));
    }
    if (options_.lookahead >= 2 && problem.travel_between && reachable.size() > 1) {
      const std::vector<double> gains = information_gains(*problem.belief, seen);
      const int best = two_step(problem, reachable, seen, settled, gains);
      return ViewChoice{reachable[static_cast<size_t>(best)], gains[static_cast<size_t>(best)]};
    }
    if (rule_ == Rule::kErrorRate) {
      // Every view's expected error reduction per second; the gain reported
      // is the chosen view's information gain.
      const int best = best_view(error_reductions(*problem.belief, seen), reachable, rule_, problem.settle_time);
      return ViewChoice{reachable[static_cast<size_t>(best)], information_gains(*problem.belief, {seen[static_cast<size_t>(best)]})[0]};
    }
    // One step: the best view without scoring those that cannot win.
    const BoundedChoice best = best_view_bounded(*problem.belief, seen, reachable, rule_, problem.settle_time, options_.relative_gap);
    return ViewChoice{reachable[static_cast<size_t>(best.view)], best.gain};
  }

 private:
  // The first view of the best two-view plan among the `lookahead_views`
  // best first views by the one-step score. The second view is scored by
  // its settled frame alone (its path starts elsewhere), its gain
  // conditioned on the first view's readings (conditional_information_gains)
  // on the same belief (no prediction between the two), its readings
  // counted as independent of earlier ones.
  int two_step(const PlanningProblem& problem, const std::vector<CandidateView>& reachable, const std::vector<sensing::Observation>& seen,
               const std::vector<sensing::Observation>& settled, const std::vector<double>& gains) const {
    const double s = problem.settle_time;
    const auto one_step = [&](size_t v) { return view_score(gains[v], reachable[v].travel_time + s, rule_); };
    std::vector<int> order(reachable.size());
    for (size_t v = 0; v < order.size(); ++v) order[v] = static_cast<int>(v);
    const size_t K = std::min(order.size(), static_cast<size_t>(options_.lookahead_views));
    std::partial_sort(order.begin(), order.begin() + static_cast<long>(K), order.end(), [&](int a, int b) {
      const double sa = one_step(static_cast<size_t>(a)), sb = one_step(static_cast<size_t>(b));
      return sa > sb || (sa == sb && a < b);
    });
    order.resize(K);
    std::vector<sensing::Observation> firsts;
    for (int k : order) firsts.push_back(seen[static_cast<size_t>(k)]);
    const Eigen::MatrixXd G = conditional_information_gains(*problem.belief, firsts, settled);
    int best = order[0];
    double best_value = -1;
    for (size_t k = 0; k < K; ++k) {
      const size_t f = static_cast<size_t>(order[k]);
      const std::vector<std::optional<double>> t2 = problem.travel_between(reachable[f].X_WC, reachable);
      if (t2.size() != reachable.size())
        throw InputError("lookahead: travel_between gave " + std::to_string(t2.size()) + " times for " + std::to_string(reachable.size()) + " views");
      for (size_t j = 0; j < reachable.size(); ++j) {
        if (!t2[j]) continue;
        const double total = gains[f] + G(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(j));
        const double value = view_score(total, reachable[f].travel_time + s + *t2[j] + s, rule_);
        if (value > best_value) best_value = value, best = order[k];
      }
    }
    return best;
  }

  ViewOptions options_;
  Rule rule_;
};

}  // namespace

std::unique_ptr<Policy> make_max_information(const ViewOptions& options) {
  return std::make_unique<InformationPolicy>(options, Rule::kMaxInformation);
}
std::unique_ptr<Policy> make_information_rate(const ViewOptions& options) {
  return std::make_unique<InformationPolicy>(options, Rule::kInformationRate);
}
std::unique_ptr<Policy> make_error_rate(const ViewOptions& options) {
  return std::make_unique<InformationPolicy>(options, Rule::kErrorRate);
}

}  // namespace fieldsense::planning::policies
