// fieldsense.planning: candidate views, information gains of many views at
// once (OpenMP, the GIL released), the paper's target rules and the
// policies behind run.policy.
#include <random>

#include "common.h"
#include "fieldsense/planning/planner.h"
#include "fieldsense/planning/policy.h"

namespace fieldsense::python {

using namespace planning;

namespace {

// A policy with the generator its `random` rule draws from.
struct PythonPolicy {
  std::unique_ptr<Policy> policy;
  std::mt19937_64 rng;
};

}  // namespace

void bind_planning(py::module_& m) {
  py::class_<CandidateView>(m, "CandidateView", "A camera pose X_WC (4 × 4), the point it aims at (-1: sampled) and its travel time, s.")
      .def(py::init([](const Eigen::Matrix4d& X_WC, int target, double travel_time) {
             return CandidateView{to_pose(X_WC, "CandidateView: X_WC"), target, travel_time};
           }),
           py::arg("X_WC"), py::arg("target") = -1, py::arg("travel_time") = 0.0)
      .def_property_readonly("X_WC", [](const CandidateView& v) { return from_pose(v.X_WC); })
      .def_readonly("target", &CandidateView::target)
      .def_readonly("travel_time", &CandidateView::travel_time);

  m.def("paper_view", &paper_view, py::arg("p_WT"), py::arg("center"), py::arg("standoff") = 0.4, py::arg("up_W") = Eigen::Vector3d::UnitZ(),
        "The paper's view of a point (Algorithm 3): back through it towards the centre, at the stand-off.");
  m.def("sphere_views", &sphere_views, py::arg("center"), py::arg("radius"), py::arg("count"), py::arg("hemisphere") = true,
        py::arg("up_W") = Eigen::Vector3d::UnitZ(), "Views on a Fibonacci sphere (or upper hemisphere) looking at the centre.");

  m.def("information_gains", &information_gains, py::arg("belief"), py::arg("views"), py::call_guard<py::gil_scoped_release>(),
        "½ log det(I + V^{-1/2} C P Cᵀ V^{-1/2}) of each view (nats), from one covariance block over their union, in parallel.");
  m.def("error_reductions", &error_reductions, py::arg("belief"), py::arg("views"), py::call_guard<py::gil_scoped_release>(),
        "Σ (σ_i − σ_i|v) of each view over the union U of the views' points (K): the drop of the summed marginal standard "
        "deviations its readings give, exact, in parallel (error_rate's score).");
  m.def(
      "best_view_bounded",
      [](const filter::Filter& belief, const std::vector<sensing::Observation>& views, const std::vector<CandidateView>& candidates,
         const std::string& rule, double settle_time, double relative_gap) {
        BoundedChoice c;
        {
          py::gil_scoped_release release;
          c = best_view_bounded(belief, views, candidates, parse_rule(rule), settle_time, relative_gap);
        }
        py::dict d;
        d["view"] = c.view;
        d["gain"] = c.gain;
        d["scored"] = c.scored;
        d["completed"] = c.completed;
        d["columns"] = c.columns;
        return d;
      },
      py::arg("belief"), py::arg("views"), py::arg("candidates"), py::arg("rule") = "max_information", py::arg("settle_time") = 0.5,
      py::arg("relative_gap") = 0.0,
      "The best view by max_information or information_rate without scoring those that cannot win (relative_gap g > 0: "
      "by more than a factor 1 + g): "
      "{view, gain, scored, completed, columns} (view -1 if there are none).");
  m.def(
      "greedy_batch",
      [](const filter::Filter& belief, const std::vector<sensing::Observation>& views, int count) {
        BatchSelection s;
        {
          py::gil_scoped_release release;
          s = greedy_batch(belief, views, count);
        }
        return py::make_tuple(s.views, s.gains);
      },
      py::arg("belief"), py::arg("views"), py::arg("count"), "Up to count views chosen greedily by conditional gain: (views, gains).");
  m.def(
      "paper_target",
      [](const filter::Filter& belief, const std::string& rule, const std::vector<int>& eligible) { return paper_target(belief, parse_rule(rule), eligible); },
      py::arg("belief"), py::arg("rule"), py::arg("eligible") = std::vector<int>{},
      "The state index the paper's rule picks: max_value (hottest mean) or max_uncertainty (largest variance).");
  m.def("policy_names", &policy_names, "The run.policy names.");

  py::class_<PythonPolicy>(m, "Policy", "A policy of run.policy: choose(...) returns the next view, or None.")
      .def(py::init([](const std::string& name, int seed, const py::kwargs& kw) {
             return PythonPolicy{make_policy(name, options_from<ViewOptions>(kw, "planning")), std::mt19937_64(static_cast<uint64_t>(seed))};
           }),
           py::arg("name"), py::arg("seed") = 1, "Keyword arguments: the config's planning.* keys (standoff, targets, sphere_views, ...).")
      .def_property_readonly("name", [](const PythonPolicy& p) { return p.policy->name(); })
      .def(
          "choose",
          [](PythonPolicy& p, const filter::Filter& belief, const geometry::Vertices& positions, std::vector<int> eligible,
             const Eigen::Vector3d& center, std::optional<Eigen::Matrix4d> current_view,
             std::function<std::optional<double>(const Eigen::Matrix4d&)> reach,
             std::function<sensing::Observation(const Eigen::Matrix4d&)> observe, double settle_time) -> py::object {
            PlanningProblem problem;
            problem.belief = &belief;
            problem.positions = &positions;
            problem.eligible = std::move(eligible);
            problem.center = center;
            if (current_view) problem.current_view = to_pose(*current_view, "Policy.choose: current_view");
            problem.reach = [reach](const Eigen::Isometry3d& X) { return reach(from_pose(X)); };
            problem.observe = [observe](const Eigen::Isometry3d& X) { return observe(from_pose(X)); };
            problem.settle_time = settle_time;
            problem.rng = &p.rng;
            const std::optional<ViewChoice> c = p.policy->choose(problem);
            if (!c) return py::none();
            return py::make_tuple(c->view, c->predicted_gain);
          },
          py::arg("belief"), py::arg("positions"), py::arg("eligible"), py::arg("center"), py::arg("current_view"), py::arg("reach"),
          py::arg("observe"), py::arg("settle_time") = 0.5,
          "The next view for a belief predicted to the camera's arrival: positions (n, 3) of the state's points, eligible\n"
          "exterior indices, the part's centre, the current pose (or None), reach(X_WC) → travel time s or None,\n"
          "observe(X_WC) → Observation. Returns (CandidateView, predicted gain) or None.");
}

}  // namespace fieldsense::python
