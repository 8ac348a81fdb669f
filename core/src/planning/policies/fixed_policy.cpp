// fixed: one static camera. At the first choice the hemisphere views around
// the part are tried in order and the first reachable one is kept (or the
// one `fixed_view` names); every later choice is that pose again (a capture
// each time the camera settles).
#include "fieldsense/error.h"
#include "policies.h"

namespace fieldsense::planning::policies {
namespace {

class FixedPolicy final : public Policy {
 public:
  explicit FixedPolicy(const ViewOptions& options) : options_(options) {}
  std::string name() const override { return "fixed"; }

  std::optional<ViewChoice> choose(const PlanningProblem& problem) override {
    if (!pose_) {
      const std::vector<CandidateView> views = sphere_views(problem.center, options_.standoff, options_.fixed_search, true);
      if (options_.fixed_view >= 0)
        pose_ = views[static_cast<size_t>(options_.fixed_view)].X_WC;
      else
        for (const auto& v : views)
          if (problem.reach(v.X_WC)) {
            pose_ = v.X_WC;
            break;
          }
    }
    if (!pose_) return std::nullopt;
    const std::vector<CandidateView> kept = filter_views({{*pose_, -1, 0}}, problem.reach);
    if (kept.empty()) return std::nullopt;
    return ViewChoice{kept[0]};
  }

  // The pose once chosen (16 numbers, column-major), else nothing.
  std::vector<double> state() const override {
    if (!pose_) return {};
    return std::vector<double>(pose_->matrix().data(), pose_->matrix().data() + 16);
  }
  void restore(const std::vector<double>& state) override {
    if (state.empty()) {
      pose_.reset();
      return;
    }
    if (state.size() != 16) throw InputError("policy fixed: the checkpoint's pose has " + std::to_string(state.size()) + " numbers, expected 16");
    pose_ = Eigen::Isometry3d(Eigen::Map<const Eigen::Matrix4d>(state.data()));
  }

 private:
  ViewOptions options_;
  std::optional<Eigen::Isometry3d> pose_;
};

}  // namespace

std::unique_ptr<Policy> make_fixed(const ViewOptions& options) { return std::make_unique<FixedPolicy>(options); }

}  // namespace fieldsense::planning::policies
