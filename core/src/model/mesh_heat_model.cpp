#include "fieldsense/model/mesh_heat_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "fieldsense/error.h"
#include "spot.h"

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
  require(absorbed_fraction_std >= 0 && absorbed_fraction_std <= 10, "heat_input_efficiency_std", absorbed_fraction_std, "in [0, 10]");
  require(std::isfinite(spot_radius) && spot_radius > 0, "spot_radius", spot_radius, "> 0 (m)");
  require(std::isfinite(active_radius) && (active_radius == 0 || active_radius >= 2.5 * spot_radius),
          "active_radius", active_radius,
          "0 (every point) or ≥ 2.5 × the heat input's radius (" + std::to_string(2.5 * spot_radius) +
              " m: the points the spot heats)");
  require(std::isfinite(active_hold) && active_hold >= 0, "active_hold", active_hold, "≥ 0 (s)");
  require(std::isfinite(active_update) && active_update > 0, "active_update", active_update, "> 0 (s)");
  cvode.validate();
}

MeshHeatModel::MeshHeatModel(std::shared_ptr<const geometry::MeshPart> part, geometry::ToolPath spot,
                             const MeshHeatModelOptions& options)
    : part_(std::move(part)), spot_(std::move(spot)), options_(options) {
  options_.validate();
  absorbed_ = options_.absorbed_fraction;
  if (!part_ || part_->size() == 0) throw InputError("MeshHeatModel: the part has no control points");
  const geometry::MeshPart& p = *part_;
  const MaterialOptions& mat = options_.material;
  const int n = p.size();
  full_.ambient = mat.ambient_temperature;
  full_.resize(n);
  full_.convection = mat.convection;
  full_.emissivity = options_.radiation ? mat.emissivity : 0.0;
  for (int i = 0; i < n; ++i) {
    full_.capacity[i] = mat.density * mat.specific_heat * p.volume[i];
    full_.exposed_area[i] = p.area[i];
  }
  for (const geometry::GraphEdge& e : p.links) full_.links.push_back({e.i, e.j, mat.conductivity * e.factor});
  if (options_.active_radius > 0) {
    index_ = std::make_shared<const geometry::PointIndex>(p.points.p_WP);
    boundary_T_ = Eigen::VectorXd::Constant(n, options_.initial_temperature);
  }
}

namespace {
// The absorbed power per point over [ta, tb] (its midpoint): the surface
// points within 2.5 radii of the spot, Gaussian in distance.
Eigen::VectorXd spot_source(const geometry::MeshPart& part, const geometry::ToolPath& spot,
                            const MeshHeatModelOptions& o, double absorbed, double ta, double tb) {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(part.size());
  const double tm = 0.5 * (ta + tb);
  const int seg = spot.segment_at(tm);
  if (seg < 0 || absorbed == 0) return q;
  const geometry::PathSegment& s = spot.segments[static_cast<size_t>(seg)];
  if (tm < s.t_start || tm > s.t_end || !(s.power > 0)) return q;
  for (const auto& [i, w] :
       detail::gaussian_spot(part.points.p_WP, part.num_surface, [](int) { return true; }, spot.position(tm), o.spot_radius, absorbed * s.power))
    q[i] = w;
  return q;
}

long epoch_of(double t, double update) { return static_cast<long>(std::floor(t / update + 1e-9)); }
}  // namespace

std::vector<ModelParameter> MeshHeatModel::parameters() const {
  if (!(options_.absorbed_fraction_std > 0)) return {};
  return {{"model.heat_input_efficiency", "", options_.absorbed_fraction, options_.absorbed_fraction_std}};
}

void MeshHeatModel::set_parameters(const Eigen::VectorXd& theta) {
  HeatModel::set_parameters(theta);
  if (!theta.allFinite()) throw InputError("MeshHeatModel::set_parameters: a non-finite value");
  if (theta.size() > 0) absorbed_ = theta[0];
}

ThermalNetwork MeshHeatModel::network(double ta, double tb) const {
  ThermalNetwork net = full_;
  net.source = spot_source(*part_, spot_, options_, absorbed_, ta, tb);
  return net;
}

std::vector<int> MeshHeatModel::region(double t) const {
  const int n = part_->size();
  std::vector<int> ids;
  if (!(options_.active_radius > 0)) {
    ids.resize(static_cast<size_t>(n));
    std::iota(ids.begin(), ids.end(), 0);
    return ids;
  }
  // The window of the update at t: back active_hold, ahead to the next
  // update's first step's end.
  const double U = options_.active_update, R = options_.active_radius;
  const long e = epoch_of(t, U);
  const double a = static_cast<double>(e) * U - options_.active_hold, b = static_cast<double>(e + 1) * U + options_.dt;
  std::vector<char> in(static_cast<size_t>(n), 0);
  for (const geometry::PathSegment& s : spot_.segments) {
    if (!(s.power > 0) || s.t_end < a || s.t_start > b || !(s.t_end > s.t_start)) continue;
    // The segment's part inside the window, sampled every R/4; candidates
    // within R + R/8 of a sample, kept when within R of the piece itself.
    const double ta = std::max(a, s.t_start), tb = std::min(b, s.t_end);
    const Eigen::Vector3d v = (s.p_end - s.p_start) / (s.t_end - s.t_start);
    const Eigen::Vector3d p0 = s.p_start + v * (ta - s.t_start), p1 = s.p_start + v * (tb - s.t_start);
    const Eigen::Vector3d d = p1 - p0;
    const double len = d.norm();
    const int samples = 1 + static_cast<int>(std::ceil(len / (0.25 * R)));
    for (int k = 0; k <= samples; ++k) {
      const Eigen::Vector3d c = p0 + d * (static_cast<double>(k) / samples);
      for (int i : index_->within(c, 1.125 * R)) {
        if (in[static_cast<size_t>(i)]) continue;
        const Eigen::Vector3d x = part_->points.p_WP.row(i).transpose();
        const double u = len > 0 ? std::clamp((x - p0).dot(d) / (len * len), 0.0, 1.0) : 0.0;
        if ((x - (p0 + u * d)).squaredNorm() <= R * R) in[static_cast<size_t>(i)] = 1;
      }
    }
  }
  for (int i = 0; i < n; ++i)
    if (in[static_cast<size_t>(i)]) ids.push_back(i);
  return ids;
}

void MeshHeatModel::build_state_network() {
  const int n = part_->size(), m = static_cast<int>(active_.size());
  std::vector<int> at(static_cast<size_t>(n), -1);
  for (int k = 0; k < m; ++k) at[static_cast<size_t>(active_[static_cast<size_t>(k)])] = k;
  net_ = ThermalNetwork();
  net_.ambient = full_.ambient;
  net_.resize(m);
  net_.convection = full_.convection;
  net_.emissivity = full_.emissivity;
  Eigen::VectorXd fixed_heat = Eigen::VectorXd::Zero(m);  // Σ G·T over the couplings to fixed temperatures
  for (int k = 0; k < m; ++k) {
    const int g = active_[static_cast<size_t>(k)];
    net_.capacity[k] = full_.capacity[g];
    net_.exposed_area[k] = full_.exposed_area[g];
    net_.fixed_G[k] = full_.fixed_G[g];
    fixed_heat[k] = full_.fixed_G[g] * full_.fixed_T[g];
  }
  for (const ThermalNetwork::Link& l : full_.links) {
    const int ki = at[static_cast<size_t>(l.i)], kj = at[static_cast<size_t>(l.j)];
    if (ki >= 0 && kj >= 0) {
      net_.links.push_back({std::min(ki, kj), std::max(ki, kj), l.G});
    } else if (ki >= 0 || kj >= 0) {  // to a point outside the state: its last estimate, fixed
      const int k = ki >= 0 ? ki : kj, other = ki >= 0 ? l.j : l.i;
      net_.fixed_G[k] += l.G;
      fixed_heat[k] += l.G * boundary_T_[other];
    }
  }
  for (int k = 0; k < m; ++k)
    net_.fixed_T[k] = net_.fixed_G[k] > 0 ? fixed_heat[k] / net_.fixed_G[k] : full_.ambient;
}

ModelStep MeshHeatModel::step(double t0, double t1, const Eigen::VectorXd& mean) {
  if (!(t1 > t0))
    throw InputError("MeshHeatModel::step: t1 = " + std::to_string(t1) +
                     " must exceed t0 = " + std::to_string(t0));
  if (mean.size() != static_cast<Eigen::Index>(active_.size()))
    throw InputError("MeshHeatModel::step: mean has " + std::to_string(mean.size()) + " entries, the state " +
                     std::to_string(active_.size()));
  const bool regional = options_.active_radius > 0;
  ModelStep st;
  st.t0 = t0, st.t1 = t1;
  Eigen::VectorXd x0 = mean;
  const long e = regional ? epoch_of(t0, options_.active_update) : 0;
  if (epoch_ < 0 || e != epoch_) {
    // The state's update: points that leave keep their last estimate (the
    // fixed temperature their neighbours in the state couple to), points
    // that enter start from theirs.
    const std::vector<int> next = region(t0);
    std::vector<char> keep(static_cast<size_t>(part_->size()), 0), was(keep.size(), 0);
    for (int g : next) keep[static_cast<size_t>(g)] = 1;
    std::vector<int> survivors;
    Eigen::VectorXd x(static_cast<Eigen::Index>(next.size()));
    Eigen::Index m = 0;
    for (size_t k = 0; k < active_.size(); ++k) {
      const int g = active_[k];
      was[static_cast<size_t>(g)] = 1;
      if (keep[static_cast<size_t>(g)]) {
        survivors.push_back(g);
        x[m++] = mean[static_cast<Eigen::Index>(k)];
      } else {
        st.leaving.push_back(static_cast<int>(k));
        boundary_T_[g] = mean[static_cast<Eigen::Index>(k)];
      }
    }
    for (int g : next)
      if (!was[static_cast<size_t>(g)]) st.entering.push_back(g);
    const auto ne = static_cast<Eigen::Index>(st.entering.size());
    st.entering_mean.resize(ne);
    for (Eigen::Index k = 0; k < ne; ++k)
      st.entering_mean[k] = regional ? boundary_T_[st.entering[static_cast<size_t>(k)]] : options_.initial_temperature;
    st.entering_var = Eigen::VectorXd::Constant(ne, options_.initial_std * options_.initial_std);
    x.segment(m, ne) = st.entering_mean;
    if (!st.leaving.empty() || ne > 0) integrator_.reset(), net_stale_ = true;
    survivors.insert(survivors.end(), st.entering.begin(), st.entering.end());
    active_ = std::move(survivors);
    x0 = std::move(x);
    epoch_ = e;
  }
  if (net_stale_) build_state_network(), net_stale_ = false;
  const int m = static_cast<int>(active_.size());
  const double dt = t1 - t0;
  // The integrator reads net_ through a reference: its source changes per
  // step, its links only with the state.
  const Eigen::VectorXd q = spot_source(*part_, spot_, options_, absorbed_, t0, t1);
  for (int k = 0; k < m; ++k) net_.source[k] = q[active_[static_cast<size_t>(k)]];
  if (options_.absorbed_fraction_std > 0) {
    // ∂(dt·Q/C)/∂(absorbed fraction); entering points start from their last
    // estimate, which does not depend on it.
    const Eigen::VectorXd q1 = spot_source(*part_, spot_, options_, 1.0, t0, t1);
    st.input_sensitivity = Eigen::MatrixXd::Zero(m, 1);
    for (int k = 0; k < m; ++k) st.input_sensitivity(k, 0) = dt * q1[active_[static_cast<size_t>(k)]] / net_.capacity[k];
    st.entering_sensitivity = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(st.entering.size()), 1);
    st.reset_sensitivity = Eigen::MatrixXd::Zero(0, 1);
  }
  st.M = implicit_step_matrix(net_.jacobian(x0), dt);
  st.W_components = detail::noise_components(part_->points.p_WP, active_, options_.process_noise, options_.spot_noise,
                                             options_.spot_noise_radius,
                                             spot_.segment_at(t0) >= 0 ? std::optional<Eigen::Vector3d>(spot_.position(t0)) : std::nullopt, dt);
  st.W = st.W_components.rowwise().sum();
  st.mean = x0;
  if (m == 0) return st;  // nothing near the spot: an empty state
  if (!integrator_) integrator_ = std::make_unique<NetworkIntegrator>(net_, options_.cvode);
  const CvodeStats before = integrator_->stats();
  integrator_->integrate(st.mean, t0, t1);
  st.cvode = integrator_->stats();
  st.cvode -= before;
  return st;
}

ModelCheckpoint MeshHeatModel::checkpoint() const {
  ModelCheckpoint c;
  c.active = active_;
  c.values["epoch"] = Eigen::VectorXd::Constant(1, static_cast<double>(epoch_));
  c.values["boundary_T"] = boundary_T_;
  return c;
}

void MeshHeatModel::restore(const ModelCheckpoint& c) {
  const char* who = "MeshHeatModel::restore";
  const int n = part_->size();
  if (options_.active_radius > 0) {
    // A run checkpoint of format 1 calls the epoch "next".
    const long epoch = c.counter(who, c.values.count("epoch") ? "epoch" : "next", -1, std::numeric_limits<long>::max() / 2);
    const Eigen::VectorXd& boundary_T = c.value(who, "boundary_T", n);
    std::vector<char> seen(static_cast<size_t>(n), 0);
    for (int g : c.active) {
      if (g < 0 || g >= n || seen[static_cast<size_t>(g)])
        throw InputError("MeshHeatModel::restore: point " + std::to_string(g) + " outside the part or twice in the state");
      seen[static_cast<size_t>(g)] = 1;
    }
    boundary_T_ = boundary_T;
    epoch_ = epoch;
  } else {
    if (!c.active.empty() && static_cast<int>(c.active.size()) != n)
      throw InputError("MeshHeatModel::restore: the checkpoint has " + std::to_string(c.active.size()) +
                       " points in the state, the part " + std::to_string(n));
    for (size_t k = 0; k < c.active.size(); ++k)
      if (c.active[k] != static_cast<int>(k))
        throw InputError("MeshHeatModel::restore: the checkpoint's state is not this part's points in order");
    epoch_ = c.active.empty() ? -1 : 0;
  }
  active_ = c.active;
  integrator_.reset();
  net_stale_ = true;
}

}  // namespace fieldsense::model
