// The estimator's one step: what a runner does with a model step and a
// filter (paper Algorithm 1, lines 5–6). Either filter, any HeatModel.
#pragma once

#include "fieldsense/filter/filter.h"
#include "fieldsense/filter/noise_adaptation.h"
#include "fieldsense/filter/parameter_filter.h"
#include "fieldsense/model/heat_model.h"

namespace fieldsense {

/// Applies a model step to the belief in the order ModelStep documents:
/// marginalize the leaving points, append the entering ones with their
/// priors, reset the points laid in the step to theirs, then predict
/// through M to the model's mean with the noise `step_noise` gives.
void apply_step(filter::Filter& belief, const model::ModelStep& step, const filter::NoiseAdaptation* adaptation = nullptr);
/// The same with the model's estimated parameters in the belief: the
/// step's sensitivities carry the state's dependence on them.
void apply_step(filter::ParameterFilter& belief, const model::ModelStep& step, const filter::NoiseAdaptation* adaptation = nullptr);
/// The step's process noise: W, or with an adaptation each of its
/// components scaled by its learned α (W scaled by the first α when the
/// model gives no components).
Eigen::VectorXd step_noise(const model::ModelStep& step, const filter::NoiseAdaptation* adaptation);

}  // namespace fieldsense
