#include "fieldsense/filter/low_rank_filter.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <random>
#include <string>

#include "cholmod_cholesky.h"
#include "dense_blas.h"
#include "sparse_equal.h"
#include "fieldsense/error.h"

namespace fieldsense::filter {
namespace {

using SpMat = Eigen::SparseMatrix<double>;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

SpMat diagonal(const VectorXd& v) {
  SpMat D(v.size(), v.size());
  D.reserve(Eigen::VectorXi::Constant(v.size(), 1));
  for (Eigen::Index i = 0; i < v.size(); ++i) D.insert(i, i) = v[i];
  return D;
}

// Rows `rows` of X.
MatrixXd gather_rows(const MatrixXd& X, const std::vector<int>& rows) {
  MatrixXd out(static_cast<Eigen::Index>(rows.size()), X.cols());
  for (size_t a = 0; a < rows.size(); ++a) out.row(static_cast<Eigen::Index>(a)) = X.row(rows[a]);
  return out;
}

// Orthonormal columns spanning what of Y lies outside span(Q) (Q
// orthonormal) above `floor` in norm: Y projected twice, a column-pivoted
// QR keeping the columns whose |R_ii| exceed the floor, projected and
// orthonormalized once more (a nearly dependent block must not leak back
// into span(Q)).
MatrixXd orthonormal_complement(const MatrixXd& Q, MatrixXd Y, double floor) {
  for (int pass = 0; pass < 2 && Q.cols() > 0; ++pass) Y -= Q * (Q.transpose() * Y);
  const Eigen::ColPivHouseholderQR<MatrixXd> qr(Y);
  Eigen::Index rank = 0;
  const Eigen::Index top = std::min(Y.rows(), Y.cols());
  while (rank < top && std::abs(qr.matrixQR()(rank, rank)) > floor) ++rank;
  if (rank == 0) return MatrixXd(Y.rows(), 0);
  MatrixXd Qn = MatrixXd::Identity(Y.rows(), rank);
  Qn = qr.householderQ() * Qn;
  if (Q.cols() > 0) Qn -= Q * (Q.transpose() * Qn);
  const Eigen::HouseholderQR<MatrixXd> again(Qn);
  MatrixXd out = MatrixXd::Identity(Y.rows(), rank);
  return again.householderQ() * out;
}

}  // namespace

// The stationary reference of one step over its coupled points.
struct LowRankFilter::Reference {
  int n = 0;                      // coupled points
  std::vector<int> coupled;       // state index of each coupled point (of the step's M)
  VectorXd C, omega;              // capacities (per part's scale) and ω, per coupled point
  SpMat B;                        // C·M on the coupled points (lower triangle)
  detail::SparseCholesky minus, plus, step;  // B − C, B + C, B
  mutable VectorXd diag;          // diag P*, on first use
  mutable SpMat Y;                // (P*)⁻¹ (lower triangle), on first use
  mutable bool has_diag = false, has_Y = false;

  // P* X (X: n rows).
  MatrixXd times(const MatrixXd& X) const {
    MatrixXd out = minus.solve(X);
    out -= plus.solve(X);
    return (0.5 * omega).asDiagonal() * out;
  }
  const VectorXd& variances() const {
    if (!has_diag) {
      diag.resize(n);
      const auto& zm = minus.selected_inverse();
      for (int i = 0; i < n; ++i) diag[i] = zm.at(i, i);
      const auto& zp = plus.selected_inverse();
      for (int i = 0; i < n; ++i) diag[i] = 0.5 * omega[i] * (diag[i] - zp.at(i, i));
      has_diag = true;
    }
    return diag;
  }
  // (P*)⁻¹ = (B C⁻¹ B − C)/ω, both triangles.
  const SpMat& precision() const {
    if (!has_Y) {
      const SpMat full = B.selfadjointView<Eigen::Lower>();
      SpMat P = SpMat(full * diagonal(C.cwiseInverse()) * full) - diagonal(C);
      Y = diagonal(omega.cwiseInverse()) * P;
      Y = 0.5 * (Y + SpMat(Y.transpose()));
      has_Y = true;
    }
    return Y;
  }
  double log_det_precision() const {
    return minus.log_det() + plus.log_det() - C.array().log().sum() - omega.array().log().sum();
  }
};

LowRankFilter::LowRankFilter(const LowRankOptions& options) : options_(options), ref_(std::make_shared<Reference>()) {
  options_.validate();
}

LowRankFilter::~LowRankFilter() = default;

// A copy owns its factors (CHOLMOD's workspace is per factor: a snapshot
// is read on another thread while the original goes on).
LowRankFilter::LowRankFilter(const LowRankFilter& o)
    : options_(o.options_),
      x_(o.x_),
      ref_(std::make_shared<Reference>(*o.ref_)),
      map_(o.map_),
      h_(o.h_),
      U_(o.U_),
      s_(o.s_),
      last_M_(o.last_M_),
      last_W_(o.last_W_),
      summary_(o.summary_),
      reference_current_(o.reference_current_),
      steady_valid_(o.steady_valid_),
      steady_cols_(o.steady_cols_),
      steady_T_(o.steady_T_) {}

LowRankSummary LowRankFilter::summary() const {
  LowRankSummary s = summary_;
  s.rank = rank();
  return s;
}

void LowRankFilter::set_stationary(const SpMat& M, const VectorXd& W) {
  const int n = size();
  if (M.rows() != n || M.cols() != n || W.size() != n)
    throw InputError("set_stationary: M and W must match the state size " + std::to_string(n));
  if (!(W.array() >= 0).all()) throw InputError("set_stationary: the process noise W must be ≥ 0");
  auto fresh = std::make_shared<Reference>();
  rebuild_reference(M, W, *fresh);
  std::vector<int> map(static_cast<size_t>(n), -1);
  for (int a = 0; a < fresh->n; ++a) map[static_cast<size_t>(fresh->coupled[static_cast<size_t>(a)])] = a;
  const VectorXd own = marginal_variances();  // the uncoupled points keep theirs
  for (int i = 0; i < n; ++i) h_[i] = map[static_cast<size_t>(i)] < 0 ? own[i] : 0.0;
  ref_ = std::move(fresh);
  spare_.reset();
  map_ = std::move(map);
  U_.resize(n, 0), s_.resize(0);
  last_M_ = M, last_W_ = W;
  reference_current_ = true;  // the next prediction with this step keeps it
  steady_valid_ = false;
}

void LowRankFilter::add_variables(const VectorXd& mean, const VectorXd& variance) {
  if (mean.size() != variance.size() || !(variance.array() > 0).all() || !mean.allFinite())
    throw InputError("add_variables: variances must be > 0, one per finite mean");
  const Eigen::Index n = size(), k = mean.size();
  reference_current_ = false;
  x_.conservativeResize(n + k);
  x_.tail(k) = mean;
  h_.conservativeResize(n + k);
  h_.tail(k) = variance;
  map_.resize(static_cast<size_t>(n + k), -1);
  U_.conservativeResize(n + k, U_.cols());
  U_.bottomRows(k).setZero();
}

void LowRankFilter::remove_variables(const std::vector<int>& indices) {
  if (indices.empty()) return;
  const std::vector<int> keep = kept_entries(indices, size());
  reference_current_ = false;
  VectorXd x(static_cast<Eigen::Index>(keep.size())), h(x.size());
  std::vector<int> map(keep.size());
  for (size_t a = 0; a < keep.size(); ++a) {
    x[static_cast<Eigen::Index>(a)] = x_[keep[a]];
    h[static_cast<Eigen::Index>(a)] = h_[keep[a]];
    map[a] = map_[static_cast<size_t>(keep[a])];
  }
  U_ = gather_rows(U_, keep);
  x_ = std::move(x), h_ = std::move(h), map_ = std::move(map);
}

void LowRankFilter::reset_variables(const std::vector<int>& indices, const VectorXd& mean, const VectorXd& variance) {
  if (mean.size() != static_cast<Eigen::Index>(indices.size()) || variance.size() != mean.size())
    throw InputError("reset_variables: one mean and one variance per index");
  for (size_t a = 0; a < indices.size(); ++a) {
    const int i = indices[a];
    if (i < 0 || i >= size()) throw InputError("reset_variables: index " + std::to_string(i) + " is outside the state of " + std::to_string(size()));
    if (!(variance[static_cast<Eigen::Index>(a)] > 0)) throw InputError("reset_variables: variances must be > 0");
    reference_current_ = false;
    x_[i] = mean[static_cast<Eigen::Index>(a)];
    h_[i] = variance[static_cast<Eigen::Index>(a)];
    map_[static_cast<size_t>(i)] = -1;
    U_.row(i).setZero();
  }
}

MatrixXd LowRankFilter::reference_times(const MatrixXd& X) const {
  const Reference& r = *ref_;
  if (r.n == size()) {  // the identity map (right after a prediction with every point coupled)
    bool identity = true;
    for (int i = 0; i < size() && identity; ++i) identity = map_[static_cast<size_t>(i)] == i;
    if (identity) return r.times(X);
  }
  MatrixXd out(X.rows(), X.cols());
  MatrixXd Xc = MatrixXd::Zero(r.n, X.cols());
  bool any = false;
  for (int i = 0; i < size(); ++i)
    if (map_[static_cast<size_t>(i)] >= 0) Xc.row(map_[static_cast<size_t>(i)]) = X.row(i), any = true;
  const MatrixXd Yc = any ? r.times(Xc) : MatrixXd(MatrixXd::Zero(r.n, X.cols()));
  for (int i = 0; i < size(); ++i) {
    const int c = map_[static_cast<size_t>(i)];
    if (c >= 0) out.row(i) = Yc.row(c);
    else out.row(i) = h_[i] * X.row(i);
  }
  return out;
}

VectorXd LowRankFilter::reference_variances() const {
  VectorXd d(size());
  const bool any = std::any_of(map_.begin(), map_.end(), [](int c) { return c >= 0; });
  const VectorXd* pv = any ? &ref_->variances() : nullptr;
  for (int i = 0; i < size(); ++i) {
    const int c = map_[static_cast<size_t>(i)];
    d[i] = c >= 0 ? (*pv)[c] : h_[i];
  }
  return d;
}

VectorXd LowRankFilter::marginal_variances() const {
  VectorXd d = reference_variances();
  if (U_.cols() > 0) d -= U_.array().square().matrix() * s_;
  return d;
}

void LowRankFilter::rebuild_reference(const SpMat& M, const VectorXd& W, Reference& r) const {
  const int n = static_cast<int>(M.rows());
  // Coupled: a nonzero off-diagonal entry, or a diagonal other than 1.
  std::vector<char> coupled(static_cast<size_t>(n), 0);
  for (int j = 0; j < n; ++j)
    for (SpMat::InnerIterator it(M, j); it; ++it) {
      if (it.value() == 0) continue;
      if (it.row() != j || std::abs(it.value() - 1) > 1e-15) coupled[static_cast<size_t>(j)] = coupled[static_cast<size_t>(it.row())] = 1;
    }
  std::vector<int> where(static_cast<size_t>(n), -1);
  r.coupled.clear();
  for (int i = 0; i < n; ++i)
    if (coupled[static_cast<size_t>(i)]) where[static_cast<size_t>(i)] = static_cast<int>(r.coupled.size()), r.coupled.push_back(i);
  r.n = static_cast<int>(r.coupled.size());
  r.has_diag = r.has_Y = false;
  if (r.n == 0) return;
  // C with C_i M_ij = C_j M_ji, by parts of M's graph.
  const SpMat Mt = M.transpose();
  VectorXd C = VectorXd::Constant(n, -1);
  std::vector<int> part(static_cast<size_t>(n), -1);
  int parts = 0;
  std::vector<int> stack;
  for (int s : r.coupled) {
    if (C[s] > 0) continue;
    C[s] = 1, part[static_cast<size_t>(s)] = parts;
    stack.assign(1, s);
    while (!stack.empty()) {
      const int j = stack.back();
      stack.pop_back();
      for (SpMat::InnerIterator a(M, j); a; ++a) {  // a: M_ij
        const int i = static_cast<int>(a.row());
        if (i == j || a.value() == 0 || C[i] > 0) continue;
        const double mji = Mt.coeff(i, j);
        if (mji == 0) throw InputError("predict: M is not symmetric in pattern at (" + std::to_string(i) + ", " + std::to_string(j) + "): the low-rank filter needs C·M symmetric");
        C[i] = C[j] * mji / a.value();  // C_i M_ij = C_j M_ji
        if (!(C[i] > 0) || !std::isfinite(C[i]))
          throw InputError("predict: no positive diagonal C makes C·M symmetric (point " + std::to_string(i) + "): the low-rank filter needs M = I + dt C⁻¹ K");
        part[static_cast<size_t>(i)] = parts;
        stack.push_back(i);
      }
    }
    ++parts;
  }
  // ω per part: the median of W_i C_i.
  std::vector<std::vector<double>> wc(static_cast<size_t>(parts));
  for (int i : r.coupled) wc[static_cast<size_t>(part[static_cast<size_t>(i)])].push_back(W[i] * C[i]);
  std::vector<double> omega(static_cast<size_t>(parts));
  for (int p = 0; p < parts; ++p) {
    auto& v = wc[static_cast<size_t>(p)];
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    omega[static_cast<size_t>(p)] = v[v.size() / 2];
    if (!(omega[static_cast<size_t>(p)] > 0))
      throw InputError("predict: the process noise is 0 over a coupled part of the state: the low-rank filter's reference needs W > 0");
  }
  r.C.resize(r.n), r.omega.resize(r.n);
  for (int a = 0; a < r.n; ++a) {
    const int i = r.coupled[static_cast<size_t>(a)];
    r.C[a] = C[i];
    r.omega[a] = omega[static_cast<size_t>(part[static_cast<size_t>(i)])];
  }
  // B = C·M on the coupled points, symmetrized, lower triangle.
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(static_cast<size_t>(M.nonZeros()));
  for (int j = 0; j < n; ++j) {
    const int cj = where[static_cast<size_t>(j)];
    if (cj < 0) continue;
    for (SpMat::InnerIterator it(M, j); it; ++it) {
      const int ci = where[static_cast<size_t>(it.row())];
      if (ci < 0 || ci < cj) continue;  // lower: row ≥ column
      const double v = ci == cj ? C[it.row()] * it.value() : 0.5 * (C[it.row()] * it.value() + C[j] * Mt.coeff(it.row(), j));
      t.emplace_back(ci, cj, v);
    }
  }
  r.B.resize(r.n, r.n);
  r.B.setFromTriplets(t.begin(), t.end());
  const SpMat Cd = diagonal(r.C);
  r.step.factorize(r.B, "the low-rank filter's step C·M");
  r.minus.factorize(SpMat(r.B - Cd), "the low-rank filter's reference C·M − C (dt·K: conduction and losses)");
  r.plus.factorize(SpMat(r.B + Cd), "the low-rank filter's reference C·M + C");
}

void LowRankFilter::predict(const SpMat& M, const VectorXd& W, const VectorXd& mean) {
  const int n = size();
  if (M.rows() != n || M.cols() != n || W.size() != n || mean.size() != n)
    throw InputError("predict: M, W and the mean must match the state size " + std::to_string(n));
  if (!(W.array() >= 0).all()) throw InputError("predict: the process noise W must be ≥ 0");
  if (n == 0) return;
  // The same step again on an unchanged state (a time-invariant model):
  // the reference stays, and so does the increment once it was found
  // between two equal references.
  const bool unchanged = reference_current_ && last_W_.size() == n && last_W_ == W && detail::same_matrix(M, last_M_);
  std::shared_ptr<Reference> fresh;
  if (unchanged) {
    fresh = ref_;
  } else {
    fresh = spare_ ? spare_ : std::make_shared<Reference>();
    spare_.reset();
    rebuild_reference(M, W, *fresh);
    steady_valid_ = false;
  }
  const Reference& nr = *fresh;
  std::vector<int> new_map(static_cast<size_t>(n), -1);
  for (int a = 0; a < nr.n; ++a) new_map[static_cast<size_t>(nr.coupled[static_cast<size_t>(a)])] = a;
  // M⁻¹ X and M⁻ᵀ X: B⁻¹ C X and C B⁻¹ X on the coupled rows, X elsewhere.
  const auto solve_M = [&](const MatrixXd& X, bool transposed) {
    if (nr.n == n)  // every point coupled: no gathering
      return transposed ? MatrixXd(nr.C.asDiagonal() * nr.step.solve(X)) : MatrixXd(nr.step.solve(MatrixXd(nr.C.asDiagonal() * X)));
    MatrixXd out = X;
    if (nr.n == 0) return out;
    MatrixXd Xc(nr.n, X.cols());
    for (int a = 0; a < nr.n; ++a) Xc.row(a) = X.row(nr.coupled[static_cast<size_t>(a)]);
    if (!transposed) Xc = nr.C.asDiagonal() * Xc;
    Xc = nr.step.solve(Xc);
    if (transposed) Xc = nr.C.asDiagonal() * Xc;
    for (int a = 0; a < nr.n; ++a) out.row(nr.coupled[static_cast<size_t>(a)]) = Xc.row(a);
    return out;
  };
  // The new reference's independent points: what the old gave them plus W
  // (M leaves them alone), so that the increment is 0 on them.
  VectorXd new_h = VectorXd::Zero(n);
  {
    const bool need = std::any_of(new_map.begin(), new_map.end(), [](int c) { return c < 0; });
    if (need) {
      const VectorXd old = reference_variances();
      for (int i = 0; i < n; ++i)
        if (new_map[static_cast<size_t>(i)] < 0) new_h[i] = old[i] + W[i];
    }
  }
  const auto new_reference_times = [&](const MatrixXd& X) {
    if (nr.n == n) return nr.times(X);
    MatrixXd out(X.rows(), X.cols());
    MatrixXd Xc(nr.n, X.cols());
    for (int a = 0; a < nr.n; ++a) Xc.row(a) = X.row(nr.coupled[static_cast<size_t>(a)]);
    const MatrixXd Yc = nr.n > 0 ? nr.times(Xc) : Xc;
    for (int i = 0; i < n; ++i) {
      const int c = new_map[static_cast<size_t>(i)];
      out.row(i) = c >= 0 ? MatrixXd(Yc.row(c)) : MatrixXd(new_h[i] * X.row(i));
    }
    return out;
  };
  // The scale: the predicted variances, bounded by the reference less the
  // propagated deficit and by the last variances plus the step's noise
  // (the reference can exceed the belief by orders of magnitude where the
  // deficit cancels most of it: fresh points under the torch's noise).
  const VectorXd before = marginal_variances();
  const auto t0 = Clock::now();
  MatrixXd Up = U_.cols() > 0 ? solve_M(U_, false) : MatrixXd(n, 0);
  VectorXd g(n);
  {
    const VectorXd& pv = nr.n > 0 ? nr.variances() : VectorXd();
    for (int i = 0; i < n; ++i) {
      const int c = new_map[static_cast<size_t>(i)];
      g[i] = c >= 0 ? pv[c] : new_h[i];
    }
    if (Up.cols() > 0) g -= Up.array().square().matrix() * s_;
    g = g.cwiseMin(before + W).cwiseMax(1e-12 * before.maxCoeff()).cwiseSqrt();
  }
  // The scaled increment Ê X = g⁻¹ ∘ [P*_new − M⁻¹ (P_ref + W) M⁻ᵀ] (g⁻¹ ∘ X).
  VectorXd gi = g.cwiseInverse();
  const auto increment = [&](const MatrixXd& X) {
    const MatrixXd Xs = gi.asDiagonal() * X;
    MatrixXd V = solve_M(Xs, true);
    V = reference_times(V) + W.asDiagonal() * V;
    MatrixXd out = new_reference_times(Xs) - solve_M(V, false);
    return MatrixXd(gi.asDiagonal() * out);
  };
  // Randomized range finder, blocks of 16 probes until a block's residual
  // is below the tolerance (‖(I − QQᵀ) Ê ω‖ ≈ ‖(I − QQᵀ) Ê‖_F for ω ~ N(0, I)).
  MatrixXd Q(n, 0), T(0, 0);
  if (unchanged && steady_valid_) {
    Q = gi.asDiagonal() * steady_cols_;  // g∘Q of an earlier step, in this step's scale
    T = steady_T_;
  } else {
    std::mt19937_64 rng(static_cast<std::uint64_t>(options_.seed) * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(summary_.predictions));
    std::normal_distribution<double> normal;
    const int block = 16;
    const int cap = std::min(n, options_.max_rank);
    while (Q.cols() < cap) {
      // The first block small: on a model that did not change it finds nothing.
      MatrixXd Om(n, std::min<Eigen::Index>(Q.cols() == 0 ? 8 : block, cap - Q.cols()));
      for (Eigen::Index j = 0; j < Om.cols(); ++j)
        for (int i = 0; i < n; ++i) Om(i, j) = normal(rng);
      MatrixXd Y = increment(Om);
      MatrixXd R = Y;
      for (int pass = 0; pass < 2 && Q.cols() > 0; ++pass) R -= Q * (Q.transpose() * R);
      double worst = 0;
      for (Eigen::Index j = 0; j < R.cols(); ++j) worst = std::max(worst, R.col(j).norm());
      if (worst <= options_.tolerance) break;
      const MatrixXd Qn = orthonormal_complement(Q, Y, 1e-3 * options_.tolerance);
      if (Qn.cols() == 0) break;
      MatrixXd Q2(n, Q.cols() + Qn.cols());
      Q2 << Q, Qn;
      Q = std::move(Q2);
    }
    T.resize(Q.cols(), Q.cols());
    if (Q.cols() > 0) {
      const MatrixXd EQ = increment(Q);
      T = Q.transpose() * EQ;
      T = 0.5 * (T + T.transpose()).eval();
    }
    if (unchanged) {  // between two equal references: the increment of every such step
      steady_cols_ = g.asDiagonal() * Q, steady_T_ = T;
      steady_valid_ = true;
    }
  }
  summary_.increment_seconds += since(t0);
  summary_.last_increment = static_cast<int>(Q.cols());
  summary_.largest_increment = std::max(summary_.largest_increment, summary_.last_increment);
  summary_.increment_columns += summary_.last_increment;
  // The deficit D⁺ = M⁻¹ D M⁻ᵀ + E, so that P⁺ = M⁻¹ (P + W) M⁻ᵀ = P*_new − D⁺.
  if (!unchanged) {
    spare_ = std::move(ref_);
    ref_ = std::move(fresh);
  }
  reference_current_ = true;
  map_ = std::move(new_map);
  h_ = new_h;
  last_M_ = M, last_W_ = W;
  x_ = mean;
  ++summary_.predictions;
  if (Q.cols() == 0) {  // nothing to add: M⁻¹ D M⁻ᵀ is exact, its rank unchanged
    U_ = std::move(Up);
    return;
  }
  MatrixXd A(n, Up.cols() + Q.cols());
  A << gi.asDiagonal() * Up, Q;
  MatrixXd core = MatrixXd::Zero(A.cols(), A.cols());
  core.topLeftCorner(Up.cols(), Up.cols()) = s_.asDiagonal();
  core.bottomRightCorner(Q.cols(), Q.cols()) = T;
  recompress(A, core, g);
}

void LowRankFilter::recompress(const MatrixXd& A, const MatrixXd& T, const VectorXd& g) {
  const auto t0 = Clock::now();
  const Eigen::Index n = A.rows(), p = A.cols();
  if (p == 0) {
    U_.resize(n, 0), s_.resize(0);
    return;
  }
  // A = Q R through the Gram matrix: AᵀA = V Λ Vᵀ, R = Λ^½ Vᵀ on Λ's
  // significant part; the core R T Rᵀ's eigenpairs above the tolerance.
  MatrixXd G = MatrixXd::Zero(p, p);
  detail::blas::syrk_lower_transposed(1.0, A, 0.0, G);
  G = G.selfadjointView<Eigen::Lower>();
  const Eigen::SelfAdjointEigenSolver<MatrixXd> eg(G);
  const double top = std::max(eg.eigenvalues().maxCoeff(), 0.0);
  std::vector<Eigen::Index> keep;
  for (Eigen::Index i = 0; i < p; ++i)
    if (eg.eigenvalues()[i] > 1e-13 * top) keep.push_back(i);
  const auto k = static_cast<Eigen::Index>(keep.size());
  if (k == 0) {  // the columns are all zero: no deficit
    U_.resize(n, 0), s_.resize(0);
    summary_.recompress_seconds += since(t0);
    return;
  }
  MatrixXd Rt(p, k), Rinv(p, k);  // columns: V_i λ_i^½ and V_i λ_i^-½
  for (Eigen::Index a = 0; a < k; ++a) {
    const double l = eg.eigenvalues()[keep[static_cast<size_t>(a)]];
    Rt.col(a) = eg.eigenvectors().col(keep[static_cast<size_t>(a)]) * std::sqrt(l);
    Rinv.col(a) = eg.eigenvectors().col(keep[static_cast<size_t>(a)]) / std::sqrt(l);
  }
  const MatrixXd core = Rt.transpose() * T * Rt;
  const Eigen::SelfAdjointEigenSolver<MatrixXd> ec(0.5 * (core + core.transpose()));
  std::vector<Eigen::Index> order;
  for (Eigen::Index i = 0; i < k; ++i)
    if (std::abs(ec.eigenvalues()[i]) > options_.tolerance) order.push_back(i);
  std::sort(order.begin(), order.end(),
            [&](Eigen::Index a, Eigen::Index b) { return std::abs(ec.eigenvalues()[a]) > std::abs(ec.eigenvalues()[b]); });
  if (static_cast<int>(order.size()) > options_.max_rank) order.resize(static_cast<size_t>(options_.max_rank));
  const auto r = static_cast<Eigen::Index>(order.size());
  MatrixXd Vc(k, r);
  s_.resize(r);
  for (Eigen::Index a = 0; a < r; ++a) {
    Vc.col(a) = ec.eigenvectors().col(order[static_cast<size_t>(a)]);
    s_[a] = ec.eigenvalues()[order[static_cast<size_t>(a)]];
  }
  // U = g ∘ (A R⁻¹ Vc): Q = A R⁻¹ has orthonormal columns.
  const MatrixXd coef = Rinv * Vc;
  MatrixXd U(n, r);
  detail::blas::gemm('N', 'N', 1.0, A, coef, 0.0, U);
  U_ = g.asDiagonal() * U;
  summary_.recompress_seconds += since(t0);
}

void LowRankFilter::update(const SpMat& C, const VectorXd& V, const VectorXd& z) {
  const int n = size();
  const auto m = C.rows();
  if (C.cols() != n || V.size() != m || z.size() != m)
    throw InputError("update: C must be m × " + std::to_string(n) + " with one variance and one measurement per row");
  for (Eigen::Index a = 0; a < m; ++a) {
    if (!std::isfinite(z[a])) throw InputError("update: measurement " + std::to_string(a) + " is not finite");
    if (!(V[a] > 0)) throw InputError("update: measurement " + std::to_string(a) + " has variance " + std::to_string(V[a]) + ", expected > 0");
  }
  if (m == 0) return;
  const MatrixXd Ct = MatrixXd(SpMat(C.transpose()));
  MatrixXd F = reference_times(Ct);  // P Cᵀ
  if (U_.cols() > 0) F.noalias() -= U_ * (s_.asDiagonal() * (U_.transpose() * Ct));
  MatrixXd S = C * F;
  S = 0.5 * (S + S.transpose()).eval();
  S.diagonal() += V;
  const Eigen::LLT<MatrixXd> llt(S);
  if (llt.info() != Eigen::Success) throw NumericalError("update: the innovation covariance C P Cᵀ + V is not positive definite");
  x_ += F * llt.solve(VectorXd(z - C * x_));
  // D + F S⁻¹ Fᵀ: columns F L⁻ᵀ with weight 1; the scale is the posterior
  // variances (the truncation must be small against what is left).
  const MatrixXd Fl = llt.matrixL().solve(F.transpose()).transpose();
  const VectorXd prior = marginal_variances();
  const VectorXd g = (prior - Fl.array().square().matrix().rowwise().sum()).cwiseMax(1e-12 * prior.maxCoeff()).cwiseSqrt();
  const VectorXd gi = g.cwiseInverse();
  MatrixXd A(n, U_.cols() + Fl.cols());
  A << gi.asDiagonal() * U_, gi.asDiagonal() * Fl;
  MatrixXd core = MatrixXd::Zero(A.cols(), A.cols());
  core.topLeftCorner(U_.cols(), U_.cols()) = s_.asDiagonal();
  core.bottomRightCorner(Fl.cols(), Fl.cols()).setIdentity();
  recompress(A, core, g);
}

MatrixXd LowRankFilter::covariance_block(const std::vector<int>& indices) const {
  const auto k = static_cast<Eigen::Index>(indices.size());
  MatrixXd E = MatrixXd::Zero(size(), k);
  for (Eigen::Index a = 0; a < k; ++a) {
    const int i = indices[static_cast<size_t>(a)];
    if (i < 0 || i >= size()) throw InputError("covariance_block: index " + std::to_string(i) + " is outside the state of " + std::to_string(size()));
    E(i, a) = 1;
  }
  const MatrixXd PE = covariance_times(E);
  return gather_rows(PE, indices);
}

MatrixXd LowRankFilter::covariance_times(const MatrixXd& R) const {
  if (R.rows() != size()) throw InputError("covariance_times: R has " + std::to_string(R.rows()) + " rows, the state " + std::to_string(size()));
  MatrixXd out = reference_times(R);
  if (U_.cols() > 0) out.noalias() -= U_ * (s_.asDiagonal() * (U_.transpose() * R));
  return out;
}

void LowRankFilter::shift_mean(const VectorXd& delta) {
  if (delta.size() != size()) throw InputError("shift_mean: delta has " + std::to_string(delta.size()) + " entries, the state " + std::to_string(size()));
  x_ += delta;
}

// In the reference's extended space (its coupled points, then the state's
// independent points), P_ext = blockdiag(P*, diag h) − U_ext s U_extᵀ; the
// state's P is P_ext's marginal on the points the state maps to. With Yb
// = blockdiag((P*)⁻¹, diag 1/h) and Z = s⁻¹ − U_extᵀ Yb U_ext, Woodbury
// gives Y_ext = Yb + Yb U_ext Z⁻¹ U_extᵀ Yb. For e (0 on the unknown set u:
// the reference's dropped points and the state's unknown entries) returns
// e_kᵀ (P_kk)⁻¹ e_k = eᵀ Y e − y_uᵀ (Y_uu)⁻¹ y_u, y = Y_ext e; with
// `log_det_p`, log det P_kk for the state's own points = log det P_ext +
// log det Y_dd (d: the dropped points).
double LowRankFilter::marginal_quadratic(const VectorXd& e, const std::vector<char>& unknown, double* log_det_p) const {
  const Reference& r = *ref_;
  const int n = size();
  std::vector<int> ext(static_cast<size_t>(n));  // state index → extended index
  int ne = r.n;
  std::vector<double> hvals;
  std::vector<char> mapped(static_cast<size_t>(r.n), 0);
  for (int i = 0; i < n; ++i) {
    const int c = map_[static_cast<size_t>(i)];
    if (c >= 0) ext[static_cast<size_t>(i)] = c, mapped[static_cast<size_t>(c)] = 1;
    else ext[static_cast<size_t>(i)] = ne++, hvals.push_back(h_[i]);
  }
  // Yb (both triangles).
  std::vector<Eigen::Triplet<double>> t;
  if (r.n > 0) {
    const SpMat& Y = r.precision();
    for (int j = 0; j < Y.outerSize(); ++j)
      for (SpMat::InnerIterator it(Y, j); it; ++it) t.emplace_back(static_cast<int>(it.row()), j, it.value());
  }
  for (size_t a = 0; a < hvals.size(); ++a) t.emplace_back(r.n + static_cast<int>(a), r.n + static_cast<int>(a), 1.0 / hvals[a]);
  SpMat Yb(ne, ne);
  Yb.setFromTriplets(t.begin(), t.end());
  const Eigen::Index rk = U_.cols();
  MatrixXd Ue = MatrixXd::Zero(ne, rk);
  VectorXd ee = VectorXd::Zero(ne);
  std::vector<char> u(static_cast<size_t>(ne), 0), dropped(static_cast<size_t>(ne), 0);
  for (int c = 0; c < r.n; ++c)
    if (!mapped[static_cast<size_t>(c)]) u[static_cast<size_t>(c)] = dropped[static_cast<size_t>(c)] = 1;
  for (int i = 0; i < n; ++i) {
    const int k = ext[static_cast<size_t>(i)];
    if (rk > 0) Ue.row(k) = U_.row(i);
    if (unknown[static_cast<size_t>(i)]) u[static_cast<size_t>(k)] = 1;
    else ee[k] = e[i];
  }
  const MatrixXd YU = Yb * Ue;
  Eigen::PartialPivLU<MatrixXd> Zlu;
  if (rk > 0) {
    MatrixXd Z = -(Ue.transpose() * YU);
    Z.diagonal() += s_.cwiseInverse();
    Zlu.compute(Z);
  }
  const auto Y_times = [&](const VectorXd& v) {
    VectorXd y = Yb * v;
    if (rk > 0) y += YU * Zlu.solve(VectorXd(YU.transpose() * v));
    return y;
  };
  const VectorXd y = Y_times(ee);
  double q = ee.dot(y);
  // The block of Y_ext on a set: its sparse part factored, Woodbury for the rest.
  const auto block = [&](const std::vector<char>& set, double* log_det, const VectorXd* rhs) {
    std::vector<int> idx;
    for (int k = 0; k < ne; ++k)
      if (set[static_cast<size_t>(k)]) idx.push_back(k);
    if (idx.empty()) return 0.0;
    std::vector<int> pos(static_cast<size_t>(ne), -1);
    for (size_t a = 0; a < idx.size(); ++a) pos[static_cast<size_t>(idx[a])] = static_cast<int>(a);
    std::vector<Eigen::Triplet<double>> tb;
    for (int j : idx)
      for (SpMat::InnerIterator it(Yb, j); it; ++it)
        if (pos[static_cast<size_t>(it.row())] >= pos[static_cast<size_t>(j)] && pos[static_cast<size_t>(it.row())] >= 0)
          tb.emplace_back(pos[static_cast<size_t>(it.row())], pos[static_cast<size_t>(j)], it.value());
    const auto m = static_cast<int>(idx.size());
    SpMat A(m, m);
    A.setFromTriplets(tb.begin(), tb.end());
    detail::SparseCholesky f;
    f.factorize(A, "the low-rank filter's precision on the marginalized points");
    // Y_uu = A + V Z⁻¹ Vᵀ, V = YU on the set.
    MatrixXd Vs(m, rk);
    for (int a = 0; a < m; ++a) Vs.row(a) = YU.row(idx[static_cast<size_t>(a)]);
    const MatrixXd AiV = rk > 0 ? f.solve(Vs) : MatrixXd(m, 0);
    Eigen::PartialPivLU<MatrixXd> inner;
    MatrixXd Zs;
    if (rk > 0) {
      Zs = Zlu.solve(MatrixXd::Identity(rk, rk));  // Z⁻¹
      inner.compute(MatrixXd(MatrixXd::Identity(rk, rk) + Zs * Vs.transpose() * AiV));
    }
    if (log_det) *log_det = f.log_det() + (rk > 0 ? std::log(std::abs(inner.determinant())) : 0.0);
    if (!rhs) return 0.0;
    VectorXd b(m);
    for (int a = 0; a < m; ++a) b[a] = (*rhs)[idx[static_cast<size_t>(a)]];
    // (A + V Zi Vᵀ)⁻¹ b = A⁻¹b − A⁻¹V (I + Zi Vᵀ A⁻¹ V)⁻¹ Zi Vᵀ A⁻¹ b.
    VectorXd x = f.solve(b);
    if (rk > 0) x -= AiV * inner.solve(VectorXd(Zs * (Vs.transpose() * x)));
    return b.dot(x);
  };
  q -= block(u, nullptr, &y);
  if (log_det_p) {
    // log det P_ext = −log det Yb + log det(I − s Uᵀ Yb U).
    double ld = -(r.n > 0 ? r.log_det_precision() : 0.0);
    for (double hv : hvals) ld += std::log(hv);
    if (rk > 0) {
      MatrixXd I2 = MatrixXd::Identity(rk, rk) - s_.asDiagonal() * (Ue.transpose() * YU);
      ld += std::log(std::abs(Eigen::PartialPivLU<MatrixXd>(I2).determinant()));
    }
    double ldd = 0;
    block(dropped, &ldd, nullptr);
    *log_det_p = ld + ldd;
  }
  return q;
}

double LowRankFilter::nees(const VectorXd& x_true) const {
  if (x_true.size() != size()) throw InputError("nees: the true state has " + std::to_string(x_true.size()) + " entries, the state " + std::to_string(size()));
  std::vector<char> unknown(static_cast<size_t>(size()), 0);
  VectorXd e = VectorXd::Zero(size());
  for (int i = 0; i < size(); ++i) {
    if (std::isfinite(x_true[i])) e[i] = x_true[i] - x_[i];
    else unknown[static_cast<size_t>(i)] = 1;
  }
  return marginal_quadratic(e, unknown, nullptr);
}

double LowRankFilter::log_det_information() const {
  double ld = 0;
  marginal_quadratic(VectorXd::Zero(size()), std::vector<char>(static_cast<size_t>(size()), 0), &ld);
  return -ld;
}

FilterState LowRankFilter::checkpoint() const {
  FilterState s;
  s.kind = "lowrank";
  s.mean = x_;
  s.covariance.resize(size() + 1, U_.cols());
  s.covariance.topRows(size()) = U_;
  s.covariance.bottomRows(1) = s_.transpose();
  s.information = last_M_;
  s.noise = last_W_;
  s.reference.resize(size(), 2);
  for (int i = 0; i < size(); ++i) s.reference(i, 0) = map_[static_cast<size_t>(i)], s.reference(i, 1) = h_[i];
  s.random_state = std::to_string(summary_.predictions);
  return s;
}

void LowRankFilter::restore(const FilterState& state) {
  if (state.kind != "lowrank") throw InputError("LowRankFilter::restore: the state is of a " + state.kind + " filter");
  const auto n = state.mean.size();
  if (state.covariance.rows() != n + 1 || state.reference.rows() != n || state.reference.cols() != 2)
    throw InputError("LowRankFilter::restore: the deficit is " + std::to_string(state.covariance.rows()) + " × " +
                     std::to_string(state.covariance.cols()) + " and the reference " + std::to_string(state.reference.rows()) +
                     " × " + std::to_string(state.reference.cols()) + ", expected " + std::to_string(n + 1) + " rows and " +
                     std::to_string(n) + " × 2 for a state of " + std::to_string(n));
  if (!state.mean.allFinite() || !state.covariance.allFinite() || !state.reference.allFinite() || !state.noise.allFinite())
    throw InputError("LowRankFilter::restore: the mean, the deficit, the reference and the noise must be finite");
  if (state.information.rows() != state.information.cols() || state.noise.size() != state.information.rows())
    throw InputError("LowRankFilter::restore: the last step matrix is " + std::to_string(state.information.rows()) + " × " +
                     std::to_string(state.information.cols()) + " with " + std::to_string(state.noise.size()) + " noise entries");
  auto ref = std::make_shared<Reference>();
  if (state.information.rows() > 0) rebuild_reference(state.information, state.noise, *ref);
  std::vector<int> map(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    const double c = state.reference(i, 0);
    if (c != std::floor(c) || c < -1 || c >= ref->n)
      throw InputError("LowRankFilter::restore: point " + std::to_string(i) + " maps to " + std::to_string(c) + " in a reference of " + std::to_string(ref->n));
    if (c < 0 && !(state.reference(i, 1) > 0))
      throw InputError("LowRankFilter::restore: point " + std::to_string(i) + " has reference variance " + std::to_string(state.reference(i, 1)) + ", expected > 0");
    map[static_cast<size_t>(i)] = static_cast<int>(c);
  }
  long count = 0;
  try {
    count = std::stol(state.random_state);
  } catch (const std::exception&) {
    throw InputError("LowRankFilter::restore: the prediction count '" + state.random_state + "' is not a number");
  }
  x_ = state.mean;
  U_ = state.covariance.topRows(n);
  s_ = state.covariance.bottomRows(1).transpose();
  h_ = state.reference.col(1);
  map_ = std::move(map);
  ref_ = std::move(ref);
  last_M_ = state.information, last_W_ = state.noise;
  summary_ = LowRankSummary{};
  summary_.predictions = count;
  spare_.reset();
  reference_current_ = false, steady_valid_ = false;
}

}  // namespace fieldsense::filter
