// fieldsense.model: the heat models over control points. A step from t0 to
// t1 says what changed in the state (leaving, entering, reset points) and
// carries the implicit-step matrix M, the noise W and the nonlinear mean;
// apply_step hands it to a filter.
#include "common.h"
#include "fieldsense/estimator.h"
#include "fieldsense/geometry/mesh_part.h"
#include "fieldsense/model/heat_model.h"

namespace fieldsense::python {

using namespace model;

void bind_model(py::module_& m) {
  py::class_<ModelStep>(m, "ModelStep", "One model step: what left and entered the state, and the prediction's M, W and mean.")
      .def_readonly("t0", &ModelStep::t0)
      .def_readonly("t1", &ModelStep::t1)
      .def_readonly("leaving", &ModelStep::leaving, "Indices into the previous state, ascending.")
      .def_readonly("entering", &ModelStep::entering, "Global point ids appended after the survivors.")
      .def_readonly("entering_mean", &ModelStep::entering_mean, "K")
      .def_readonly("entering_var", &ModelStep::entering_var, "K²")
      .def_readonly("reset", &ModelStep::reset, "State indices put back to their deposition prior.")
      .def_readonly("reset_mean", &ModelStep::reset_mean)
      .def_readonly("reset_var", &ModelStep::reset_var)
      .def_readonly("mean", &ModelStep::mean, "The mean at t1 through the nonlinear model (CVODE), new state order, K.")
      .def_readonly("M", &ModelStep::M, "The implicit-step matrix, M x(t1) = x(t0) + w + dt·b (scipy.sparse.csc_matrix).")
      .def_readonly("W", &ModelStep::W, "The diagonal process noise, K².")
      .def_property_readonly("cvode", [](const ModelStep& s) {
        py::dict d;
        d["steps"] = s.cvode.steps;
        d["rhs_evals"] = s.cvode.rhs_evals;
        d["jac_evals"] = s.cvode.jac_evals;
        d["newton_iters"] = s.cvode.newton_iters;
        d["linear_setups"] = s.cvode.linear_setups;
        d["error_test_fails"] = s.cvode.error_test_fails;
        d["restarts"] = s.cvode.restarts;
        return d;
      }, "CVODE's work in this step.");

  py::class_<HeatModel>(m, "HeatModel", "A heat model over control points (the deposition model or the mesh model).")
      .def_property_readonly("num_points", &HeatModel::num_points, "Every control point of the part.")
      .def_property_readonly("active", &HeatModel::active, "Global ids of the points in the state, in state order.")
      .def("step", &HeatModel::step, py::arg("t0"), py::arg("t1"), py::arg("mean"), py::call_guard<py::gil_scoped_release>(),
           "Advances from t0 to t1 from the state's mean at t0 (K, state order).")
      .def_property_readonly("parameters", [](const HeatModel& h) {
        py::list l;
        for (const auto& p : h.parameters()) {
          py::dict d;
          d["name"] = p.name, d["unit"] = p.unit, d["prior_mean"] = p.prior_mean, d["prior_std"] = p.prior_std;
          l.append(d);
        }
        return l;
      }, "The parameters the model can estimate (names, units, priors).")
      .def("set_parameters", &HeatModel::set_parameters, py::arg("theta"));

  py::class_<DepositionHeatModel, HeatModel>(m, "DepositionHeatModel",
                                             "The heat equation on the AM part's control points following the deposition, "
                                             "the newest active_layers layers in the state.")
      .def(py::init([](std::shared_ptr<geometry::AmPart> part, const py::kwargs& kw) {
             return std::make_unique<DepositionHeatModel>(std::move(part), options_from<HeatModelOptions>(kw, "model"));
           }),
           py::arg("part"), "Keyword arguments: the config's model.* keys (material and cvode as dicts), docs/config.md.")
      .def_property_readonly("deposition_temperature", &DepositionHeatModel::deposition_temperature)
      .def_property_readonly("heat_input_efficiency", &DepositionHeatModel::heat_input_efficiency)
      .def_property_readonly("top_layer", &DepositionHeatModel::top_layer)
      .def_property_readonly("options", [](const DepositionHeatModel& d) { return options_dict(d.options()); });
  m.def("heat_model_defaults", [] { return options_dict(HeatModelOptions{}); }, "The model.* keys of the deposition model and their defaults.");

  py::class_<MeshHeatModel, HeatModel>(m, "MeshHeatModel", "The heat equation on a mesh part's surface and interior points "
                                                          "(built from a scenario: fieldsense.runner.Scenario.make_model).")
      .def("region", &MeshHeatModel::region, py::arg("t"), "The points within active_radius of the spot's path around t.")
      .def_property_readonly("absorbed_fraction", &MeshHeatModel::absorbed_fraction);

  m.def(
      "apply_step",
      [](filter::Filter& belief, const ModelStep& step) { apply_step(belief, step); }, py::arg("belief"), py::arg("step"),
      py::call_guard<py::gil_scoped_release>(),
      "Marginalizes the leaving points, appends the entering ones, resets the laid ones, predicts through M.");
}

}  // namespace fieldsense::python
