// The estimator's one step: what a runner does with a model step and a
// filter (paper Algorithm 1, lines 5–6). Either filter, any HeatModel.
#pragma once

#include "fieldsense/filter/filter.h"
#include "fieldsense/model/heat_model.h"

namespace fieldsense {

/// Applies a model step to the belief in the order ModelStep documents:
/// marginalize the leaving points, append the entering ones with their
/// priors, reset the points laid in the step to theirs, then predict
/// through M with noise W to the model's mean.
void apply_step(filter::Filter& belief, const model::ModelStep& step);

}  // namespace fieldsense
