#include "fieldsense/model/deposition_heat_model.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <limits>
#include <numeric>

#include "fieldsense/error.h"
#include "spot.h"

namespace fieldsense::model {
namespace {

}  // namespace

void MaterialOptions::validate() const { check_fields("model.material", *this); }

void HeatModelOptions::validate() const {
  check_fields("model", *this);
  cvode.validate();
}

DepositionHeatModel::DepositionHeatModel(std::shared_ptr<const geometry::AmPart> part, const HeatModelOptions& options)
    : part_(std::move(part)), options_(options) {
  options_.validate();
  T_dep_ = options_.material.deposition_temperature;
  efficiency_ = options_.heat_input_efficiency;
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
  // The substrate plate's lattice, and which plate node each first-layer
  // point stands on.
  const geometry::AmPartOptions& po = p.options;
  const double hs = options_.substrate_spacing;
  plate_.nx = std::max(1, static_cast<int>(std::lround(po.substrate_length / hs)));
  plate_.ny = std::max(1, static_cast<int>(std::lround(po.substrate_width / hs)));
  plate_.nz = std::max(2, static_cast<int>(std::lround(po.substrate_thickness / hs)));
  plate_.h = Eigen::Vector3d(po.substrate_length / plate_.nx, po.substrate_width / plate_.ny, po.substrate_thickness / plate_.nz);
  plate_.lo = Eigen::Vector3d(-0.5 * po.substrate_length, -0.5 * po.substrate_width, -po.substrate_thickness);
  plate_below_.assign(static_cast<size_t>(n), -1);
  plate_cover_.assign(static_cast<size_t>(plate_.nx * plate_.ny), {});
  for (int i = 0; i < n; ++i) {
    if (p.layer[static_cast<size_t>(i)] != 0) continue;
    const Eigen::Vector3d q = p.points.p_WP.row(i).transpose();
    const int a = std::clamp(static_cast<int>(std::floor((q.x() - plate_.lo.x()) / plate_.h.x())), 0, plate_.nx - 1);
    const int b = std::clamp(static_cast<int>(std::floor((q.y() - plate_.lo.y()) / plate_.h.y())), 0, plate_.ny - 1);
    plate_below_[static_cast<size_t>(i)] = n + plate_.node(a, b, 0);
    plate_cover_[static_cast<size_t>(plate_.node(a, b, 0))].push_back(i);
  }
  node_T_ = Eigen::VectorXd::Constant(n + plate_.count(), std::nan(""));
  node_T_.tail(plate_.count()).setConstant(options_.material.substrate_temperature);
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
  const Eigen::Vector3d& hp = plate_.h;
  const double plate_face[3] = {hp.y() * hp.z(), hp.x() * hp.z(), hp.x() * hp.y()};
  // A first-layer point and the plate node under it: half a layer and half
  // a plate cell in series, over the point's footprint.
  const double G_down = mat.conductivity * face[2] / (0.5 * h.z() + 0.5 * hp.z());
  const int n_points = p.points.size();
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
  // The conductance G from local node k to node q: a link when q is in
  // `ids` (added once: from the lower local index, or from the point's side
  // for a point–plate link), else a coupling to q's current temperature
  // (several such neighbours: fixed_T is their conductance-weighted mean).
  Eigen::VectorXd fixed_heat = Eigen::VectorXd::Zero(n);
  const auto couple = [&](int k, int q, double G, bool from_point_to_plate) {
    const auto lq = local.find(q);
    if (lq != local.end()) {
      if (from_point_to_plate || lq->second > k)
        net.links.push_back({std::min(k, lq->second), std::max(k, lq->second), G});
    } else if (G > 0 && std::isfinite(node_T_[q])) {
      net.fixed_G[k] += G;
      fixed_heat[k] += G * node_T_[q];
    }
  };
  for (int k = 0; k < n; ++k) {
    const int g = ids[static_cast<size_t>(k)];
    if (g >= n_points) {
      // A plate node: conduction to its lattice neighbours; its sides and
      // bottom exposed, its top exposed where no deposited point stands on it.
      const int s = g - n_points;
      const int i = s % plate_.nx, j = (s / plate_.nx) % plate_.ny, l = s / (plate_.nx * plate_.ny);
      net.capacity[k] = mat.density * mat.specific_heat * hp.prod();
      const int idx[3] = {i, j, l}, lim[3] = {plate_.nx, plate_.ny, plate_.nz};
      for (int a = 0; a < 3; ++a)
        for (int sgn : {-1, 1}) {
          int c[3] = {i, j, l};
          c[a] += sgn;
          if (c[a] < 0 || c[a] >= lim[a]) {
            if (!(a == 2 && sgn < 0)) net.exposed_area[k] += plate_face[a];  // level 0's top: below
            continue;
          }
          couple(k, n_points + plate_.node(c[0], c[1], c[2]), mat.conductivity * plate_face[a] / hp[a], false);
        }
      if (idx[2] == 0) {
        double top = plate_face[2];
        for (int q : plate_cover_[static_cast<size_t>(s)]) {
          if (!deposited(q)) continue;
          top -= face[2];
          if (!local.count(q)) couple(k, q, G_down, false);  // a first-layer point outside `ids` (in it: linked from its side)
        }
        net.exposed_area[k] += std::max(0.0, top);
      }
      continue;
    }
    net.capacity[k] = mat.density * mat.specific_heat * h.prod();
    const bool here = deposited(g);
    for (int a = 0; a < 3; ++a)
      for (int s = 0; s < 2; ++s) {
        const int q = nb_[static_cast<size_t>(g)][static_cast<size_t>(2 * a + s)];
        const bool down = a == 2 && s == 1;
        if (down && q < 0) {
          // The first layer stands on the plate.
          couple(k, plate_below_[static_cast<size_t>(g)], here ? G_down : 0.0, true);
          continue;
        }
        const auto lq = q >= 0 ? local.find(q) : local.end();
        if (lq != local.end()) {
          const bool both = here && deposited(q);
          if (lq->second > k) net.links.push_back({k, lq->second, both ? mat.conductivity * face[a] / h[a] : 0.0});
          if (here && !both) net.exposed_area[k] += face[a];  // toward material not laid yet
        } else if (!here) {
          continue;
        } else if (q >= 0 && deposited(q) && std::isfinite(node_T_[q])) {
          // Laid, outside `ids`: the retired layer below the state, the
          // state's lowest layer above the background.
          couple(k, q, mat.conductivity * face[a] / h[a], false);
        } else if (q < 0 || !p.deposited(q, t)) {
          // Outside the part, or a neighbour outside the state not laid yet.
          net.exposed_area[k] += face[a];
        }
      }
  }
  for (int k = 0; k < n; ++k)
    if (net.fixed_G[k] > 0) net.fixed_T[k] = fixed_heat[k] / net.fixed_G[k];
  return net;
}

std::vector<ModelParameter> DepositionHeatModel::parameters() const {
  std::vector<ModelParameter> p;
  if (options_.deposition_temperature_std > 0)
    p.push_back({"model.material.deposition_temperature", "K", options_.material.deposition_temperature, options_.deposition_temperature_std});
  if (options_.heat_input_efficiency_std > 0)
    p.push_back({"model.heat_input_efficiency", "", options_.heat_input_efficiency, options_.heat_input_efficiency_std});
  return p;
}

void DepositionHeatModel::set_parameters(const Eigen::VectorXd& theta) {
  HeatModel::set_parameters(theta);
  if (!theta.allFinite()) throw InputError("DepositionHeatModel::set_parameters: a non-finite value");
  Eigen::Index k = 0;
  if (options_.deposition_temperature_std > 0) T_dep_ = theta[k++];
  if (options_.heat_input_efficiency_std > 0) efficiency_ = theta[k++];
}

std::vector<std::pair<int, double>> DepositionHeatModel::heat_input(double ta, double tb, double efficiency) const {
  // The torch at the interval's midpoint; its power from the tool path.
  const geometry::AmPart& p = *part_;
  std::vector<std::pair<int, double>> q;
  const double tm = 0.5 * (ta + tb);
  const int seg = p.path.segment_at(tm);
  if (seg < 0 || tm < p.path.segments[static_cast<size_t>(seg)].t_start || tm > p.path.segments[static_cast<size_t>(seg)].t_end) return q;
  const double power = efficiency * p.path.segments[static_cast<size_t>(seg)].power;
  if (power == 0 || !std::isfinite(power)) return q;
  // All of it into the deposited points within 2.5 radii of the torch (the
  // metal under the arc takes the heat); none there (nothing laid yet under
  // the torch): no input. An estimated efficiency may go below 0: the
  // input is then a correction, not a physical source.
  return detail::gaussian_spot(p.points.p_WP, p.points.size(), [&](int g) { return p.deposited(g, ta); }, p.path.position(tm),
                               options_.heat_input_radius, power);
}

void DepositionHeatModel::add_heat_input(ThermalNetwork& net, const std::vector<int>& ids, double ta, double tb) const {
  const auto q = heat_input(ta, tb, efficiency_);
  if (q.empty()) return;
  std::vector<int> local(static_cast<size_t>(part_->points.size()), -1);
  for (size_t k = 0; k < ids.size(); ++k)
    if (ids[k] < part_->points.size()) local[static_cast<size_t>(ids[k])] = static_cast<int>(k);
  for (const auto& [g, w] : q)
    if (local[static_cast<size_t>(g)] >= 0) net.source[local[static_cast<size_t>(g)]] += w;
}

Eigen::VectorXd DepositionHeatModel::step_background(double t0, double t1, int lowest) {
  // The retired points and the plate, from their temperatures at t0, the
  // state's lowest layer (at its mean at t0) a fixed coupling. Returns their
  // temperatures at t1 in bg_ids_' order; node_T_ is not touched.
  const geometry::AmPart& p = *part_;
  const int n_points = p.points.size();
  if (bg_lowest_ != lowest || bg_ids_.empty()) {
    bg_lowest_ = lowest;
    bg_ids_.clear();
    for (int g : order_)
      if (p.layer[static_cast<size_t>(g)] < lowest) bg_ids_.push_back(g);
    for (int s = 0; s < plate_.count(); ++s) bg_ids_.push_back(n_points + s);
  }
  ThermalNetwork net = network_at(bg_ids_, t0, t1);
  add_heat_input(net, bg_ids_, t0, t1);
  Eigen::VectorXd T(static_cast<Eigen::Index>(bg_ids_.size()));
  for (size_t k = 0; k < bg_ids_.size(); ++k) T[static_cast<Eigen::Index>(k)] = node_T_[bg_ids_[k]];
  bg_stepper_.step(net, T, t1 - t0);
  return T;
}

Eigen::VectorXd DepositionHeatModel::advance_window(double t0, double t1, const Eigen::VectorXd& mean, ModelStep& st) {
  const geometry::AmPart& p = *part_;
  // Entering: points whose enter time (deposition, or bead start) is in
  // (t0, t1] (and anything earlier not yet entered).
  std::vector<int> entering;
  while (next_ < order_.size() && enter_time_[static_cast<size_t>(order_[next_])] <= t1)
    entering.push_back(order_[next_++]);
  int new_top = top_layer_;
  for (int g : entering) new_top = std::max(new_top, p.layer[static_cast<size_t>(g)]);
  // Leaving: layers below the window once a new layer starts. The model
  // goes on integrating their temperature from their last estimate (the
  // background), and the layer above couples to it.
  const int lowest = new_top - options_.active_layers + 1;
  std::vector<int> survivors;
  Eigen::VectorXd x0(static_cast<Eigen::Index>(active_.size() + entering.size()));
  Eigen::Index m = 0;
  for (size_t k = 0; k < active_.size(); ++k) {
    const int g = active_[k];
    if (p.layer[static_cast<size_t>(g)] < lowest) {
      st.leaving.push_back(static_cast<int>(k));
      node_T_[g] = mean[static_cast<Eigen::Index>(k)];
    } else {
      // Held in the state before it was laid, laid in (t0, t1]: reset.
      const double td = p.deposition_time[static_cast<size_t>(g)];
      const bool laid_now = td > t0 && td <= t1;
      if (laid_now) st.reset.push_back(static_cast<int>(m));
      survivors.push_back(g);
      x0[m++] = laid_now ? T_dep_ : mean[static_cast<Eigen::Index>(k)];
    }
  }
  // Entering points of layers already below the window (possible only with
  // very coarse steps) go straight to the background.
  for (int g : entering) {
    if (p.layer[static_cast<size_t>(g)] < lowest) {
      node_T_[g] = T_dep_;
      continue;
    }
    st.entering.push_back(g);
    survivors.push_back(g);
    x0[m++] = T_dep_;
  }
  x0.conservativeResize(m);
  active_ = std::move(survivors);
  for (Eigen::Index k = 0; k < m; ++k) node_T_[active_[static_cast<size_t>(k)]] = x0[k];
  top_layer_ = new_top;
  const auto ne = static_cast<Eigen::Index>(st.entering.size());
  st.entering_mean = Eigen::VectorXd::Constant(ne, T_dep_);
  st.entering_var = Eigen::VectorXd::Constant(ne, options_.deposition_std * options_.deposition_std);
  const auto nr = static_cast<Eigen::Index>(st.reset.size());
  st.reset_mean = Eigen::VectorXd::Constant(nr, T_dep_);
  st.reset_var = Eigen::VectorXd::Constant(nr, options_.deposition_std * options_.deposition_std);
  return x0;
}

void DepositionHeatModel::parameter_sensitivities(double t0, double t1, ModelStep& st) const {
  const geometry::AmPart& p = *part_;
  const auto ne = static_cast<Eigen::Index>(st.entering.size()), nr = static_cast<Eigen::Index>(st.reset.size());
  const auto m = static_cast<Eigen::Index>(active_.size());
  // The sensitivities to the estimated parameters: an entering or reset
  // point's mean is the deposition temperature; the efficiency scales the
  // heat input, dt·Q/C per unit (at the step's midpoint torch).
  const auto np = static_cast<Eigen::Index>(parameters().size());
  if (np > 0) {
    st.entering_sensitivity = Eigen::MatrixXd::Zero(ne, np);
    st.reset_sensitivity = Eigen::MatrixXd::Zero(nr, np);
    st.input_sensitivity = Eigen::MatrixXd::Zero(m, np);
    Eigen::Index col = 0;
    if (options_.deposition_temperature_std > 0) {
      st.entering_sensitivity.col(col).setOnes();
      st.reset_sensitivity.col(col).setOnes();
      ++col;
    }
    if (options_.heat_input_efficiency_std > 0) {
      std::vector<int> where(static_cast<size_t>(p.points.size()), -1);
      for (Eigen::Index k = 0; k < m; ++k) where[static_cast<size_t>(active_[static_cast<size_t>(k)])] = static_cast<int>(k);
      const double cap = options_.material.density * options_.material.specific_heat * p.lattice_spacing.prod();
      for (const auto& [g, w] : heat_input(t0, t1, 1.0))
        if (where[static_cast<size_t>(g)] >= 0) st.input_sensitivity(where[static_cast<size_t>(g)], col) = (t1 - t0) * w / cap;
    }
  }

}

void DepositionHeatModel::linearize(double t0, double t1, const Eigen::VectorXd& x0, ModelStep& st) const {
  const geometry::AmPart& p = *part_;
  // The linearization at the mean at t0, every point laid by t1 taking
  // part; points held for later are frozen and uncoupled (identity rows and
  // columns of M, the links kept at 0 so that M's pattern stays).
  const double dt = t1 - t0;
  {
    const ThermalNetwork net = network_at(active_, t0, t1);
    st.M = implicit_step_matrix(net.jacobian(x0), dt);
  }
  // Process noise: white, optionally larger near the torch.
  st.W_components = detail::noise_components(p.points.p_WP, active_, options_.process_noise, options_.torch_noise,
                                             options_.torch_noise_radius, p.path.position(t0), dt);
  st.W = st.W_components.rowwise().sum();
}

void DepositionHeatModel::integrate_mean(double t0, double t1, const Eigen::VectorXd& x0, ModelStep& st) {
  const geometry::AmPart& p = *part_;
  const auto m = static_cast<Eigen::Index>(x0.size());
  const int new_top = top_layer_, lowest = new_top - options_.active_layers + 1;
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
  // after them. It changes only when a layer starts, so its network
  // pattern, CVODE memory and KLU analysis persist across steps; points not
  // yet deposited are frozen at the deposition temperature until their time.
  // Below it, the background (retired points and the plate): CVODE sees it
  // at t0, and it is stepped after, coupled to the state's points at their
  // mean over the step ((t0 + t1)/2 by the trapezoid), so that the heat one
  // side gives is what the other gets, to O(dt) of the background's change.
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
  Eigen::VectorXd y = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(integ_ids_.size()), T_dep_);
  for (Eigen::Index k = 0; k < m; ++k) y[integ_index_[static_cast<size_t>(active_[static_cast<size_t>(k)])]] = x0[k];
  const CvodeStats before = integrator_->stats();
  double ta = t0;
  for (double tb : stops) {
    if (!(tb > ta)) continue;
    integ_net_ = network(integ_ids_, ta, false);
    FIELDSENSE_DEMAND(integ_net_.links.size() == integ_links_);
    add_heat_input(integ_net_, integ_ids_, ta, tb);
    integrator_->integrate(y, ta, tb);
    ta = tb;
  }
  st.mean.resize(m);
  for (Eigen::Index k = 0; k < m; ++k) st.mean[k] = y[integ_index_[static_cast<size_t>(active_[static_cast<size_t>(k)])]];
  for (Eigen::Index k = 0; k < m; ++k) node_T_[active_[static_cast<size_t>(k)]] = 0.5 * (x0[k] + st.mean[k]);
  const Eigen::VectorXd bg_T1 = step_background(t0, t1, lowest);
  for (size_t k = 0; k < bg_ids_.size(); ++k) node_T_[bg_ids_[k]] = bg_T1[static_cast<Eigen::Index>(k)];
  for (Eigen::Index k = 0; k < m; ++k) node_T_[active_[static_cast<size_t>(k)]] = x0[k];
  st.cvode = integrator_->stats();
  st.cvode -= before;
}

ModelStep DepositionHeatModel::step(double t0, double t1, const Eigen::VectorXd& mean) {
  if (mean.size() != static_cast<Eigen::Index>(active_.size()))
    throw InputError("DepositionHeatModel::step: mean has " + std::to_string(mean.size()) + " entries, the state " +
                     std::to_string(active_.size()));
  if (!(t1 > t0)) throw InputError("DepositionHeatModel::step: t1 = " + std::to_string(t1) + " must exceed t0 = " + std::to_string(t0));
  ModelStep st;
  st.t0 = t0;
  st.t1 = t1;
  const Eigen::VectorXd x0 = advance_window(t0, t1, mean, st);
  parameter_sensitivities(t0, t1, st);
  linearize(t0, t1, x0, st);
  integrate_mean(t0, t1, x0, st);
  return st;
}

ModelCheckpoint DepositionHeatModel::checkpoint() const {
  ModelCheckpoint c;
  c.active = active_;
  c.values["next"] = Eigen::VectorXd::Constant(1, static_cast<double>(next_));
  c.values["top_layer"] = Eigen::VectorXd::Constant(1, top_layer_);
  c.values["boundary_T"] = node_T_;
  return c;
}

void DepositionHeatModel::restore(const ModelCheckpoint& c) {
  const char* who = "DepositionHeatModel::restore";
  const int n = part_->points.size();
  const long next = c.counter(who, "next", 0, n);
  const long top = c.counter(who, "top_layer", -1, part_->options.layers - 1);
  const Eigen::VectorXd& node_T = c.value(who, "boundary_T", n + plate_.count());
  for (int g : c.active)
    if (g < 0 || g >= n) throw InputError(std::string(who) + ": point " + std::to_string(g) + " outside the part");
  active_ = c.active;
  next_ = static_cast<size_t>(next);
  top_layer_ = static_cast<int>(top);
  node_T_ = node_T;
  integrator_.reset();
  integ_lo_ = 0, integ_hi_ = -1;
  bg_lowest_ = -1;
}

}  // namespace fieldsense::model
