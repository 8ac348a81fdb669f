// A lumped thermal network over control points: the estimator's heat model
// (paper Eq. 1 in continuous time, docs/model.md):
//   C_i dT_i/dt = Σ_j G_ij (T_j − T_i) − h A_i (T_i − T_amb)
//                 − ε σ A_i (T_i⁴ − T_amb⁴) + Gf_i (Tf_i − T_i) + Q_i
// with capacities C_i = ρ c_p V_i, conductances G_ij = k · factor_ij, exposed
// areas A_i and couplings Gf_i to fixed temperatures Tf_i (a retired layer,
// the substrate), and a known heat input Q_i (the torch).
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>
#include <vector>

#include "fieldsense/options.h"

namespace fieldsense::model {

inline constexpr double kStefanBoltzmann = 5.670374419e-8;  // W/(m²·K⁴), CODATA 2018

struct ThermalNetwork {
  struct Link {
    int i = 0, j = 0;  ///< i < j
    double G = 0;      ///< W/K
  };
  Eigen::VectorXd capacity;      ///< J/K, > 0
  std::vector<Link> links;
  Eigen::VectorXd exposed_area;  ///< m² exchanging heat with the surroundings
  Eigen::VectorXd fixed_G;       ///< W/K to a fixed temperature
  Eigen::VectorXd fixed_T;       ///< K
  Eigen::VectorXd source;        ///< W, a known heat input (the torch), constant over an integrate() call
  double convection = 0;         ///< h, W/(m²·K)
  double emissivity = 0;         ///< ε (0 switches radiation off)
  double ambient = 300;          ///< T_amb, K

  int size() const { return static_cast<int>(capacity.size()); }
  /// Resizes every per-point array to n, zero-filled (fixed_T = ambient).
  void resize(int n);
  /// dT/dt (K/s).
  Eigen::VectorXd rhs(const Eigen::VectorXd& T) const;
  /// The Jacobian ∂(dT/dt)/∂T (1/s), every diagonal entry stored.
  Eigen::SparseMatrix<double> jacobian(const Eigen::VectorXd& T) const;
  /// Σ C_i T_i (J, relative to 0 K).
  double energy(const Eigen::VectorXd& T) const { return capacity.dot(T); }
  /// Heat leaving to the surroundings and fixed temperatures (W).
  double heat_loss(const Eigen::VectorXd& T) const;
};

/// The implicit step matrix M = I − dt·J of the linearized backward-Euler
/// step M x_{k+1} = x_k + dt·(f(x_k) − J x_k) (docs/model.md).
Eigen::SparseMatrix<double> implicit_step_matrix(const Eigen::SparseMatrix<double>& J, double dt);

/// One linearized implicit Euler step of the network from T (exact for a
/// linear network; first order in dt). Sparse LU-free: M is symmetric
/// positive definite when C is uniform, so Eigen's sparse Cholesky (LDLᵀ) is used,
/// with a sparse LU fallback otherwise.
Eigen::VectorXd implicit_step(const ThermalNetwork& net, const Eigen::VectorXd& T, double dt);

/// Linearly implicit Euler steps of a network whose conductances,
/// couplings and areas stay the same over many steps (the deposition
/// model's background: retired layers and the substrate plate). Each step
/// solves (C + dt·(K + Gf + L)) T₁ = C T₀ + dt·(Gf Tf + Q − loss(T₀) + L T₀),
/// L the convection and the radiation linearized at ambient: first order,
/// unconditionally stable for the conduction and the couplings, the rest of
/// the radiation explicit (stable while dt ≪ C/(4εσA T³), ≈ 30 s for a
/// 2 mm steel cell at 1,200 K). The sparse
/// Cholesky factor is reused while the network's structure (capacities,
/// links, Gf, areas) and dt are unchanged; Tf and Q may change every step.
class NetworkStepper {
 public:
  NetworkStepper();
  ~NetworkStepper();
  NetworkStepper(NetworkStepper&&) noexcept;
  NetworkStepper& operator=(NetworkStepper&&) noexcept;
  /// Advances T (size net.size()) by dt.
  void step(const ThermalNetwork& net, Eigen::VectorXd& T, double dt);
  /// Factorizations so far.
  long factorizations() const { return factorizations_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  long factorizations_ = 0;
};

struct CvodeOptions {
  double relative_tolerance = 1e-4;  ///< CVODE reltol (0.1 K at 1000 K: far below the model's error)
  double absolute_tolerance = 1e-2;  ///< CVODE abstol, K
  double max_step = 0;               ///< s, 0 = unlimited
  int max_steps = 100000;            ///< per integrate() call
  /// The config keys under model.cvode, with their ranges.
  template <typename V, typename O>
  static void fields(V& v, O& o) {
    v.field("relative_tolerance", o.relative_tolerance, 0.0, 1.0, true);
    v.field("absolute_tolerance", o.absolute_tolerance, 0.0, kInf, true);
    v.field("max_step", o.max_step, 0.0, kInf);
    v.field("max_steps", o.max_steps, 1, 100000000);
  }
  void validate() const;  ///< "model.cvode.<key> = v: must be ..."
};

struct CvodeStats {
  long steps = 0, rhs_evals = 0, jac_evals = 0, newton_iters = 0, linear_setups = 0, error_test_fails = 0;
  long restarts = 0;  ///< CVodeReInit calls (cold starts)
  CvodeStats& operator+=(const CvodeStats& o);
  CvodeStats& operator-=(const CvodeStats& o);
};

/// Integrates a network with SUNDIALS CVODE (BDF, Newton, KLU with AMD
/// ordering and the analytic sparse Jacobian). Holds its CVODE memory and
/// reads the network through a reference on every call: the network's
/// values may change between integrate() calls, its size and link list (the
/// pattern) may not. A call whose T and t0 are exactly the previous call's
/// result continues CVODE's history; any other call restarts it (CVodeReInit). Failures throw NumericalError
/// naming the CVODE call and its return flag.
class NetworkIntegrator {
 public:
  NetworkIntegrator(const ThermalNetwork& network, const CvodeOptions& options = {});
  ~NetworkIntegrator();
  NetworkIntegrator(const NetworkIntegrator&) = delete;
  NetworkIntegrator& operator=(const NetworkIntegrator&) = delete;

  /// Advances T from t0 to exactly t1 (stop time t1).
  void integrate(Eigen::VectorXd& T, double t0, double t1);
  const CvodeStats& stats() const { return stats_; }

 private:
  struct Impl;
  Impl* impl_;
  CvodeStats stats_;
};

}  // namespace fieldsense::model
