// random: a reachable view of the spread candidate set, uniformly at random
// (the problem's generator).
#include "fieldsense/error.h"
#include "policies.h"

namespace fieldsense::planning::policies {
namespace {

class RandomPolicy final : public Policy {
 public:
  explicit RandomPolicy(const ViewOptions& options) : options_(options) {}
  std::string name() const override { return "random"; }

  std::optional<ViewChoice> choose(const PlanningProblem& problem) override {
    if (!problem.rng) throw InputError("policy random: the planning problem has no random generator");
    const std::vector<CandidateView> reachable = filter_views(spread_candidates(problem, options_), problem.reach);
    if (reachable.empty()) return std::nullopt;
    const int k = std::uniform_int_distribution<int>(0, static_cast<int>(reachable.size()) - 1)(*problem.rng);
    return ViewChoice{reachable[static_cast<size_t>(k)]};
  }

 private:
  ViewOptions options_;
};

}  // namespace

std::unique_ptr<Policy> make_random(const ViewOptions& options) { return std::make_unique<RandomPolicy>(options); }

}  // namespace fieldsense::planning::policies
