#include "fieldsense/planning/policy.h"

#include <algorithm>
#include <utility>

#include "fieldsense/error.h"
#include "policies/policies.h"

namespace fieldsense::planning {

namespace {

using Factory = std::unique_ptr<Policy> (*)(const ViewOptions&);

// The registry: a policy's name and its factory.
const std::vector<std::pair<std::string, Factory>>& registry() {
  static const std::vector<std::pair<std::string, Factory>> r = {
#define FIELDSENSE_POLICY(name) {#name, policies::make_##name},
#include "policies/policy_list.h"
#undef FIELDSENSE_POLICY
  };
  return r;
}

}  // namespace

void ViewOptions::validate() const {
  check_fields("planning", *this);
  if (ranked_targets < 1) throw InputError("ranked_targets = " + std::to_string(ranked_targets) + ": must be ≥ 1");
  if (fixed_view >= fixed_search)
    throw InputError("planning.fixed_view = " + std::to_string(fixed_view) + ": must be < planning.fixed_search = " +
                     std::to_string(fixed_search) + " (the views are numbered from 0), or −1 for the first reachable one");
}

void Policy::restore(const std::vector<double>& state) {
  if (!state.empty())
    throw InputError("policy " + name() + ": keeps no state, the checkpoint holds " + std::to_string(state.size()) + " numbers");
}

std::unique_ptr<Policy> make_policy(const std::string& name, const ViewOptions& options) {
  options.validate();
  for (const auto& [n, make] : registry())
    if (n == name) return make(options);
  std::string choices;
  for (const std::string& n : policy_names()) choices += (choices.empty() ? "" : ", ") + n;
  throw InputError("policy = " + name + ": must be one of " + choices);
}

const std::vector<std::string>& policy_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const auto& e : registry()) v.push_back(e.first);
    return v;
  }();
  return names;
}

std::optional<CandidateView> target_view(const PlanningProblem& problem, int k, double standoff) {
  const Eigen::Vector3d p = problem.positions->row(k).transpose();
  if (!((p - problem.center).norm() > 0)) return std::nullopt;
  CandidateView v = paper_view(p, problem.center, standoff);
  v.target = k;
  return v;
}

std::vector<CandidateView> spread_candidates(const PlanningProblem& problem, const ViewOptions& options) {
  std::vector<CandidateView> views;
  const size_t stride = std::max<size_t>(1, problem.eligible.size() / static_cast<size_t>(std::max(1, options.targets)));
  for (size_t r = 0; r < problem.eligible.size(); r += stride)
    if (const auto v = target_view(problem, problem.eligible[r], options.standoff)) views.push_back(*v);
  if (options.sphere_views > 0)
    for (const auto& v : sphere_views(problem.center, options.standoff, options.sphere_views, true)) views.push_back(v);
  if (problem.current_view) views.push_back({*problem.current_view, -1, 0});
  return views;
}

}  // namespace fieldsense::planning
