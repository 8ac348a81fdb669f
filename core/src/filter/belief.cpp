#include "fieldsense/filter/belief.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "fieldsense/error.h"

namespace fieldsense::filter {

void check_measurement(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z, int n) {
  if (C.cols() != n)
    throw InputError("measurement: C has " + std::to_string(C.cols()) + " columns, the state " + std::to_string(n));
  if (C.rows() != z.size() || C.rows() != V.size())
    throw InputError("measurement: C has " + std::to_string(C.rows()) + " rows, z " + std::to_string(z.size()) + ", V " +
                     std::to_string(V.size()));
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    if (!std::isfinite(z[i]))
      throw InputError("measurement " + std::to_string(i) + ": z = " + std::to_string(z[i]) + " is not finite");
    if (!(std::isfinite(V[i]) && V[i] > 0))
      throw InputError("measurement " + std::to_string(i) + ": variance V = " + std::to_string(V[i]) +
                       " must be finite and > 0");
  }
}

namespace {
// A snapshot that is a copy of the whole filter.
class CloneSnapshot final : public BeliefSnapshot {
 public:
  explicit CloneSnapshot(std::unique_ptr<Filter> f) : f_(std::move(f)) {}
  const Eigen::VectorXd& mean() const override { return f_->mean(); }
  Eigen::VectorXd marginal_variances() const override { return f_->marginal_variances(); }
  double nees(const Eigen::VectorXd& x_true) const override { return f_->nees(x_true); }

 private:
  std::unique_ptr<Filter> f_;
};
}  // namespace

std::unique_ptr<const BeliefSnapshot> Filter::snapshot() const { return std::make_unique<CloneSnapshot>(clone()); }

void check_indices(const std::vector<int>& indices, int n, const char* what) {
  for (int i : indices)
    if (i < 0 || i >= n) throw InputError(std::string(what) + ": index " + std::to_string(i) + " outside the state of " + std::to_string(n));
}

Eigen::MatrixXd Filter::cross_covariance(const std::vector<int>& rows, const std::vector<int>& cols) const {
  const int n = size();
  check_indices(rows, n, "cross_covariance");
  check_indices(cols, n, "cross_covariance");
  const Eigen::Index m = static_cast<Eigen::Index>(rows.size()), k = static_cast<Eigen::Index>(cols.size());
  Eigen::MatrixXd B(m, k);
  if (m == 0 || k == 0) return B;
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(n, k);
  for (Eigen::Index a = 0; a < k; ++a) E(cols[static_cast<size_t>(a)], a) = 1.0;
  const Eigen::MatrixXd X = covariance_times(E);
  for (Eigen::Index a = 0; a < k; ++a)
    for (Eigen::Index r = 0; r < m; ++r) B(r, a) = X(rows[static_cast<size_t>(r)], a);
  return B;
}

std::vector<int> known_entries(const Eigen::VectorXd& x_true, int n) {
  if (x_true.size() != n)
    throw InputError("nees: the true state has " + std::to_string(x_true.size()) + " entries, the state " + std::to_string(n));
  std::vector<int> known;
  known.reserve(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i)
    if (std::isfinite(x_true[i])) known.push_back(i);
  if (known.empty() && n > 0) throw InputError("nees: no entry of the true state is finite");
  return known;
}

std::vector<int> kept_entries(const std::vector<int>& indices, int n) {
  std::vector<char> drop(static_cast<size_t>(n), 0);
  for (int i : indices) {
    if (i < 0 || i >= n) throw InputError("remove_variables: index " + std::to_string(i) + " outside the state of " + std::to_string(n));
    drop[static_cast<size_t>(i)] = 1;
  }
  std::vector<int> keep;
  for (int i = 0; i < n; ++i)
    if (!drop[static_cast<size_t>(i)]) keep.push_back(i);
  return keep;
}

void check_reset(const std::vector<int>& indices, const Eigen::VectorXd& mean, const Eigen::VectorXd& variance, int n) {
  if (mean.size() != static_cast<Eigen::Index>(indices.size()) || variance.size() != mean.size())
    throw InputError("reset_variables: " + std::to_string(indices.size()) + " indices, " + std::to_string(mean.size()) + " means, " +
                     std::to_string(variance.size()) + " variances; expected one mean and one variance per index");
  std::vector<char> seen(static_cast<size_t>(std::max(n, 0)), 0);
  for (size_t a = 0; a < indices.size(); ++a) {
    const int i = indices[a];
    const auto ea = static_cast<Eigen::Index>(a);
    if (i < 0 || i >= n)
      throw InputError("reset_variables: index " + std::to_string(i) + " (entry " + std::to_string(a) + ") outside the state of " +
                       std::to_string(n));
    if (seen[static_cast<size_t>(i)]++) throw InputError("reset_variables: index " + std::to_string(i) + " given twice");
    if (!std::isfinite(mean[ea]) || !(std::isfinite(variance[ea]) && variance[ea] > 0))
      throw InputError("reset_variables: variable " + std::to_string(i) + " has mean " + std::to_string(mean[ea]) + " and variance " +
                       std::to_string(variance[ea]) + "; expected finite values, variance > 0");
  }
}

}  // namespace fieldsense::filter
