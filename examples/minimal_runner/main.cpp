// Minimal external runner: proves that fieldsense::core can be found with
// find_package and driven from a project of one's own. It builds a tiny
// thermal model (a rod of 20 control points cooling at one end), runs one
// prediction and one measurement update of the sparse information filter,
// and checks the result against the exact dense Kalman filter.
#include <fieldsense/blas.h>
#include <fieldsense/filter/filter.h>
#include <fieldsense/model/thermal_network.h>
#include <fieldsense/version.h>

#include <cmath>
#include <iostream>

int main() {
  fieldsense::set_blas_threads(1);
  std::cout << "minimal_runner linked against fieldsense " << fieldsense::version() << " ("
            << fieldsense::git_commit() << ")\n"
            << "BLAS: " << fieldsense::describe(fieldsense::blas_info()) << "\n";

  // A steel rod of 20 cells, 2 mm each, convecting at its last cell.
  const int n = 20;
  fieldsense::model::ThermalNetwork rod;
  rod.ambient = 300;
  rod.resize(n);
  rod.convection = 15;
  for (int i = 0; i < n; ++i) rod.capacity[i] = 7900 * 500 * 8e-9;
  for (int i = 0; i + 1 < n; ++i) rod.links.push_back({i, i + 1, 20 * 4e-6 / 2e-3});
  rod.exposed_area[n - 1] = 4e-6;
  const Eigen::VectorXd T0 = Eigen::VectorXd::Constant(n, 1500);
  const Eigen::SparseMatrix<double> M = fieldsense::model::implicit_step_matrix(rod.jacobian(T0), 0.15);
  const Eigen::VectorXd W = Eigen::VectorXd::Constant(n, 50 * 0.15);
  const Eigen::VectorXd mean = fieldsense::model::implicit_step(rod, T0, 0.15);

  fieldsense::filter::InformationFilter sparse;
  fieldsense::filter::DenseKalmanFilter dense;
  for (fieldsense::filter::Filter* f : {static_cast<fieldsense::filter::Filter*>(&sparse),
                                        static_cast<fieldsense::filter::Filter*>(&dense)}) {
    f->add_variables(T0, Eigen::VectorXd::Constant(n, 2500));
    f->predict(M, W, mean);
    Eigen::SparseMatrix<double> C(1, n);
    C.insert(0, n - 1) = 1.0;  // a camera sees the cooling end
    f->update(C, Eigen::VectorXd::Constant(1, 9.0), Eigen::VectorXd::Constant(1, 1400));
  }
  const double ds = std::sqrt(sparse.marginal_variances()[n - 1]), dd = std::sqrt(dense.marginal_variances()[n - 1]);
  std::cout << "end cell after one predict/update: x̂ = " << sparse.mean()[n - 1] << " K, σ = " << ds
            << " K (dense filter: " << dense.mean()[n - 1] << " K, σ = " << dd << " K)\n";
  const bool ok = std::abs(ds / dd - 1) < 1e-9 && std::abs(sparse.mean()[n - 1] - dense.mean()[n - 1]) < 1e-6;
  std::cout << (ok ? "sparse and dense filters agree" : "MISMATCH between sparse and dense filters") << "\n";
  return ok ? 0 : 1;
}
