#include "fieldsense/model/process_model.h"

#include <cmath>
#include <string>

#include "fieldsense/error.h"

namespace fieldsense::model {

void HeatModel::set_parameters(const Eigen::VectorXd& theta) {
  if (theta.size() != static_cast<Eigen::Index>(parameters().size()))
    throw InputError("HeatModel::set_parameters: " + std::to_string(theta.size()) + " values for " +
                     std::to_string(parameters().size()) + " parameters");
}

const Eigen::VectorXd& ModelCheckpoint::value(const std::string& model, const std::string& name, Eigen::Index size) const {
  const auto it = values.find(name);
  if (it == values.end()) throw InputError(model + ": the checkpoint has no value '" + name + "'");
  if (size >= 0 && it->second.size() != size)
    throw InputError(model + ": the checkpoint's '" + name + "' has " + std::to_string(it->second.size()) + " entries, this model " +
                     std::to_string(size));
  return it->second;
}

long ModelCheckpoint::counter(const std::string& model, const std::string& name, long lo, long hi) const {
  const double v = value(model, name, 1)[0];
  if (!(std::isfinite(v) && v == std::floor(v) && v >= static_cast<double>(lo) && v <= static_cast<double>(hi)))
    throw InputError(model + ": the checkpoint's '" + name + "' = " + std::to_string(v) + ": expected an integer in [" +
                     std::to_string(lo) + ", " + std::to_string(hi) + "] for this part");
  return static_cast<long>(v);
}

}  // namespace fieldsense::model
