#include "fieldsense/filter/innovation.h"
#include "fieldsense/filter/statistics.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "fieldsense/error.h"

namespace fieldsense::filter {

double Innovation::log_likelihood() const {
  return -0.5 * (nis + log_det_S + static_cast<double>(dof()) * std::log(2 * std::numbers::pi));
}

Innovation innovation(const Filter& belief, const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z) {
  const int n = belief.size();
  check_measurement(C, V, z, n);
  // The state indices C touches, and C restricted to them.
  std::vector<int> cols;
  Eigen::SparseMatrix<double> Cc = C;
  Cc.makeCompressed();
  for (int j = 0; j < Cc.outerSize(); ++j)
    if (Cc.outerIndexPtr()[j + 1] > Cc.outerIndexPtr()[j]) cols.push_back(j);
  Eigen::MatrixXd Cs = Eigen::MatrixXd::Zero(C.rows(), static_cast<Eigen::Index>(cols.size()));
  for (size_t a = 0; a < cols.size(); ++a)
    for (Eigen::SparseMatrix<double>::InnerIterator it(Cc, cols[a]); it; ++it) Cs(it.row(), static_cast<Eigen::Index>(a)) = it.value();
  Innovation in;
  in.nu = z - C * belief.mean();
  in.V = V;
  const Eigen::MatrixXd P = cols.empty() ? Eigen::MatrixXd() : belief.covariance_block(cols);
  in.D = cols.empty() ? Eigen::MatrixXd::Zero(C.rows(), C.rows()) : Eigen::MatrixXd(Cs * P * Cs.transpose());
  Eigen::MatrixXd S = in.D;
  S.diagonal() += V;
  const Eigen::LLT<Eigen::MatrixXd> llt(S);
  if (llt.info() != Eigen::Success)
    throw NumericalError("innovation: S = C P Cᵀ + V (" + std::to_string(S.rows()) + " × " + std::to_string(S.rows()) +
                         ") is not positive definite");
  in.whitened = llt.solve(in.nu);
  in.nis = in.nu.dot(in.whitened);
  const Eigen::MatrixXd L = llt.matrixL();
  in.log_det_S = 2 * L.diagonal().array().log().sum();
  return in;
}

Eigen::VectorXd robust_measurement_variances(const Innovation& in, double dof, int iterations) {
  if (!(dof > 0)) throw InputError("robust_measurement_variances: dof = " + std::to_string(dof) + " must be > 0");
  const Eigen::Index m = in.nu.size();
  Eigen::VectorXd V = in.V;
  for (int it = 0; it < iterations && m > 0; ++it) {
    Eigen::MatrixXd S = in.D;
    S.diagonal() += V;
    const Eigen::LLT<Eigen::MatrixXd> llt(S);
    if (llt.info() != Eigen::Success) throw NumericalError("robust_measurement_variances: S is not positive definite");
    const Eigen::MatrixXd G = llt.solve(in.D).transpose();  // D S⁻¹ (S, D symmetric)
    const Eigen::VectorXd e = in.nu - G * in.nu;
    const Eigen::VectorXd p = (in.D - G * in.D).diagonal();
    V = (dof * in.V.array() + e.array().square() + p.array().max(0.0)) / (dof + 1);
  }
  return V;
}

std::pair<double, double> chi_squared_band(int dof, double p) {
  if (!(p > 0 && p < 1)) throw InputError("chi_squared_band: p = " + std::to_string(p) + " must be in (0, 1)");
  return {chi_squared_quantile(dof, 0.5 * (1 - p)), chi_squared_quantile(dof, 0.5 * (1 + p))};
}

}  // namespace fieldsense::filter
