#include "fieldsense/filter/ensemble_kalman_filter.h"

#include <Eigen/SparseLU>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "cholmod_cholesky.h"
#include "sparse_equal.h"
#include "fieldsense/error.h"
#include "fieldsense/filter/ring_pattern.h"

namespace fieldsense::filter {
namespace {

using SpMat = Eigen::SparseMatrix<double>;

// Rows `keep` (ascending) of an n-row selection: S (k × n).
SpMat selection(const std::vector<int>& keep, int n) {
  SpMat S(static_cast<Eigen::Index>(keep.size()), n);
  std::vector<Eigen::Triplet<double>> t;
  for (size_t a = 0; a < keep.size(); ++a) t.emplace_back(static_cast<int>(a), keep[a], 1.0);
  S.setFromTriplets(t.begin(), t.end());
  return S;
}

}  // namespace

struct EnsembleKalmanFilter::StepFactor {
  SpMat M;
  Eigen::SparseLU<SpMat, Eigen::COLAMDOrdering<int>> lu;
};

void EnsembleOptions::validate() const { check_fields("filter", *this); }

EnsembleKalmanFilter::EnsembleKalmanFilter(const EnsembleOptions& options)
    : options_(options), A_(0, options.members), graph_(0, 0), rng_(static_cast<std::uint64_t>(options.seed)) {
  options_.validate();
}

Eigen::MatrixXd EnsembleKalmanFilter::draw(Eigen::Index rows, bool exact) {
  const int N = options_.members;
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixXd X(rows, N);
  for (Eigen::Index i = 0; i < rows; ++i)
    for (int a = 0; a < N; ++a) X(i, a) = normal(rng_);
  X.colwise() -= X.rowwise().mean();
  if (exact)
    for (Eigen::Index i = 0; i < rows; ++i) {
      const double var = X.row(i).squaredNorm() / (N - 1);
      if (var > 0) X.row(i) /= std::sqrt(var);
    }
  return X;
}

const SpMat& EnsembleKalmanFilter::taper() const {
  if (taper_valid_) return taper_;
  const int n = size();
  if (options_.radius == 0) {  // no localization: ρ ≡ 1
    Eigen::MatrixXd ones = Eigen::MatrixXd::Ones(n, n);
    taper_ = ones.sparseView(0.0, 0.0);
  } else {
    // ρ = D^-½ B Bᵀ D^-½ with B_ik = b(d(i, k)), b(d) = max(0, 1 − d / c):
    // the normalized self-convolution of a compact bump on the graph, as
    // Gaspari & Cohn built their taper in R³. A Gram matrix, so positive
    // semi-definite on any graph (GC's formula of the graph distance is
    // not: an indefinite ρ ∘ P on the AM part's graph), zero from 2c on.
    const int reach = static_cast<int>(std::ceil(options_.radius)) - 1;  // the largest d with b(d) > 0
    SpMat B = ring_distances(graph_, std::max(reach, 0));
    for (Eigen::Index e = 0; e < B.nonZeros(); ++e) B.valuePtr()[e] = 1.0 - B.valuePtr()[e] / options_.radius;
    taper_ = SpMat(B * SpMat(B.transpose()));
    const Eigen::VectorXd d = taper_.diagonal().cwiseSqrt().cwiseInverse();
    taper_ = d.asDiagonal() * taper_ * d.asDiagonal();
    taper_.makeCompressed();
  }
  taper_valid_ = true;
  return taper_;
}

void EnsembleKalmanFilter::add_variables(const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) {
  const Eigen::Index n = x_.size(), m = mean.size();
  if (variance.size() != m || !(variance.array() > 0).all())
    throw InputError("add_variables: variances must be > 0, one per mean");
  x_.conservativeResize(n + m);
  x_.tail(m) = mean;
  Eigen::MatrixXd A(n + m, options_.members);
  A.topRows(n) = A_;
  A.bottomRows(m) = variance.cwiseSqrt().asDiagonal() * draw(m, true);
  A_ = std::move(A);
  graph_.conservativeResize(n + m, n + m);  // the new points unconnected until the next M
  graph_.makeCompressed();
  taper_valid_ = false;
}

void EnsembleKalmanFilter::remove_variables(const std::vector<int>& indices) {
  if (indices.empty()) return;
  const std::vector<int> keep = kept_entries(indices, size());
  const SpMat S = selection(keep, size());
  x_ = Eigen::VectorXd(x_(keep));
  A_ = Eigen::MatrixXd(A_(keep, Eigen::all));
  graph_ = SpMat(S * graph_ * S.transpose());
  graph_.makeCompressed();
  taper_valid_ = false;
}

void EnsembleKalmanFilter::reset_variables(const std::vector<int>& indices, const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) {
  check_reset(indices, mean, variance, size());
  const Eigen::MatrixXd fresh = draw(static_cast<Eigen::Index>(indices.size()), true);
  for (size_t a = 0; a < indices.size(); ++a) {
    const auto ai = static_cast<Eigen::Index>(a);
    x_[indices[a]] = mean[ai];
    A_.row(indices[a]) = std::sqrt(variance[ai]) * fresh.row(ai);
  }
}

void EnsembleKalmanFilter::predict(const SpMat& M, const Eigen::VectorXd& W, const Eigen::VectorXd& mean) {
  if (M.rows() != size() || M.cols() != size() || W.size() != size() || mean.size() != size())
    throw InputError("predict: M, W and the mean must match the state size " + std::to_string(size()));
  if (!(W.array() >= 0).all()) throw InputError("predict: the process noise W must be ≥ 0");
  SpMat Mc = M;
  Mc.makeCompressed();
  if (!step_ || !detail::same_matrix(Mc, step_->M)) {
    auto f = std::make_shared<StepFactor>();
    f->M = Mc;
    f->lu.compute(f->M);
    if (f->lu.info() != Eigen::Success) throw NumericalError("ensemble filter predict: LU of M failed");
    step_ = std::move(f);
  }
  if (!detail::same_pattern(Mc, graph_)) {
    graph_ = Mc;
    taper_valid_ = false;
  }
  Eigen::MatrixXd B = A_ + W.cwiseSqrt().asDiagonal() * draw(size(), false);
  A_ = options_.inflation * step_->lu.solve(B);
  x_ = mean;
}

void EnsembleKalmanFilter::update(const SpMat& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z) {
  check_measurement(C, V, z, size());
  if (C.rows() == 0) return;
  const int N = options_.members;
  const SpMat Ct = C.transpose();  // column j: the points row j measures
  const SpMat& rho = taper();
  std::vector<double> local(static_cast<size_t>(size()), 0.0);
  std::vector<int> support;
  Eigen::RowVectorXd HA(N);
  for (int j = 0; j < Ct.outerSize(); ++j) {
    HA.setZero();
    double hx = 0;
    support.clear();
    for (SpMat::InnerIterator it(Ct, j); it; ++it) {
      const auto k = it.row();
      HA += it.value() * A_.row(k);
      hx += it.value() * x_[k];
      // The row's taper: the largest of its points' (their nearest).
      for (SpMat::InnerIterator r(rho, k); r; ++r) {
        double& w = local[static_cast<size_t>(r.row())];
        if (w == 0) support.push_back(static_cast<int>(r.row()));
        w = std::max(w, r.value());
      }
    }
    const double sf = HA.squaredNorm() / (N - 1), s = sf + V[j];
    const double alpha = 1.0 / (1.0 + std::sqrt(V[j] / s));  // the square-root filter's anomaly gain factor
    const double innovation = z[j] - hx;
    for (int i : support) {
      double& w = local[static_cast<size_t>(i)];
      const double K = w * A_.row(i).dot(HA) / ((N - 1) * s);
      x_[i] += K * innovation;
      A_.row(i) -= (alpha * K) * HA;
      w = 0;
    }
  }
}

Eigen::VectorXd EnsembleKalmanFilter::marginal_variances() const {
  return A_.rowwise().squaredNorm() / (options_.members - 1);
}

Eigen::MatrixXd EnsembleKalmanFilter::covariance_block(const std::vector<int>& idx) const {
  const auto k = static_cast<Eigen::Index>(idx.size());
  const Eigen::MatrixXd Ai = A_(idx, Eigen::all);
  Eigen::MatrixXd B = Ai * Ai.transpose() / (options_.members - 1);
  const SpMat& rho = taper();
  for (Eigen::Index b = 0; b < k; ++b)
    for (Eigen::Index a = 0; a < k; ++a) B(a, b) *= rho.coeff(idx[static_cast<size_t>(a)], idx[static_cast<size_t>(b)]);
  return B;
}

SpMat EnsembleKalmanFilter::tapered_covariance() const {
  SpMat P = taper();
  const double scale = 1.0 / (options_.members - 1);
  for (int j = 0; j < P.outerSize(); ++j)
    for (SpMat::InnerIterator it(P, j); it; ++it) it.valueRef() *= scale * A_.row(it.row()).dot(A_.row(j));
  return P;
}

Eigen::MatrixXd EnsembleKalmanFilter::covariance_times(const Eigen::MatrixXd& R) const {
  if (R.rows() != size()) throw InputError("covariance_times: R has " + std::to_string(R.rows()) + " rows, the state " + std::to_string(size()));
  return tapered_covariance() * R;
}

double EnsembleKalmanFilter::log_det_information() const {
  detail::SparseCholesky chol;
  chol.factorize(tapered_covariance(), "the ensemble filter's tapered covariance");
  return -chol.log_det();
}

double EnsembleKalmanFilter::nees(const Eigen::VectorXd& x_true) const {
  const std::vector<int> known = known_entries(x_true, size());
  SpMat P = tapered_covariance();
  Eigen::VectorXd e = x_true - x_;
  if (static_cast<int>(known.size()) < size()) {
    const SpMat S = selection(known, size());
    P = S * P * S.transpose();
    e = Eigen::VectorXd(e(known));
  }
  detail::SparseCholesky chol;
  chol.factorize(P, "the ensemble filter's tapered covariance");
  return e.dot(chol.solve(e));
}

void EnsembleKalmanFilter::shift_mean(const Eigen::VectorXd& delta) {
  if (delta.size() != size()) throw InputError("shift_mean: delta has " + std::to_string(delta.size()) + " entries, the state " + std::to_string(size()));
  x_ += delta;
}

FilterState EnsembleKalmanFilter::checkpoint() const {
  FilterState s;
  s.kind = "ensemble";
  s.mean = x_;
  s.covariance = A_;
  s.information = graph_;
  std::ostringstream rng;
  rng << rng_;
  s.random_state = rng.str();
  return s;
}

void EnsembleKalmanFilter::restore(const FilterState& state) {
  if (state.kind != "ensemble") throw InputError("EnsembleKalmanFilter::restore: the state is of a " + state.kind + " filter");
  const Eigen::Index n = state.mean.size();
  if (state.covariance.rows() != n || state.covariance.cols() != options_.members)
    throw InputError("EnsembleKalmanFilter::restore: the anomalies are " + std::to_string(state.covariance.rows()) + " × " +
                     std::to_string(state.covariance.cols()) + ", expected " + std::to_string(n) + " × " +
                     std::to_string(options_.members) + " (filter.ensemble_members)");
  if (state.information.rows() != n || state.information.cols() != n)
    throw InputError("EnsembleKalmanFilter::restore: the graph is " + std::to_string(state.information.rows()) + " × " +
                     std::to_string(state.information.cols()) + ", expected " + std::to_string(n) + " × " + std::to_string(n));
  if (!state.mean.allFinite() || !state.covariance.allFinite())
    throw InputError("EnsembleKalmanFilter::restore: the mean or the anomalies are not finite");
  std::istringstream rng(state.random_state);
  std::mt19937_64 g;
  rng >> g;
  if (rng.fail()) throw InputError("EnsembleKalmanFilter::restore: the generator's state does not parse");
  x_ = state.mean;
  A_ = state.covariance;
  graph_ = state.information;
  graph_.makeCompressed();
  rng_ = g;
  step_.reset();
  taper_valid_ = false;
}

}  // namespace fieldsense::filter
