#include "fieldsense/planning/planner.h"

#include "thread_scope.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <exception>
#include <queue>

#include "dense_blas.h"
#include "fieldsense/error.h"
#include "fieldsense/sensing/camera.h"

namespace fieldsense::planning {

CandidateView paper_view(const Eigen::Vector3d& p_WT, const Eigen::Vector3d& center, double standoff,
                         const Eigen::Vector3d& up_W) {
  const Eigen::Vector3d r = p_WT - center;
  if (!(r.norm() > 0)) throw InputError("paper view: the target is the object's centre; no direction to look from");
  if (!(standoff > 0)) throw InputError("planning.standoff = " + std::to_string(standoff) + ": must be > 0 m");
  const double alpha = 1.0 + standoff / r.norm();
  const Eigen::Vector3d d = alpha * r;
  CandidateView v;
  const Eigen::Vector3d eye = center + d;
  // Looking along −d; if that is parallel to up, any perpendicular up will do.
  Eigen::Vector3d up = up_W;
  if (d.normalized().cross(up.normalized()).norm() < 1e-6) up = Eigen::Vector3d::UnitX();
  v.X_WC = sensing::look_at(eye, eye - d, up);
  return v;
}

std::vector<CandidateView> sphere_views(const Eigen::Vector3d& center, double radius, int count, bool hemisphere,
                                        const Eigen::Vector3d& up_W) {
  if (count < 1) throw InputError("sphere_views: count = " + std::to_string(count) + ": must be ≥ 1");
  if (!(radius > 0)) throw InputError("sphere_views: radius = " + std::to_string(radius) + ": must be > 0 m");
  std::vector<CandidateView> views;
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  for (int k = 0; k < count; ++k) {
    // z from 1 to −1 (sphere) or 1 to 0 (hemisphere), evenly in area.
    const double z = hemisphere ? 1.0 - (k + 0.5) / count : 1.0 - 2.0 * (k + 0.5) / count;
    const double rho = std::sqrt(std::max(0.0, 1.0 - z * z));
    const Eigen::Vector3d dir(rho * std::cos(golden * k), rho * std::sin(golden * k), z);
    CandidateView v;
    Eigen::Vector3d up = up_W;
    if (dir.cross(up.normalized()).norm() < 1e-6) up = Eigen::Vector3d::UnitX();
    v.X_WC = sensing::look_at(center + radius * dir, center, up);
    views.push_back(v);
  }
  return views;
}

std::unique_ptr<filter::Filter> predict_to_arrival(const filter::Filter& belief, const Eigen::SparseMatrix<double>& M,
                                                   const Eigen::VectorXd& W, double dt, double horizon) {
  const int n = belief.size();
  if (M.rows() != n || M.cols() != n || W.size() != n)
    throw InputError("predict_to_arrival: M is " + std::to_string(M.rows()) + " × " + std::to_string(M.cols()) + " and W has " +
                     std::to_string(W.size()) + " entries for a belief of " + std::to_string(n));
  if (!(dt > 0) || !(horizon >= 0))
    throw InputError("predict_to_arrival: dt = " + std::to_string(dt) + " and horizon = " + std::to_string(horizon) + ": need dt > 0, horizon ≥ 0");
  std::unique_ptr<filter::Filter> ahead = belief.clone();
  Eigen::SparseMatrix<double> I(n, n);
  I.setIdentity();
  const double ratio = horizon / dt;
  const Eigen::SparseMatrix<double> Mt = I + ratio * (M - I);
  ahead->predict(Mt, ratio * W, ahead->mean());
  return ahead;
}

std::unique_ptr<filter::Filter> given_readings(const filter::Filter& belief, const sensing::Observation& seen) {
  const int n = belief.size();
  for (int i : seen.indices)
    if (i < 0 || i >= n) throw InputError("given_readings: index " + std::to_string(i) + " outside the belief of " + std::to_string(n));
  std::unique_ptr<filter::Filter> given = belief.clone();
  if (seen.indices.empty()) return given;
  const Eigen::SparseMatrix<double> C = sensing::observation_matrix(seen.indices, n);
  const Eigen::VectorXd z = C * given->mean();
  given->update(C, seen.variance, z);
  return given;
}

std::vector<CandidateView> filter_views(const std::vector<CandidateView>& views, const ReachabilityFn& reach,
                                        const std::vector<Eigen::AlignedBox3d>& keep_out, size_t max_count) {
  std::vector<CandidateView> out;
  for (const CandidateView& v : views) {
    if (out.size() >= max_count) break;
    bool blocked = false;
    for (const auto& box : keep_out) blocked = blocked || box.contains(v.X_WC.translation());
    if (blocked) continue;
    CandidateView w = v;
    if (reach) {
      const std::optional<double> t = reach(v.X_WC);
      if (!t) continue;
      w.travel_time = *t;
    }
    out.push_back(w);
  }
  return out;
}

namespace {

// The union of the views' indices and, per view, the positions in it.
struct UnionBlock {
  std::vector<int> indices;
  std::vector<std::vector<int>> where;
};

UnionBlock union_of(const std::vector<sensing::Observation>& views, int n) {
  UnionBlock u;
  std::vector<int> pos(static_cast<size_t>(n), -1);
  for (const auto& v : views)
    for (int i : v.indices) {
      if (i < 0 || i >= n) throw InputError("information gain: point " + std::to_string(i) + " outside the state of " + std::to_string(n));
      pos[static_cast<size_t>(i)] = 0;
    }
  for (int i = 0; i < n; ++i)
    if (pos[static_cast<size_t>(i)] == 0) {
      pos[static_cast<size_t>(i)] = static_cast<int>(u.indices.size());
      u.indices.push_back(i);
    }
  for (const auto& v : views) {
    if (v.variance.size() != static_cast<Eigen::Index>(v.indices.size()))
      throw InputError("information gain: a view has " + std::to_string(v.indices.size()) + " points and " +
                       std::to_string(v.variance.size()) + " variances");
    std::vector<int> w;
    w.reserve(v.indices.size());
    for (int i : v.indices) w.push_back(pos[static_cast<size_t>(i)]);
    u.where.push_back(std::move(w));
  }
  return u;
}

// ½ log det(I + V^{-1/2} B_vv V^{-1/2}) with B the block over the union.
double gain_from_block(const Eigen::MatrixXd& B, const std::vector<int>& w, const Eigen::VectorXd& var) {
  const Eigen::Index m = static_cast<Eigen::Index>(w.size());
  if (m == 0) return 0.0;
  Eigen::MatrixXd S(m, m);
  const Eigen::VectorXd s = var.cwiseSqrt().cwiseInverse();
  for (Eigen::Index b = 0; b < m; ++b)
    for (Eigen::Index a = 0; a < m; ++a) S(a, b) = s[a] * B(w[static_cast<size_t>(a)], w[static_cast<size_t>(b)]) * s[b];
  S.diagonal().array() += 1.0;
  if (!filter::detail::blas::potrf_lower(S))
    throw NumericalError("information gain: I + V^{-1/2} C P Cᵀ V^{-1/2} is not positive definite");
  return S.diagonal().array().log().sum();  // ½ log det = Σ log L_ii
}

void check_variances(const std::vector<sensing::Observation>& views) {
  for (const auto& v : views)
    for (Eigen::Index k = 0; k < v.variance.size(); ++k)
      if (!(v.variance[k] > 0 && std::isfinite(v.variance[k])))
        throw InputError("information gain: variance " + std::to_string(v.variance[k]) + " of point " +
                         std::to_string(v.indices[static_cast<size_t>(k)]) + " must be finite and > 0");
}

// gains[v] = the gain of views[v] (at u.where[first + v]) on the block B,
// in parallel when the factorizations are worth it.
void score_views(const Eigen::MatrixXd& B, const UnionBlock& u, size_t first, const std::vector<sensing::Observation>& views,
                 double* gains) {
  const long nv = static_cast<long>(views.size());
  // One team only when the views' factorizations are worth it (~m³/3 flops each).
  double flops = 0;
  for (long v = 0; v < nv; ++v) flops += std::pow(static_cast<double>(u.where[first + static_cast<size_t>(v)].size()), 3) / 3;
  // Serial: BLAS on one thread too (OpenBLAS' OpenMP build follows the
  // calling thread's team size), so the result does not depend on it.
  const fieldsense::detail::ThreadScope serial(!(flops > 2e7));
  std::exception_ptr error;  // an exception may not leave a parallel region
#pragma omp parallel for schedule(dynamic, 1) if (flops > 2e7)
  for (long v = 0; v < nv; ++v) {
    try {
      gains[v] = gain_from_block(B, u.where[first + static_cast<size_t>(v)], views[static_cast<size_t>(v)].variance);
    } catch (...) {
#pragma omp critical
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
}

// B conditioned on observing the points at w with variances var:
// B − B_:w (B_ww + V)⁻¹ B_w: (the exact Kalman update of the block).
void condition_block(Eigen::MatrixXd& B, const std::vector<int>& w, const Eigen::VectorXd& var) {
  const Eigen::Index m = static_cast<Eigen::Index>(w.size());
  if (m == 0) return;
  Eigen::MatrixXd Bw(B.rows(), m), Sww(m, m);
  for (Eigen::Index a = 0; a < m; ++a) Bw.col(a) = B.col(w[static_cast<size_t>(a)]);
  for (Eigen::Index a = 0; a < m; ++a) Sww.row(a) = Bw.row(w[static_cast<size_t>(a)]);
  Sww.diagonal() += var;
  const Eigen::LLT<Eigen::MatrixXd> llt(Sww);
  if (llt.info() != Eigen::Success) throw NumericalError("information gain: C P Cᵀ + V of a conditioning view is not positive definite");
  B -= Bw * llt.solve(Bw.transpose());
  B = 0.5 * (B + B.transpose()).eval();
}

}  // namespace

std::vector<double> information_gains(const filter::Filter& belief, const std::vector<sensing::Observation>& views) {
  check_variances(views);
  const UnionBlock u = union_of(views, belief.size());
  std::vector<double> gains(views.size(), 0.0);
  if (u.indices.empty()) return gains;
  score_views(belief.covariance_block(u.indices), u, 0, views, gains.data());
  return gains;
}

Eigen::MatrixXd conditional_information_gains(const filter::Filter& belief, const std::vector<sensing::Observation>& given,
                                              const std::vector<sensing::Observation>& views) {
  check_variances(given);
  check_variances(views);
  std::vector<sensing::Observation> all = given;
  all.insert(all.end(), views.begin(), views.end());
  const UnionBlock u = union_of(all, belief.size());
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(given.size()), static_cast<Eigen::Index>(views.size()));
  if (u.indices.empty()) return G;
  const Eigen::MatrixXd B = belief.covariance_block(u.indices);
  std::vector<double> row(views.size());
  for (size_t g = 0; g < given.size(); ++g) {
    Eigen::MatrixXd Bg = B;
    condition_block(Bg, u.where[g], given[g].variance);
    score_views(Bg, u, given.size(), views, row.data());
    for (size_t v = 0; v < views.size(); ++v) G(static_cast<Eigen::Index>(g), static_cast<Eigen::Index>(v)) = row[v];
  }
  return G;
}

BatchSelection greedy_batch(const filter::Filter& belief, const std::vector<sensing::Observation>& views, int count) {
  BatchSelection sel;
  if (count < 1 || views.empty()) return sel;
  const UnionBlock u = union_of(views, belief.size());
  if (u.indices.empty()) return sel;
  Eigen::MatrixXd B = belief.covariance_block(u.indices);  // conditioned on the views chosen so far
  // Lazy greedy: gains only shrink as views are added (submodularity), so a
  // stale gain is an upper bound; re-evaluate the top until it stays on top.
  std::priority_queue<std::pair<double, int>> heap;  // (upper bound, −index) for lowest-index ties
  for (size_t v = 0; v < views.size(); ++v)
    heap.emplace(gain_from_block(B, u.where[v], views[v].variance), -static_cast<int>(v));
  std::vector<int> fresh_round(views.size(), 0);
  int round = 0;
  while (static_cast<int>(sel.views.size()) < count && !heap.empty()) {
    auto [bound, negv] = heap.top();
    heap.pop();
    const int v = -negv;
    if (fresh_round[static_cast<size_t>(v)] != round) {
      heap.emplace(gain_from_block(B, u.where[static_cast<size_t>(v)], views[static_cast<size_t>(v)].variance), negv);
      fresh_round[static_cast<size_t>(v)] = round;
      continue;
    }
    sel.views.push_back(v);
    sel.gains.push_back(bound);
    condition_block(B, u.where[static_cast<size_t>(v)], views[static_cast<size_t>(v)].variance);
    ++round;
  }
  return sel;
}

Rule parse_rule(const std::string& name) {
  if (name == "max_value") return Rule::kMaxValue;
  if (name == "max_uncertainty") return Rule::kMaxUncertainty;
  if (name == "max_information") return Rule::kMaxInformation;
  if (name == "information_rate") return Rule::kInformationRate;
  throw InputError("rule = " + name + ": must be one of max_value, max_uncertainty, max_information, information_rate");
}

std::string to_string(Rule r) {
  switch (r) {
    case Rule::kMaxValue: return "max_value";
    case Rule::kMaxUncertainty: return "max_uncertainty";
    case Rule::kMaxInformation: return "max_information";
    case Rule::kInformationRate: return "information_rate";
  }
  return "?";
}

std::vector<int> paper_targets(const filter::Filter& belief, Rule rule, const std::vector<int>& eligible, size_t count) {
  if (rule != Rule::kMaxValue && rule != Rule::kMaxUncertainty)
    throw InputError("paper_targets: rule " + to_string(rule) + " is not one of the paper's rules");
  const Eigen::VectorXd score = rule == Rule::kMaxValue ? belief.mean() : belief.marginal_variances();
  std::vector<int> order = eligible;
  if (order.empty())
    for (int i = 0; i < belief.size(); ++i) order.push_back(i);
  // Equal scores keep their order in `eligible`.
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return score[a] > score[b]; });
  if (order.size() > count) order.resize(count);
  return order;
}

int paper_target(const filter::Filter& belief, Rule rule, const std::vector<int>& eligible) {
  const std::vector<int> best = paper_targets(belief, rule, eligible, 1);
  return best.empty() ? -1 : best[0];
}

double view_score(double gain, double seconds, Rule rule) {
  if (rule == Rule::kInformationRate) return gain / std::max(seconds, 1e-9);
  if (rule != Rule::kMaxInformation) throw InputError("best_view: rule " + to_string(rule) + " does not score views");
  return gain;
}

int best_view(const std::vector<double>& gains, const std::vector<CandidateView>& views, Rule rule, double settle_time) {
  if (gains.size() != views.size()) throw InputError("best_view: one gain per view");
  int best = -1;
  double best_score = -1;
  for (size_t v = 0; v < gains.size(); ++v) {
    const double s = view_score(gains[v], views[v].travel_time + settle_time, rule);
    if (best < 0 || s > best_score) best = static_cast<int>(v), best_score = s;
  }
  return best;
}

}  // namespace fieldsense::planning
