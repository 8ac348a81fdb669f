#include "fieldsense/estimator.h"

namespace fieldsense {

void apply_step(filter::Filter& belief, const model::ModelStep& s) {
  belief.remove_variables(s.leaving);
  if (!s.entering.empty()) belief.add_variables(s.entering_mean, s.entering_var);
  if (!s.reset.empty()) belief.reset_variables(s.reset, s.reset_mean, s.reset_var);
  if (belief.size() > 0) belief.predict(s.M, s.W, s.mean);
}

}  // namespace fieldsense
