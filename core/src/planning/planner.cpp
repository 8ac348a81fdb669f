#include "fieldsense/planning/planner.h"

#include "thread_scope.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <limits>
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

// body(v) for every v in [0, n): on a team when `team`, else serially with
// BLAS on one thread too (OpenBLAS' OpenMP build follows the calling
// thread's team size), so the result does not depend on it. An exception
// may not leave a parallel region: the first one is rethrown after it.
template <typename Body>
void for_each_view(long n, bool team, const Body& body) {
  const fieldsense::detail::ThreadScope serial(!team);
  std::exception_ptr error;
#pragma omp parallel for schedule(dynamic, 1) if (team)
  for (long v = 0; v < n; ++v) {
    try {
      body(v);
    } catch (...) {
#pragma omp critical
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
}

// gains[v] = the gain of views[v] (at u.where[first + v]) on the block B,
// in parallel when the factorizations are worth it.
void score_views(const Eigen::MatrixXd& B, const UnionBlock& u, size_t first, const std::vector<sensing::Observation>& views,
                 double* gains) {
  const long nv = static_cast<long>(views.size());
  // One team only when the views' factorizations are worth it (~m³/3 flops each).
  double flops = 0;
  for (long v = 0; v < nv; ++v) flops += std::pow(static_cast<double>(u.where[first + static_cast<size_t>(v)].size()), 3) / 3;
  for_each_view(nv, flops > 2e7, [&](long v) {
    gains[v] = gain_from_block(B, u.where[first + static_cast<size_t>(v)], views[static_cast<size_t>(v)].variance);
  });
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

namespace {

// Σ_j (σ_j − σ_j|w) over the block B's points, σ|w after observing the
// points at w with variances var: the posterior variances are
// B_jj − ‖L⁻¹ B_wj‖², L Lᵀ = B_ww + V.
double error_reduction_from_block(const Eigen::MatrixXd& B, const Eigen::VectorXd& sigma, const std::vector<int>& w,
                                  const Eigen::VectorXd& var) {
  const Eigen::Index m = static_cast<Eigen::Index>(w.size()), n = B.rows();
  if (m == 0) return 0.0;
  Eigen::MatrixXd S(m, m), X(m, n);
  for (Eigen::Index a = 0; a < m; ++a) X.row(a) = B.row(w[static_cast<size_t>(a)]);
  for (Eigen::Index b = 0; b < m; ++b) S.col(b) = X.col(w[static_cast<size_t>(b)]);
  S.diagonal() += var;
  if (!filter::detail::blas::potrf_lower(S)) throw NumericalError("error reduction: C P Cᵀ + V is not positive definite");
  filter::detail::blas::trsm_lower('L', 'N', 1.0, S, X);
  double sum = 0;
  for (Eigen::Index j = 0; j < n; ++j) {
    const double post = B(j, j) - X.col(j).squaredNorm();
    sum += sigma[j] - std::sqrt(std::max(post, 0.0));
  }
  return sum;
}

}  // namespace

std::vector<double> error_reductions(const filter::Filter& belief, const std::vector<sensing::Observation>& views) {
  check_variances(views);
  const UnionBlock u = union_of(views, belief.size());
  std::vector<double> out(views.size(), 0.0);
  if (u.indices.empty()) return out;
  const Eigen::MatrixXd B = belief.covariance_block(u.indices);
  const Eigen::VectorXd sigma = B.diagonal().cwiseMax(0.0).cwiseSqrt();
  const long nv = static_cast<long>(views.size());
  double flops = 0;  // ~m²·|U| each (the triangular solve)
  for (const auto& w : u.where) flops += std::pow(static_cast<double>(w.size()), 2) * static_cast<double>(u.indices.size());
  for_each_view(nv, flops > 2e7, [&](long v) {
    out[static_cast<size_t>(v)] = error_reduction_from_block(B, sigma, u.where[static_cast<size_t>(v)], views[static_cast<size_t>(v)].variance);
  });
  return out;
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

namespace {

// The covariance columns solved so far, each at every point of the union:
// the column of union position p is column slot[p].second of block
// slot[p].first.
struct ColumnCache {
  std::vector<Eigen::MatrixXd> blocks;
  std::vector<std::pair<int, int>> slot;
  bool has(int p) const { return slot[static_cast<size_t>(p)].first >= 0; }
  const double* column(int p) const {
    const auto [b, c] = slot[static_cast<size_t>(p)];
    return blocks[static_cast<size_t>(b)].col(c).data();
  }
};

// One view's Cholesky of S = I + s P_ww s (s = V^{-1/2}), left-looking, in
// steps over points whose columns are cached: L's rows are the view's
// points (local order), its columns the factor's; `t` holds the diagonal
// of the not-yet-factored points conditioned on the factored ones (the
// Schur complement's), so done + ½ Σ log t bounds the gain (Hadamard).
struct PartialFactor {
  int view = -1;
  std::vector<int> rest;  // local points not factored yet, in the order they are wanted
  Eigen::MatrixXd L;
  Eigen::VectorXd s, t;
  int factored = 0;
  double done = 0;

  double bound() const {
    double b = done;
    for (int a : rest) b += 0.5 * std::log(t[a]);
    return b * (1 + 1e-9) + 1e-12;  // a slack above rounding: a bound equal to the best must not stop
  }

  // Factors the points of `rest` whose columns are cached (at most `most`).
  void step(const std::vector<int>& w, const ColumnCache& cache, int most) {
    namespace blas = filter::detail::blas;
    std::stable_partition(rest.begin(), rest.end(), [&](int a) { return cache.has(w[static_cast<size_t>(a)]); });
    int kb = 0;
    while (kb < static_cast<int>(rest.size()) && kb < most && cache.has(w[static_cast<size_t>(rest[static_cast<size_t>(kb)])])) ++kb;
    if (kb == 0) return;
    const int r = static_cast<int>(rest.size()), m = static_cast<int>(L.rows());
    // Work space kept between steps (m × most and m × m, leading dimension m):
    // large blocks freed and allocated again each step cost page faults.
    if (X.size() == 0) X.resize(m, std::min(m, most)), G.resize(m, m);
    double* x = X.data();
    for (int b = 0; b < kb; ++b) {
      const int q = rest[static_cast<size_t>(b)];
      const double* col = cache.column(w[static_cast<size_t>(q)]);
      for (int a = 0; a < r; ++a) {
        const int i = rest[static_cast<size_t>(a)];
        x[a + static_cast<Eigen::Index>(b) * m] = s[i] * col[w[static_cast<size_t>(i)]] * s[q] + (i == q ? 1.0 : 0.0);
      }
    }
    if (factored > 0) {
      double* g = G.data();
      for (int c = 0; c < factored; ++c)
        for (int a = 0; a < r; ++a) g[a + static_cast<Eigen::Index>(c) * m] = L(rest[static_cast<size_t>(a)], c);
      blas::gemm_raw('N', 'T', r, kb, factored, -1.0, g, m, g, m, 1.0, x, m);
    }
    if (!blas::potrf_lower_raw(kb, x, m))
      throw NumericalError("information gain: I + V^{-1/2} C P Cᵀ V^{-1/2} is not positive definite");
    for (int b = 0; b < kb; ++b) done += std::log(x[b + static_cast<Eigen::Index>(b) * m]);
    blas::trsm_right_lower_transposed_raw(r - kb, kb, x, m, x + kb, m);
    for (int b = 0; b < kb; ++b)
      for (int a = b; a < r; ++a) L(rest[static_cast<size_t>(a)], factored + b) = x[a + static_cast<Eigen::Index>(b) * m];
    for (int a = kb; a < r; ++a) {
      double q = 0;
      for (int b = 0; b < kb; ++b) q += x[a + static_cast<Eigen::Index>(b) * m] * x[a + static_cast<Eigen::Index>(b) * m];
      t[rest[static_cast<size_t>(a)]] -= q;
    }
    factored += kb;
    rest.erase(rest.begin(), rest.begin() + kb);
  }

 private:
  Eigen::MatrixXd X, G;
};

}  // namespace

BoundedChoice best_view_bounded(const filter::Filter& belief, const std::vector<sensing::Observation>& views,
                                const std::vector<CandidateView>& candidates, Rule rule, double settle_time, double relative_gap) {
  if (candidates.size() != views.size()) throw InputError("best_view_bounded: one candidate per view");
  if (!(relative_gap >= 0 && relative_gap <= 1))
    throw InputError("best_view_bounded: relative gap " + std::to_string(relative_gap) + ": must be in [0, 1]");
  (void)view_score(0.0, 1.0, rule);  // InputError for the paper's rules
  if (rule == Rule::kErrorRate) throw InputError("best_view_bounded: rule error_rate is not scored by information (error_reductions, best_view)");
  check_variances(views);
  BoundedChoice out;
  const size_t nv = views.size();
  if (nv == 0) return out;
  const UnionBlock u = union_of(views, belief.size());
  const Eigen::VectorXd d = belief.marginal_variances();
  std::vector<double> seconds(nv), bound(nv);
  for (size_t v = 0; v < nv; ++v) {
    seconds[v] = candidates[v].travel_time + settle_time;
    double g = 0;
    for (size_t k = 0; k < views[v].indices.size(); ++k)
      g += 0.5 * std::log1p(std::max(0.0, d[views[v].indices[k]]) / views[v].variance[static_cast<Eigen::Index>(k)]);
    bound[v] = view_score(g * (1 + 1e-9) + 1e-12, seconds[v], rule);
  }
  std::vector<int> order(nv);
  for (size_t v = 0; v < nv; ++v) order[v] = static_cast<int>(v);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return bound[static_cast<size_t>(a)] > bound[static_cast<size_t>(b)]; });

  ColumnCache cache;
  cache.slot.assign(u.indices.size(), {-1, -1});
  double best = -std::numeric_limits<double>::infinity();
  // What a view's bound must reach to be scored on: the best (scores are
  // ≥ 0), raised by the gap.
  const auto bar = [&] { return best > 0 ? best * (1 + relative_gap) : best; };
  // Views scored side by side: one until the first is done (nothing can be
  // stopped before), then up to kBatch. Fixed sizes: the steps, and so the
  // rounding of the gains, do not depend on the thread count.
  constexpr size_t kBatch = 16;
  // A view with none of its remaining points cached gets kSolvePanel of
  // them solved per round: few, so that views are stopped after few
  // columns (16: 5.7k columns in all, 64: 6.5k on planning_bench's views).
  constexpr int kSolvePanel = 16, kCachedPanel = 256, kStride = 5;
  std::vector<PartialFactor> live;
  size_t next = 0;
  const auto start = [&](int v) {
    PartialFactor f;
    f.view = v;
    const std::vector<int>& w = u.where[static_cast<size_t>(v)];
    const int m = static_cast<int>(w.size());
    // Every kStride-th point first: a panel spread over the footprint
    // conditions more of the rest than a compact one (the bound tightens
    // sooner; 5.7k columns instead of 8.6k on planning_bench's views).
    for (int o = 0; o < kStride; ++o)
      for (int a = o; a < m; a += kStride) f.rest.push_back(a);
    f.L.resize(m, m);
    f.s = views[static_cast<size_t>(v)].variance.cwiseSqrt().cwiseInverse();
    f.t.resize(m);
    for (int a = 0; a < m; ++a) f.t[a] = 1.0 + std::max(0.0, d[u.indices[static_cast<size_t>(w[static_cast<size_t>(a)])]]) * f.s[a] * f.s[a];
    ++out.scored;
    live.push_back(std::move(f));
  };
  const auto finish = [&](const PartialFactor& f) {
    ++out.completed;
    const double score = view_score(f.done, seconds[static_cast<size_t>(f.view)], rule);
    if (out.view < 0 || score > best || (score == best && f.view < out.view)) out.view = f.view, out.gain = f.done, best = score;
  };
  for (;;) {
    const size_t room = out.view < 0 ? 1 : kBatch;
    while (live.size() < room && next < nv && bound[static_cast<size_t>(order[next])] >= bar()) start(order[next++]);
    if (live.empty()) break;
    // The columns the views cannot go on without: a panel each of those
    // that have none of their remaining points cached.
    std::vector<int> cols;
    for (PartialFactor& f : live) {
      const std::vector<int>& w = u.where[static_cast<size_t>(f.view)];
      if (std::any_of(f.rest.begin(), f.rest.end(), [&](int a) { return cache.has(w[static_cast<size_t>(a)]); })) continue;
      // Until one view is done nothing can be stopped: the first one's columns at once.
      const size_t want = out.view < 0 ? f.rest.size() : static_cast<size_t>(kSolvePanel);
      for (size_t k = 0; k < f.rest.size() && k < want; ++k) {
        const int p = w[static_cast<size_t>(f.rest[k])];
        if (cache.has(p)) continue;
        cache.slot[static_cast<size_t>(p)] = {static_cast<int>(cache.blocks.size()), static_cast<int>(cols.size())};
        cols.push_back(u.indices[static_cast<size_t>(p)]);
      }
    }
    if (!cols.empty()) {
      cache.blocks.push_back(belief.cross_covariance(u.indices, cols));
      out.columns += static_cast<long>(cols.size());
    }
    double flops = 0;
    for (const PartialFactor& f : live) flops += std::pow(static_cast<double>(f.rest.size()), 2) * kCachedPanel;
    for_each_view(static_cast<long>(live.size()), live.size() > 1 && flops > 2e7, [&](long k) {
      PartialFactor& f = live[static_cast<size_t>(k)];
      f.step(u.where[static_cast<size_t>(f.view)], cache, kCachedPanel);
    });
    // Done views in index order (ties to the lower index), then the bound
    // against the best so far.
    std::vector<size_t> done_now;
    for (size_t k = 0; k < live.size(); ++k)
      if (live[k].rest.empty()) done_now.push_back(k);
    std::sort(done_now.begin(), done_now.end(), [&](size_t a, size_t b) { return live[a].view < live[b].view; });
    for (size_t k : done_now) finish(live[k]);
    std::vector<PartialFactor> kept;
    for (PartialFactor& f : live)
      if (!f.rest.empty() && view_score(f.bound(), seconds[static_cast<size_t>(f.view)], rule) >= bar()) kept.push_back(std::move(f));
    live = std::move(kept);
  }
  return out;
}


Rule parse_rule(const std::string& name) {
  if (name == "max_value") return Rule::kMaxValue;
  if (name == "max_uncertainty") return Rule::kMaxUncertainty;
  if (name == "max_information") return Rule::kMaxInformation;
  if (name == "information_rate") return Rule::kInformationRate;
  if (name == "error_rate") return Rule::kErrorRate;
  throw InputError("rule = " + name + ": must be one of max_value, max_uncertainty, max_information, information_rate, error_rate");
}

std::string to_string(Rule r) {
  switch (r) {
    case Rule::kMaxValue: return "max_value";
    case Rule::kMaxUncertainty: return "max_uncertainty";
    case Rule::kMaxInformation: return "max_information";
    case Rule::kInformationRate: return "information_rate";
    case Rule::kErrorRate: return "error_rate";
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
  if (rule == Rule::kInformationRate || rule == Rule::kErrorRate) return gain / std::max(seconds, 1e-9);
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
