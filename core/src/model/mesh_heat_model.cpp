#include "fieldsense/model/mesh_heat_model.h"

#include <cmath>
#include <numeric>
#include <string>

#include "fieldsense/error.h"

namespace fieldsense::model {
namespace {
void require(bool ok, const std::string& key, double v, const std::string& what) {
  if (!ok) throw InputError("model." + key + " = " + std::to_string(v) + ": must be " + what);
}
}  // namespace

void MeshHeatModelOptions::validate() const {
  material.validate();
  require(std::isfinite(dt) && dt > 0, "dt", dt, "> 0 (s)");
  require(std::isfinite(initial_temperature) && initial_temperature > 0, "initial_temperature",
          initial_temperature, "> 0 (K)");
  require(std::isfinite(initial_std) && initial_std > 0, "initial_std", initial_std, "> 0 (K)");
  require(std::isfinite(process_noise) && process_noise > 0, "process_noise", process_noise, "> 0 (K²/s)");
  require(std::isfinite(spot_noise) && spot_noise >= 0, "spot_noise", spot_noise, "≥ 0 (K²/s)");
  require(std::isfinite(spot_noise_radius) && spot_noise_radius > 0, "spot_noise_radius", spot_noise_radius,
          "> 0 (m)");
  require(absorbed_fraction >= 0 && absorbed_fraction <= 1, "absorbed_fraction", absorbed_fraction,
          "in [0, 1]");
  require(std::isfinite(spot_radius) && spot_radius > 0, "spot_radius", spot_radius, "> 0 (m)");
  cvode.validate();
}

MeshHeatModel::MeshHeatModel(std::shared_ptr<const geometry::MeshPart> part, geometry::ToolPath spot,
                             const MeshHeatModelOptions& options)
    : part_(std::move(part)), spot_(std::move(spot)), options_(options) {
  options_.validate();
  if (!part_ || part_->size() == 0) throw InputError("MeshHeatModel: the part has no control points");
  const geometry::MeshPart& p = *part_;
  const MaterialOptions& mat = options_.material;
  const int n = p.size();
  net_.resize(n);
  net_.ambient = mat.ambient_temperature;
  net_.convection = mat.convection;
  net_.emissivity = options_.radiation ? mat.emissivity : 0.0;
  for (int i = 0; i < n; ++i) {
    net_.capacity[i] = mat.density * mat.specific_heat * p.volume[i];
    net_.exposed_area[i] = p.area[i];
  }
  for (const geometry::GraphEdge& e : p.links) net_.links.push_back({e.i, e.j, mat.conductivity * e.factor});
}

ThermalNetwork MeshHeatModel::network(double ta, double tb) const {
  ThermalNetwork net = net_;
  net.source.setZero();
  const double tm = 0.5 * (ta + tb);
  const int seg = spot_.segment_at(tm);
  if (seg < 0 || options_.absorbed_fraction <= 0) return net;
  const geometry::PathSegment& s = spot_.segments[static_cast<size_t>(seg)];
  if (tm < s.t_start || tm > s.t_end || !(s.power > 0)) return net;
  // The absorbed power over the surface points within 2.5 radii of the
  // spot, Gaussian in distance.
  const Eigen::Vector3d spot = spot_.position(tm);
  const double r2 = options_.spot_radius * options_.spot_radius;
  double total = 0;
  for (int i = 0; i < part_->num_surface; ++i) {
    const double d2 = (part_->points.p_WP.row(i).transpose() - spot).squaredNorm();
    if (d2 > 6.25 * r2) continue;
    net.source[i] = std::exp(-d2 / r2);
    total += net.source[i];
  }
  if (total > 0) net.source *= options_.absorbed_fraction * s.power / total;
  return net;
}

ModelStep MeshHeatModel::step(double t0, double t1, const Eigen::VectorXd& mean) {
  if (!(t1 > t0))
    throw InputError("MeshHeatModel::step: t1 = " + std::to_string(t1) +
                     " must exceed t0 = " + std::to_string(t0));
  const int n = part_->size();
  ModelStep st;
  st.t0 = t0, st.t1 = t1;
  Eigen::VectorXd x0;
  if (active_.empty()) {
    if (mean.size() != 0)
      throw InputError("MeshHeatModel::step: the first step takes an empty mean, got " +
                       std::to_string(mean.size()));
    active_.resize(static_cast<size_t>(n));
    std::iota(active_.begin(), active_.end(), 0);
    st.entering = active_;
    st.entering_mean = Eigen::VectorXd::Constant(n, options_.initial_temperature);
    st.entering_var = Eigen::VectorXd::Constant(n, options_.initial_std * options_.initial_std);
    x0 = st.entering_mean;
  } else {
    if (mean.size() != n)
      throw InputError("MeshHeatModel::step: mean has " + std::to_string(mean.size()) +
                       " entries, the state " + std::to_string(n));
    x0 = mean;
  }
  const double dt = t1 - t0;
  // The integrator reads net_ through a reference: its values (the source)
  // change per step, its links never.
  net_ = network(t0, t1);
  st.M = implicit_step_matrix(net_.jacobian(x0), dt);
  st.W = Eigen::VectorXd::Constant(n, options_.process_noise * dt);
  if (options_.spot_noise > 0 && spot_.segment_at(t0) >= 0) {
    const Eigen::Vector3d spot = spot_.position(t0);
    const double r2 = options_.spot_noise_radius * options_.spot_noise_radius;
    for (int i = 0; i < n; ++i)
      st.W[i] += options_.spot_noise * dt *
                 std::exp(-(part_->points.p_WP.row(i).transpose() - spot).squaredNorm() / r2);
  }
  if (!integrator_) integrator_ = std::make_unique<NetworkIntegrator>(net_, options_.cvode);
  const CvodeStats before = integrator_->stats();
  st.mean = x0;
  integrator_->integrate(st.mean, t0, t1);
  st.cvode = integrator_->stats();
  st.cvode -= before;
  return st;
}

void MeshHeatModel::restore(const Checkpoint& c) {
  const int n = part_->size();
  if (!c.active.empty() && static_cast<int>(c.active.size()) != n)
    throw InputError("MeshHeatModel::restore: the checkpoint has " + std::to_string(c.active.size()) +
                     " points in the state, the part " + std::to_string(n));
  for (size_t k = 0; k < c.active.size(); ++k)
    if (c.active[k] != static_cast<int>(k))
      throw InputError("MeshHeatModel::restore: the checkpoint's state is not this part's points in order");
  active_ = c.active;
  integrator_.reset();
}

}  // namespace fieldsense::model
