#include "fieldsense/model/thermal_network.h"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_klu.h>
#include <sunmatrix/sunmatrix_sparse.h>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseLU>
#include <algorithm>
#include <array>
#include <cmath>

#include "fieldsense/error.h"

namespace fieldsense::model {

void ThermalNetwork::resize(int n) {
  capacity = Eigen::VectorXd::Zero(n);
  exposed_area = Eigen::VectorXd::Zero(n);
  fixed_G = Eigen::VectorXd::Zero(n);
  fixed_T = Eigen::VectorXd::Constant(n, ambient);
  source = Eigen::VectorXd::Zero(n);
}

Eigen::VectorXd ThermalNetwork::rhs(const Eigen::VectorXd& T) const {
  Eigen::VectorXd q = fixed_G.cwiseProduct(fixed_T - T) - convection * exposed_area.cwiseProduct((T.array() - ambient).matrix());
  if (source.size() == q.size()) q += source;
  if (emissivity > 0) {
    const double ta4 = std::pow(ambient, 4);
    q -= (emissivity * kStefanBoltzmann) * exposed_area.cwiseProduct((T.array().pow(4) - ta4).matrix());
  }
  for (const Link& l : links) {
    const double flow = l.G * (T[l.j] - T[l.i]);
    q[l.i] += flow;
    q[l.j] -= flow;
  }
  return q.cwiseQuotient(capacity);
}

Eigen::SparseMatrix<double> ThermalNetwork::jacobian(const Eigen::VectorXd& T) const {
  const int n = size();
  Eigen::VectorXd diag = -fixed_G - convection * exposed_area;
  if (emissivity > 0) diag -= (4 * emissivity * kStefanBoltzmann) * exposed_area.cwiseProduct(T.array().pow(3).matrix());
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(static_cast<size_t>(n) + 2 * links.size());
  for (const Link& l : links) {
    diag[l.i] -= l.G;
    diag[l.j] -= l.G;
    t.emplace_back(l.i, l.j, l.G / capacity[l.i]);
    t.emplace_back(l.j, l.i, l.G / capacity[l.j]);
  }
  for (int i = 0; i < n; ++i) t.emplace_back(i, i, diag[i] / capacity[i]);
  Eigen::SparseMatrix<double> J(n, n);
  J.setFromTriplets(t.begin(), t.end());
  return J;
}

double ThermalNetwork::heat_loss(const Eigen::VectorXd& T) const {
  double q = -fixed_G.dot(fixed_T - T) + convection * exposed_area.dot((T.array() - ambient).matrix());
  if (emissivity > 0)
    q += emissivity * kStefanBoltzmann * exposed_area.dot((T.array().pow(4) - std::pow(ambient, 4)).matrix());
  return q;
}

Eigen::SparseMatrix<double> implicit_step_matrix(const Eigen::SparseMatrix<double>& J, double dt) {
  Eigen::SparseMatrix<double> I(J.rows(), J.cols());
  I.setIdentity();
  Eigen::SparseMatrix<double> M = I - dt * J;
  M.makeCompressed();
  return M;
}

Eigen::VectorXd implicit_step(const ThermalNetwork& net, const Eigen::VectorXd& T, double dt) {
  const Eigen::SparseMatrix<double> J = net.jacobian(T);
  const Eigen::SparseMatrix<double> M = implicit_step_matrix(J, dt);
  const Eigen::VectorXd b = T + dt * (net.rhs(T) - J * T);
  // M = I + dt·C⁻¹K is similar to a symmetric positive definite matrix;
  // scaling rows by C makes it symmetric: (C + dt K) x = C b.
  const Eigen::VectorXd& c = net.capacity;
  Eigen::SparseMatrix<double> CM = c.asDiagonal() * M;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(CM);
  if (ldlt.info() == Eigen::Success) {
    Eigen::VectorXd x = ldlt.solve(c.cwiseProduct(b));
    if (ldlt.info() == Eigen::Success) return x;
  }
  Eigen::SparseLU<Eigen::SparseMatrix<double>> lu(M);
  if (lu.info() != Eigen::Success) throw NumericalError("implicit_step: factorization of I − dt·J failed");
  return lu.solve(b);
}

struct NetworkStepper::Impl {
  // The structure the factor was computed for.
  Eigen::VectorXd capacity, fixed_G, exposed_area, L;
  std::vector<ThermalNetwork::Link> links;
  double dt = 0, convection = 0, emissivity = 0, ambient = 0;
  Eigen::SimplicialLLT<Eigen::SparseMatrix<double>> llt;
  bool valid = false;

  bool same(const ThermalNetwork& net, double h) const {
    if (!valid || h != dt || net.convection != convection || net.emissivity != emissivity || net.ambient != ambient) return false;
    if (net.links.size() != links.size() || net.capacity != capacity || net.fixed_G != fixed_G || net.exposed_area != exposed_area)
      return false;
    for (size_t k = 0; k < links.size(); ++k)
      if (net.links[k].i != links[k].i || net.links[k].j != links[k].j || net.links[k].G != links[k].G) return false;
    return true;
  }
};

NetworkStepper::NetworkStepper() : impl_(std::make_unique<Impl>()) {}
NetworkStepper::~NetworkStepper() = default;
NetworkStepper::NetworkStepper(NetworkStepper&&) noexcept = default;
NetworkStepper& NetworkStepper::operator=(NetworkStepper&&) noexcept = default;

void NetworkStepper::step(const ThermalNetwork& net, Eigen::VectorXd& T, double dt) {
  const int n = net.size();
  if (T.size() != n) throw InputError("NetworkStepper::step: T has " + std::to_string(T.size()) + " entries, the network " + std::to_string(n));
  if (n == 0) return;
  Impl& m = *impl_;
  if (!m.same(net, dt)) {
    m.capacity = net.capacity, m.fixed_G = net.fixed_G, m.exposed_area = net.exposed_area, m.links = net.links;
    m.dt = dt, m.convection = net.convection, m.emissivity = net.emissivity, m.ambient = net.ambient;
    // The losses linearized at ambient: a matrix of the structure alone, so
    // that a step does not depend on when the factor was computed (resuming
    // a run gives the same numbers); the radiation's rest is explicit.
    m.L = net.exposed_area * (net.convection + 4 * net.emissivity * kStefanBoltzmann * std::pow(net.ambient, 3));
    Eigen::VectorXd diag = net.capacity + dt * (net.fixed_G + m.L);
    std::vector<Eigen::Triplet<double>> t;
    t.reserve(static_cast<size_t>(n) + 2 * net.links.size());
    for (const auto& l : net.links) {
      diag[l.i] += dt * l.G, diag[l.j] += dt * l.G;
      t.emplace_back(l.i, l.j, -dt * l.G);
      t.emplace_back(l.j, l.i, -dt * l.G);
    }
    for (int i = 0; i < n; ++i) t.emplace_back(i, i, diag[i]);
    Eigen::SparseMatrix<double> A(n, n);
    A.setFromTriplets(t.begin(), t.end());
    m.llt.compute(A);
    if (m.llt.info() != Eigen::Success) throw NumericalError("NetworkStepper: Cholesky of C + dt·(K + Gf + L) failed");
    m.valid = true;
    ++factorizations_;
  }
  // The losses at T, less their linearization (its lag).
  Eigen::VectorXd loss = net.convection * net.exposed_area.cwiseProduct((T.array() - net.ambient).matrix());
  if (net.emissivity > 0)
    loss += (net.emissivity * kStefanBoltzmann) * net.exposed_area.cwiseProduct((T.array().pow(4) - std::pow(net.ambient, 4)).matrix());
  Eigen::VectorXd b = net.capacity.cwiseProduct(T) + dt * (net.fixed_G.cwiseProduct(net.fixed_T) - loss + m.L.cwiseProduct(T));
  if (net.source.size() == n) b += dt * net.source;
  T = m.llt.solve(b);
  if (m.llt.info() != Eigen::Success || !T.allFinite()) throw NumericalError("NetworkStepper: the step's solve failed (non-finite temperatures)");
}

void CvodeOptions::validate() const { check_fields("model.cvode", *this); }

CvodeStats& CvodeStats::operator-=(const CvodeStats& o) {
  steps -= o.steps;
  rhs_evals -= o.rhs_evals;
  jac_evals -= o.jac_evals;
  newton_iters -= o.newton_iters;
  linear_setups -= o.linear_setups;
  error_test_fails -= o.error_test_fails;
  restarts -= o.restarts;
  return *this;
}

CvodeStats& CvodeStats::operator+=(const CvodeStats& o) {
  steps += o.steps;
  rhs_evals += o.rhs_evals;
  jac_evals += o.jac_evals;
  newton_iters += o.newton_iters;
  linear_setups += o.linear_setups;
  error_test_fails += o.error_test_fails;
  restarts += o.restarts;
  return *this;
}

namespace {

void check(int flag, const char* call) {
  if (flag < 0) throw NumericalError(std::string("CVODE: ") + call + " failed with flag " + std::to_string(flag));
}

template <typename T>
T* check_ptr(T* p, const char* call) {
  if (p == nullptr) throw NumericalError(std::string("CVODE: ") + call + " returned NULL");
  return p;
}

}  // namespace

struct NetworkIntegrator::Impl {
  const ThermalNetwork* net = nullptr;
  SUNContext ctx = nullptr;
  N_Vector y = nullptr;
  SUNMatrix A = nullptr;
  SUNLinearSolver LS = nullptr;
  void* cvode = nullptr;
  bool initialized = false;
  double last_t = 0;
  Eigen::VectorXd last_T;
  // CSC pattern of the Jacobian (diagonal stored explicitly) and, for each
  // link, the positions of its two off-diagonal entries.
  std::vector<sunindextype> colptr, rowind;
  std::vector<sunindextype> diag_pos;
  std::vector<std::array<sunindextype, 2>> link_pos;
  Eigen::VectorXd work;

  static int rhs(realtype, N_Vector yv, N_Vector ydot, void* user) {
    auto* self = static_cast<Impl*>(user);
    const int n = self->net->size();
    Eigen::Map<const Eigen::VectorXd> T(N_VGetArrayPointer(yv), n);
    Eigen::Map<Eigen::VectorXd> d(N_VGetArrayPointer(ydot), n);
    d = self->net->rhs(T);
    return d.allFinite() ? 0 : 1;  // recoverable: CVODE retries with a smaller step
  }

  static int jac(realtype, N_Vector yv, N_Vector, SUNMatrix J, void* user, N_Vector, N_Vector, N_Vector) {
    auto* self = static_cast<Impl*>(user);
    const ThermalNetwork& net = *self->net;
    const int n = net.size();
    Eigen::Map<const Eigen::VectorXd> T(N_VGetArrayPointer(yv), n);
    std::copy(self->colptr.begin(), self->colptr.end(), SUNSparseMatrix_IndexPointers(J));
    std::copy(self->rowind.begin(), self->rowind.end(), SUNSparseMatrix_IndexValues(J));
    realtype* x = SUNSparseMatrix_Data(J);
    Eigen::VectorXd& diag = self->work;
    diag = -net.fixed_G - net.convection * net.exposed_area;
    if (net.emissivity > 0)
      diag -= (4 * net.emissivity * kStefanBoltzmann) * net.exposed_area.cwiseProduct(T.array().pow(3).matrix());
    for (size_t k = 0; k < net.links.size(); ++k) {
      const auto& l = net.links[k];
      diag[l.i] -= l.G;
      diag[l.j] -= l.G;
      // CSC column j, row i holds ∂f_i/∂T_j = G/C_i.
      x[self->link_pos[k][0]] = l.G / net.capacity[l.i];
      x[self->link_pos[k][1]] = l.G / net.capacity[l.j];
    }
    for (int i = 0; i < n; ++i) x[self->diag_pos[static_cast<size_t>(i)]] = diag[i] / net.capacity[i];
    return 0;
  }

  void build_pattern() {
    const int n = net->size();
    std::vector<std::vector<std::pair<int, int>>> cols(static_cast<size_t>(n));  // (row, tag)
    for (int i = 0; i < n; ++i) cols[static_cast<size_t>(i)].push_back({i, -1});
    for (size_t k = 0; k < net->links.size(); ++k) {
      const auto& l = net->links[k];
      cols[static_cast<size_t>(l.j)].push_back({l.i, static_cast<int>(2 * k)});      // (i, j)
      cols[static_cast<size_t>(l.i)].push_back({l.j, static_cast<int>(2 * k + 1)});  // (j, i)
    }
    colptr.assign(static_cast<size_t>(n) + 1, 0);
    rowind.clear();
    diag_pos.assign(static_cast<size_t>(n), 0);
    link_pos.assign(net->links.size(), {0, 0});
    for (int c = 0; c < n; ++c) {
      auto& col = cols[static_cast<size_t>(c)];
      std::sort(col.begin(), col.end());
      for (const auto& [r, tag] : col) {
        const auto pos = static_cast<sunindextype>(rowind.size());
        if (tag < 0) diag_pos[static_cast<size_t>(c)] = pos;
        else link_pos[static_cast<size_t>(tag / 2)][static_cast<size_t>(tag % 2)] = pos;
        rowind.push_back(r);
      }
      colptr[static_cast<size_t>(c) + 1] = static_cast<sunindextype>(rowind.size());
    }
  }

  ~Impl() {
    if (cvode) CVodeFree(&cvode);
    if (LS) SUNLinSolFree(LS);
    if (A) SUNMatDestroy(A);
    if (y) N_VDestroy(y);
    if (ctx) SUNContext_Free(&ctx);
  }
};

NetworkIntegrator::NetworkIntegrator(const ThermalNetwork& network, const CvodeOptions& options) : impl_(new Impl) {
  options.validate();
  Impl& m = *impl_;
  m.net = &network;
  const int n = network.size();
  if (n == 0) throw InputError("NetworkIntegrator: empty network");
  try {
    check(SUNContext_Create(nullptr, &m.ctx), "SUNContext_Create");
    m.y = check_ptr(N_VNew_Serial(n, m.ctx), "N_VNew_Serial");
    m.build_pattern();
    m.A = check_ptr(SUNSparseMatrix(n, n, static_cast<sunindextype>(m.rowind.size()), CSC_MAT, m.ctx), "SUNSparseMatrix");
    m.LS = check_ptr(SUNLinSol_KLU(m.y, m.A, m.ctx), "SUNLinSol_KLU");
    // The pattern is symmetric: AMD orders it better than KLU's default COLAMD.
    check(SUNLinSol_KLUSetOrdering(m.LS, 0), "SUNLinSol_KLUSetOrdering");
    m.cvode = check_ptr(CVodeCreate(CV_BDF, m.ctx), "CVodeCreate");
    N_VConst(network.ambient, m.y);
    check(CVodeInit(m.cvode, &Impl::rhs, 0.0, m.y), "CVodeInit");
    check(CVodeSetUserData(m.cvode, impl_), "CVodeSetUserData");
    check(CVodeSStolerances(m.cvode, options.relative_tolerance, options.absolute_tolerance), "CVodeSStolerances");
    check(CVodeSetLinearSolver(m.cvode, m.LS, m.A), "CVodeSetLinearSolver");
    check(CVodeSetJacFn(m.cvode, &Impl::jac), "CVodeSetJacFn");
    check(CVodeSetMaxNumSteps(m.cvode, options.max_steps), "CVodeSetMaxNumSteps");
    // I − γJ stays close to I for these steps: a Newton matrix with a stale γ
    // still converges, and each KLU refactorization is the dominant cost.
    check(CVodeSetDeltaGammaMaxLSetup(m.cvode, 3.0), "CVodeSetDeltaGammaMaxLSetup");
    check(CVodeSetLSetupFrequency(m.cvode, 50), "CVodeSetLSetupFrequency");
    if (options.max_step > 0) check(CVodeSetMaxStep(m.cvode, options.max_step), "CVodeSetMaxStep");
  } catch (...) {
    delete impl_;
    throw;
  }
}

NetworkIntegrator::~NetworkIntegrator() { delete impl_; }

void NetworkIntegrator::integrate(Eigen::VectorXd& T, double t0, double t1) {
  Impl& m = *impl_;
  const int n = m.net->size();
  if (T.size() != n)
    throw InputError("NetworkIntegrator::integrate: state has " + std::to_string(T.size()) + " entries, network " +
                     std::to_string(n));
  if (!(t1 > t0)) return;
  if (t1 - t0 < 1e-9 * std::max(1.0, std::abs(t1))) {
    // Too short for CVODE to start (CV_TOO_CLOSE): one explicit Euler step
    // is exact to far below any tolerance over such an interval.
    T += (t1 - t0) * m.net->rhs(T);
    return;
  }
  // Warm continuation: when T is exactly what the last call returned at
  // t0, CVODE continues from its own history (step size, order, and the KLU
  // factorization, which CVodeReInit would discard); a change of the
  // network's values there is a discontinuity in time that CVODE's error
  // control absorbs. Anything else restarts with CVodeReInit.
  const bool warm = m.initialized && t0 == m.last_t && T.size() == m.last_T.size() && T == m.last_T;
  if (!warm) {
    std::copy(T.data(), T.data() + n, N_VGetArrayPointer(m.y));
    check(CVodeReInit(m.cvode, t0, m.y), "CVodeReInit");
    m.initialized = true;
    ++stats_.restarts;
  }
  check(CVodeSetStopTime(m.cvode, t1), "CVodeSetStopTime");
  long before[6] = {0, 0, 0, 0, 0, 0};
  if (warm) {
    CVodeGetNumSteps(m.cvode, &before[0]);
    CVodeGetNumRhsEvals(m.cvode, &before[1]);
    CVodeGetNumJacEvals(m.cvode, &before[2]);
    CVodeGetNumNonlinSolvIters(m.cvode, &before[3]);
    CVodeGetNumLinSolvSetups(m.cvode, &before[4]);
    CVodeGetNumErrTestFails(m.cvode, &before[5]);
  }
  realtype t = t0;
  const int flag = CVode(m.cvode, t1, m.y, &t, CV_NORMAL);
  if (flag < 0)
    throw NumericalError("CVODE: CVode failed with flag " + std::to_string(flag) + " (" + CVodeGetReturnFlagName(flag) +
                         ") integrating from t = " + std::to_string(t0) + " s to " + std::to_string(t1) + " s, reached " +
                         std::to_string(t) + " s");
  std::copy(N_VGetArrayPointer(m.y), N_VGetArrayPointer(m.y) + n, T.data());
  m.last_t = t1;
  m.last_T = T;
  long v = 0;
  CvodeStats s;
  CVodeGetNumSteps(m.cvode, &v), s.steps = v - before[0];
  CVodeGetNumRhsEvals(m.cvode, &v), s.rhs_evals = v - before[1];
  CVodeGetNumJacEvals(m.cvode, &v), s.jac_evals = v - before[2];
  CVodeGetNumNonlinSolvIters(m.cvode, &v), s.newton_iters = v - before[3];
  CVodeGetNumLinSolvSetups(m.cvode, &v), s.linear_setups = v - before[4];
  CVodeGetNumErrTestFails(m.cvode, &v), s.error_test_fails = v - before[5];
  stats_ += s;
}

}  // namespace fieldsense::model
