#include "fieldsense/estimator.h"

namespace fieldsense {

Eigen::VectorXd step_noise(const model::ModelStep& s, const filter::NoiseAdaptation* adaptation) {
  if (!adaptation) return s.W;
  if (s.W_components.size() > 0) return adaptation->noise(s.W_components);
  return adaptation->scale(0) * s.W;
}

void apply_step(filter::Filter& belief, const model::ModelStep& s, const filter::NoiseAdaptation* adaptation) {
  belief.remove_variables(s.leaving);
  if (!s.entering.empty()) belief.add_variables(s.entering_mean, s.entering_var);
  if (!s.reset.empty()) belief.reset_variables(s.reset, s.reset_mean, s.reset_var);
  if (belief.size() > 0) belief.predict(s.M, step_noise(s, adaptation), s.mean);
}

void apply_step(filter::ParameterFilter& belief, const model::ModelStep& s, const filter::NoiseAdaptation* adaptation) {
  belief.remove_variables(s.leaving);
  if (!s.entering.empty()) belief.add_variables(s.entering_mean, s.entering_var, s.entering_sensitivity);
  if (!s.reset.empty()) belief.reset_variables(s.reset, s.reset_mean, s.reset_var, s.reset_sensitivity);
  if (belief.size() > 0) belief.predict(s.M, step_noise(s, adaptation), s.mean, s.input_sensitivity);
}

}  // namespace fieldsense
