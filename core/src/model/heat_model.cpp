#include "fieldsense/model/heat_model.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <limits>
#include <numeric>

#include "fieldsense/error.h"

namespace fieldsense::model {
namespace {

void in_range(const char* key, double v, double lo, double hi, const char* unit) {
  if (!(std::isfinite(v) && v >= lo && v <= hi))
    throw InputError(std::string(key) + " = " + std::to_string(v) + ": must be in [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "] " + unit);
}

}  // namespace

void MaterialOptions::validate() const {
  in_range("model.material.density", density, 100, 30000, "kg/m³");
  in_range("model.material.specific_heat", specific_heat, 50, 10000, "J/(kg·K)");
  in_range("model.material.conductivity", conductivity, 0.01, 1000, "W/(m·K)");
  in_range("model.material.emissivity", emissivity, 0, 1, "");
  in_range("model.material.convection", convection, 0, 10000, "W/(m²·K)");
  in_range("model.material.ambient_temperature", ambient_temperature, 1, 2000, "K");
  in_range("model.material.deposition_temperature", deposition_temperature, 1, 6000, "K");
  in_range("model.material.substrate_temperature", substrate_temperature, 1, 6000, "K");
}

void HeatModelOptions::validate() const {
  material.validate();
  if (active_layers < 1 || active_layers > 1000)
    throw InputError("model.active_layers = " + std::to_string(active_layers) + ": must be in [1, 1000]");
  in_range("model.dt", dt, 1e-6, 100, "s");
  in_range("model.deposition_std", deposition_std, 1e-6, 1e4, "K");
  in_range("model.process_noise", process_noise, 0, 1e8, "K²/s");
  in_range("model.torch_noise", torch_noise, 0, 1e8, "K²/s");
  in_range("model.torch_noise_radius", torch_noise_radius, 1e-6, 10, "m");
  in_range("model.heat_input_efficiency", heat_input_efficiency, 0, 1, "");
  in_range("model.heat_input_radius", heat_input_radius, 1e-5, 1, "m");
  if (entering != "bead" && entering != "deposition")
    throw InputError("model.entering = " + entering + ": must be bead or deposition");
  cvode.validate();
}

DepositionHeatModel::DepositionHeatModel(std::shared_ptr<const geometry::AmPart> part, const HeatModelOptions& options)
    : part_(std::move(part)), options_(options) {
  options_.validate();
  const geometry::AmPart& p = *part_;
  const int n = p.points.size();
  // Enter times: the deposition, or the earliest deposition in the bead.
  enter_time_ = p.deposition_time;
  if (options_.entering == "bead") {
    std::map<std::pair<int, int>, double> start;
    for (int i = 0; i < n; ++i) {
      const auto key = std::make_pair(p.layer[static_cast<size_t>(i)], p.bead[static_cast<size_t>(i)]);
      const double td = p.deposition_time[static_cast<size_t>(i)];
      auto [it, fresh] = start.emplace(key, td);
      if (!fresh) it->second = std::min(it->second, td);
    }
    for (int i = 0; i < n; ++i)
      enter_time_[static_cast<size_t>(i)] = start.at(std::make_pair(p.layer[static_cast<size_t>(i)], p.bead[static_cast<size_t>(i)]));
  }
  order_.resize(static_cast<size_t>(n));
  std::iota(order_.begin(), order_.end(), 0);
  std::stable_sort(order_.begin(), order_.end(), [&](int a, int b) {
    const auto ia = static_cast<size_t>(a), ib = static_cast<size_t>(b);
    if (enter_time_[ia] != enter_time_[ib]) return enter_time_[ia] < enter_time_[ib];
    return p.deposition_time[ia] < p.deposition_time[ib];
  });
  boundary_T_ = Eigen::VectorXd::Constant(n, std::nan(""));
  std::map<std::array<int, 3>, int> index;
  for (int i = 0; i < n; ++i) index[p.ijk[static_cast<size_t>(i)]] = i;
  nb_.assign(static_cast<size_t>(n), {-1, -1, -1, -1, -1, -1});
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a)
      for (int s = 0; s < 2; ++s) {
        std::array<int, 3> q = p.ijk[static_cast<size_t>(i)];
        q[static_cast<size_t>(a)] += s ? -1 : 1;
        auto it = index.find(q);
        if (it != index.end()) nb_[static_cast<size_t>(i)][static_cast<size_t>(2 * a + s)] = it->second;
      }
}

ThermalNetwork DepositionHeatModel::network(const std::vector<int>& ids, double t, bool as_deposited) const {
  return network_at(ids, t, as_deposited ? std::numeric_limits<double>::infinity() : t);
}

ThermalNetwork DepositionHeatModel::network_at(const std::vector<int>& ids, double t, double deposited_by) const {
  const geometry::AmPart& p = *part_;
  const MaterialOptions& mat = options_.material;
  const Eigen::Vector3d h = p.lattice_spacing;
  const double face[3] = {h.y() * h.z(), h.x() * h.z(), h.x() * h.y()};  // face normal to x, y, z
  ThermalNetwork net;
  net.ambient = mat.ambient_temperature;
  net.convection = mat.convection;
  net.emissivity = options_.radiation ? mat.emissivity : 0.0;
  const int n = static_cast<int>(ids.size());
  net.resize(n);
  std::map<int, int> local;
  for (int k = 0; k < n; ++k) local[ids[static_cast<size_t>(k)]] = k;
  // A point not deposited by t is frozen (no flows, no losses) and its
  // links carry G = 0, so the link list — the Jacobian's pattern — is the
  // same at every t for the same ids.
  auto deposited = [&](int g) { return p.deposited(g, deposited_by); };
  for (int k = 0; k < n; ++k) {
    const int g = ids[static_cast<size_t>(k)];
    net.capacity[k] = mat.density * mat.specific_heat * h.prod();
    const bool here = deposited(g);
    for (int a = 0; a < 3; ++a)
      for (int s = 0; s < 2; ++s) {
        const int q = nb_[static_cast<size_t>(g)][static_cast<size_t>(2 * a + s)];
        const bool down = a == 2 && s == 1;
        const auto lq = q >= 0 ? local.find(q) : local.end();
        if (lq != local.end()) {
          const bool both = here && deposited(q);
          if (lq->second > k) net.links.push_back({k, lq->second, both ? mat.conductivity * face[a] / h[a] : 0.0});
          if (here && !both) net.exposed_area[k] += face[a];  // toward material not laid yet
        } else if (!here) {
          continue;
        } else if (down) {
          // Below: the retired layer's last estimate, or the substrate.
          if (q >= 0 && std::isfinite(boundary_T_[q])) {
            net.fixed_G[k] += mat.conductivity * face[2] / h[2];
            net.fixed_T[k] = boundary_T_[q];
          } else if (q < 0) {
            // The substrate as a semi-infinite solid at its initial
            // temperature under a surface held at T since the deposition:
            // flux k (T − T_s) / √(π α τ), τ the time since the point was
            // laid (the classic conduction solution), capped at the
            // half-cell conductance for small τ.
            const double alpha = mat.conductivity / (mat.density * mat.specific_heat);
            const double tau = std::max(0.0, t - p.deposition_time[static_cast<size_t>(g)]);
            const double depth = std::max(0.5 * h[2], std::sqrt(std::numbers::pi * alpha * tau));
            net.fixed_G[k] += mat.conductivity * face[2] / depth;
            net.fixed_T[k] = mat.substrate_temperature;
          }
        } else if (q < 0 || !p.deposited(q, t)) {
          // Outside the part, or a neighbour outside the state not laid yet.
          net.exposed_area[k] += face[a];
        }
      }
  }
  return net;
}

void DepositionHeatModel::add_heat_input(ThermalNetwork& net, const std::vector<int>& ids, double ta, double tb) const {
  // The torch at the interval's midpoint; its power from the tool path.
  const geometry::AmPart& p = *part_;
  const double tm = 0.5 * (ta + tb);
  const int seg = p.path.segment_at(tm);
  if (seg < 0 || tm < p.path.segments[static_cast<size_t>(seg)].t_start || tm > p.path.segments[static_cast<size_t>(seg)].t_end) return;
  const double power = options_.heat_input_efficiency * p.path.segments[static_cast<size_t>(seg)].power;
  if (!(power > 0)) return;
  const Eigen::Vector3d torch = p.path.position(tm);
  const double r2 = options_.heat_input_radius * options_.heat_input_radius;
  double total = 0;
  for (size_t k = 0; k < ids.size(); ++k) {
    const int g = ids[k];
    if (!p.deposited(g, ta)) continue;
    const double d2 = (p.points.p_WP.row(g).transpose() - torch).squaredNorm();
    if (d2 > 6.25 * r2) continue;
    const double w = std::exp(-d2 / r2);
    net.source[static_cast<Eigen::Index>(k)] = w;
    total += w;
  }
  // All of it into the deposited points within 2.5 radii of the torch (the
  // metal under the arc takes the heat); none there (nothing laid yet under
  // the torch): no input.
  if (total > 0) net.source *= power / total;
}

ModelStep DepositionHeatModel::step(double t0, double t1, const Eigen::VectorXd& mean) {
  if (mean.size() != static_cast<Eigen::Index>(active_.size()))
    throw InputError("DepositionHeatModel::step: mean has " + std::to_string(mean.size()) + " entries, the state " +
                     std::to_string(active_.size()));
  if (!(t1 > t0)) throw InputError("DepositionHeatModel::step: t1 = " + std::to_string(t1) + " must exceed t0 = " + std::to_string(t0));
  const geometry::AmPart& p = *part_;
  ModelStep st;
  st.t0 = t0;
  st.t1 = t1;
  // Entering: points whose enter time (deposition, or bead start) is in
  // (t0, t1] (and anything earlier not yet entered).
  std::vector<int> entering;
  while (next_ < order_.size() && enter_time_[static_cast<size_t>(order_[next_])] <= t1)
    entering.push_back(order_[next_++]);
  int new_top = top_layer_;
  for (int g : entering) new_top = std::max(new_top, p.layer[static_cast<size_t>(g)]);
  // Leaving: layers below the window once a new layer starts. Their last
  // estimate becomes the boundary temperature of the layer above.
  const int lowest = new_top - options_.active_layers + 1;
  std::vector<int> survivors;
  Eigen::VectorXd x0(static_cast<Eigen::Index>(active_.size() + entering.size()));
  Eigen::Index m = 0;
  for (size_t k = 0; k < active_.size(); ++k) {
    const int g = active_[k];
    if (p.layer[static_cast<size_t>(g)] < lowest) {
      st.leaving.push_back(static_cast<int>(k));
      boundary_T_[g] = mean[static_cast<Eigen::Index>(k)];
    } else {
      // Held in the state before it was laid, laid in (t0, t1]: reset.
      const double td = p.deposition_time[static_cast<size_t>(g)];
      const bool laid_now = td > t0 && td <= t1;
      if (laid_now) st.reset.push_back(static_cast<int>(m));
      survivors.push_back(g);
      x0[m++] = laid_now ? options_.material.deposition_temperature : mean[static_cast<Eigen::Index>(k)];
    }
  }
  // Entering points of layers already below the window (possible only with
  // very coarse steps) go straight to the boundary.
  for (int g : entering) {
    if (p.layer[static_cast<size_t>(g)] < lowest) {
      boundary_T_[g] = options_.material.deposition_temperature;
      continue;
    }
    st.entering.push_back(g);
    survivors.push_back(g);
    x0[m++] = options_.material.deposition_temperature;
  }
  x0.conservativeResize(m);
  active_ = std::move(survivors);
  top_layer_ = new_top;
  const auto ne = static_cast<Eigen::Index>(st.entering.size());
  st.entering_mean = Eigen::VectorXd::Constant(ne, options_.material.deposition_temperature);
  st.entering_var = Eigen::VectorXd::Constant(ne, options_.deposition_std * options_.deposition_std);
  const auto nr = static_cast<Eigen::Index>(st.reset.size());
  st.reset_mean = Eigen::VectorXd::Constant(nr, options_.material.deposition_temperature);
  st.reset_var = Eigen::VectorXd::Constant(nr, options_.deposition_std * options_.deposition_std);

  // The linearization at the mean at t0, every point laid by t1 taking
  // part; points held for later are frozen and uncoupled (identity rows and
  // columns of M, the links kept at 0 so that M's pattern stays).
  const double dt = t1 - t0;
  {
    const ThermalNetwork net = network_at(active_, t0, t1);
    st.M = implicit_step_matrix(net.jacobian(x0), dt);
  }
  // Process noise: white, optionally larger near the torch.
  st.W = Eigen::VectorXd::Constant(m, options_.process_noise * dt);
  if (options_.torch_noise > 0) {
    const Eigen::Vector3d torch = p.path.position(t0);
    const double r2 = options_.torch_noise_radius * options_.torch_noise_radius;
    for (Eigen::Index k = 0; k < m; ++k) {
      const double d2 = (p.points.p_WP.row(active_[static_cast<size_t>(k)]).transpose() - torch).squaredNorm();
      st.W[k] += options_.torch_noise * dt * std::exp(-d2 / r2);
    }
  }
  // The mean through the nonlinear model: CVODE between deposition events.
  // A point not yet deposited holds its deposition temperature until its time.
  std::vector<double> stops;
  const auto stop_at = [&](int g) {
    const double td = p.deposition_time[static_cast<size_t>(g)];
    if (td > t0 && td < t1) stops.push_back(td);
  };
  for (int g : st.entering) stop_at(g);
  for (int k : st.reset) stop_at(active_[static_cast<size_t>(k)]);
  std::sort(stops.begin(), stops.end());
  stops.erase(std::unique(stops.begin(), stops.end()), stops.end());
  stops.push_back(t1);
  // The integration set: every point of the active layers and of the layer
  // after them. It changes only when a layer starts, so its network pattern,
  // CVODE memory and KLU analysis persist across steps; points not yet
  // deposited are frozen at the deposition temperature until their time.
  const int hi_layer = new_top + 1;
  if (!integrator_ || integ_lo_ != lowest || integ_hi_ != hi_layer) {
    integ_lo_ = lowest;
    integ_hi_ = hi_layer;
    integ_ids_.clear();
    for (int g : order_)
      if (p.layer[static_cast<size_t>(g)] >= lowest && p.layer[static_cast<size_t>(g)] <= hi_layer) integ_ids_.push_back(g);
    integ_index_.assign(static_cast<size_t>(p.points.size()), -1);
    for (size_t k = 0; k < integ_ids_.size(); ++k) integ_index_[static_cast<size_t>(integ_ids_[k])] = static_cast<int>(k);
    integrator_.reset();
    integ_net_ = network(integ_ids_, t0, false);
    integ_links_ = integ_net_.links.size();
    integrator_ = std::make_unique<NetworkIntegrator>(integ_net_, options_.cvode);
  }
  Eigen::VectorXd y = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(integ_ids_.size()),
                                                options_.material.deposition_temperature);
  for (Eigen::Index k = 0; k < m; ++k) y[integ_index_[static_cast<size_t>(active_[static_cast<size_t>(k)])]] = x0[k];
  const CvodeStats before = integrator_->stats();
  double ta = t0;
  for (double tb : stops) {
    if (!(tb > ta)) continue;
    integ_net_ = network(integ_ids_, ta, false);
    FIELDSENSE_DEMAND(integ_net_.links.size() == integ_links_);
    if (options_.heat_input_efficiency > 0) add_heat_input(integ_net_, integ_ids_, ta, tb);
    integrator_->integrate(y, ta, tb);
    ta = tb;
  }
  st.mean.resize(m);
  for (Eigen::Index k = 0; k < m; ++k) st.mean[k] = y[integ_index_[static_cast<size_t>(active_[static_cast<size_t>(k)])]];
  st.cvode = integrator_->stats();
  st.cvode -= before;
  return st;
}

DepositionHeatModel::Checkpoint DepositionHeatModel::checkpoint() const {
  return {active_, static_cast<long>(next_), top_layer_, boundary_T_};
}

void DepositionHeatModel::restore(const Checkpoint& c) {
  const int n = part_->points.size();
  if (c.boundary_T.size() != n || c.next < 0 || c.next > n || c.top_layer < -1 || c.top_layer >= part_->options.layers)
    throw InputError("DepositionHeatModel::restore: the checkpoint (" + std::to_string(c.boundary_T.size()) + " points, next " +
                     std::to_string(c.next) + ", top layer " + std::to_string(c.top_layer) + ") does not fit this part (" +
                     std::to_string(n) + " points, " + std::to_string(part_->options.layers) + " layers)");
  for (int g : c.active)
    if (g < 0 || g >= n) throw InputError("DepositionHeatModel::restore: point " + std::to_string(g) + " outside the part");
  active_ = c.active;
  next_ = static_cast<size_t>(c.next);
  top_layer_ = c.top_layer;
  boundary_T_ = c.boundary_T;
  integrator_.reset();
  integ_lo_ = 0, integ_hi_ = -1;
}

}  // namespace fieldsense::model
