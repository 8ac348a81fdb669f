// max_value and max_uncertainty, the paper's rules (Algorithm 3): the
// exterior point with the highest mean or marginal variance, seen by the
// paper's view of it; when that view is out of reach, the next-best point's
// (up to `ranked_targets` points).
#include "policies.h"

namespace fieldsense::planning::policies {
namespace {

class PaperRulePolicy final : public Policy {
 public:
  PaperRulePolicy(const ViewOptions& options, Rule rule) : options_(options), rule_(rule) {}
  std::string name() const override { return to_string(rule_); }

  std::optional<ViewChoice> choose(const PlanningProblem& problem) override {
    std::vector<CandidateView> views;
    for (int k : paper_targets(*problem.belief, rule_, problem.eligible, static_cast<size_t>(options_.ranked_targets)))
      if (const auto v = target_view(problem, k, options_.standoff)) views.push_back(*v);
    const std::vector<CandidateView> first = filter_views(views, problem.reach, {}, 1);
    if (first.empty()) return std::nullopt;
    return ViewChoice{first[0]};
  }

 private:
  ViewOptions options_;
  Rule rule_;
};

}  // namespace

std::unique_ptr<Policy> make_max_value(const ViewOptions& options) {
  return std::make_unique<PaperRulePolicy>(options, Rule::kMaxValue);
}
std::unique_ptr<Policy> make_max_uncertainty(const ViewOptions& options) {
  return std::make_unique<PaperRulePolicy>(options, Rule::kMaxUncertainty);
}

}  // namespace fieldsense::planning::policies
