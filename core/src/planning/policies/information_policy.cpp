// max_information and information_rate: every reachable view of the spread
// candidate set scored by its exact information gain on the belief (in
// parallel), the best by gain or by gain per second of travel and settle. A
// view's observation includes the frames its path captures, when the
// problem says which; with persistent reading errors each reading counts by
// the time since its point's previous one.
#include "policies.h"

namespace fieldsense::planning::policies {
namespace {

class InformationPolicy final : public Policy {
 public:
  InformationPolicy(const ViewOptions& options, Rule rule) : options_(options), rule_(rule) {}
  std::string name() const override { return to_string(rule_); }

  std::optional<ViewChoice> choose(const PlanningProblem& problem) override {
    const std::vector<CandidateView> reachable = filter_views(spread_candidates(problem, options_), problem.reach);
    if (reachable.empty()) return std::nullopt;
    std::vector<sensing::Observation> seen;
    seen.reserve(reachable.size());
    for (const auto& v : reachable) {
      std::vector<sensing::Observation> parts;
      std::vector<double> times;
      if (problem.on_the_way)
        for (const PathFrame& f : problem.on_the_way(v.X_WC)) parts.push_back(problem.observe(f.X_WC)), times.push_back(problem.now + f.offset);
      parts.push_back(problem.observe(v.X_WC));
      times.push_back(problem.now + v.travel_time + problem.settle_time);
      seen.push_back(sensing::combine(parts, times, problem.measured_at, problem.noise));
    }
    const std::vector<double> gains = information_gains(*problem.belief, seen);
    const int best = best_view(gains, reachable, rule_, problem.settle_time);
    return ViewChoice{reachable[static_cast<size_t>(best)], gains[static_cast<size_t>(best)]};
  }

 private:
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

}  // namespace fieldsense::planning::policies
