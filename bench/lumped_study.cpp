// Can the information be propagated less often than the mean? A dense
// study (exact covariances, no sparse approximation) on the filter's
// prototype lattice: a 12 × 8 × 4 steel lattice (2 × 2 × 1.5 mm), dt = 0.15 s,
// white process noise q, alternating halves of the exterior observed every
// `capture` seconds with 3 K noise. The reference propagates every step,
// P ← A (P + W) Aᵀ with A = (I + dt L)⁻¹. The candidates propagate once
// per r steps with one lumped implicit step of r·dt, M_r = I + r (M − I),
// and a noise W_r of
//   lumped       r W
//   first-order  r W + r(r − 1)/2 · ((M − I) W + W (M − I)ᵀ) (the r-step
//                noise integral to first order in dt·L)
//   PSD sum      Σ_{i<r} (I + i (M − I)) W (I + i (M − I))ᵀ
// (each has M's or the 2-ring's pattern, so it would fit the sparse
// filter's cost of one step). Printed: the predicted σ at each capture
// against the reference, after 5 captures of burn-in (docs/filter.md).
//
//   lumped_study [q K²/s = 1300] [capture s = 6] [captures = 30]
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

int main(int argc, char** argv) {
  using Eigen::MatrixXd;
  using Eigen::VectorXd;
  const double q = argc > 1 ? std::atof(argv[1]) : 1300;
  const double capture = argc > 2 ? std::atof(argv[2]) : 6.0;
  const int captures = argc > 3 ? std::atoi(argv[3]) : 30;
  const int nx = 12, ny = 8, nz = 4, n = nx * ny * nz;
  const double hx = 0.002, hy = 0.002, hz = 0.0015, conductivity = 20, rho_c = 7900.0 * 500, h_conv = 15, dt = 0.15;
  const auto id = [&](int i, int j, int l) { return i + nx * (j + ny * l); };
  MatrixXd K = MatrixXd::Zero(n, n);
  const auto link = [&](int a, int b, double g) {
    K(a, a) += g, K(b, b) += g, K(a, b) -= g, K(b, a) -= g;
  };
  std::vector<int> exterior;
  for (int l = 0; l < nz; ++l)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        if (i + 1 < nx) link(id(i, j, l), id(i + 1, j, l), conductivity * hy * hz / hx);
        if (j + 1 < ny) link(id(i, j, l), id(i, j + 1, l), conductivity * hx * hz / hy);
        if (l + 1 < nz) link(id(i, j, l), id(i, j, l + 1), conductivity * hx * hy / hz);
        if (l == nz - 1) K(id(i, j, l), id(i, j, l)) += h_conv * hx * hy;  // convection on top
        if (l == nz - 1 || i == 0 || j == 0 || i == nx - 1 || j == ny - 1) exterior.push_back(id(i, j, l));
      }
  const MatrixXd I = MatrixXd::Identity(n, n);
  const MatrixXd M = I + (dt / (rho_c * hx * hy * hz)) * K;  // M x⁺ = x (implicit step)
  const MatrixXd A = M.inverse(), E = M - I, W = q * dt * I;
  const double V = 9.0;  // K², 3 K noise
  const auto update = [&](MatrixXd& P, int half) {
    std::vector<int> obs;
    for (size_t a = 0; a < exterior.size(); ++a)
      if (static_cast<int>(a % 2) == half) obs.push_back(exterior[a]);
    MatrixXd C = MatrixXd::Zero(static_cast<Eigen::Index>(obs.size()), n);
    for (size_t a = 0; a < obs.size(); ++a) C(static_cast<Eigen::Index>(a), obs[a]) = 1;
    const MatrixXd S = C * P * C.transpose() + V * MatrixXd::Identity(C.rows(), C.rows());
    const MatrixXd G = P * C.transpose() * S.inverse();
    const MatrixXd J = I - G * C;
    P = J * P * J.transpose() + V * G * G.transpose();  // Joseph form
  };
  const int m = static_cast<int>(std::lround(capture / dt));
  const VectorXd lambda = (M - I).eigenvalues().real();
  std::printf("n = %d, q = %g K²/s, a capture every %g s (%d steps), dt·λ in [%.2g, %.2f]\n", n, q, capture, m,
              lambda.minCoeff(), lambda.maxCoeff());
  // The reference's predicted σ at every capture (the updates do not
  // depend on the candidate: the same views for all).
  std::vector<VectorXd> sigma_ref;
  {
    MatrixXd P = 2500 * I;
    for (int c = 0; c < captures; ++c) {
      for (int k = 0; k < m; ++k) P = A * (P + W) * A.transpose();
      sigma_ref.push_back(P.diagonal().cwiseSqrt());
      update(P, c % 2);
    }
  }
  std::printf("%3s  %-12s %22s %20s %16s\n", "r", "noise", "mean |σ/σ_ref − 1|", "max |σ/σ_ref − 1|", "min σ/σ_ref");
  for (int r : {2, 3, 4, 8, m}) {
    if (m % r || r > m) continue;
    const MatrixXd Mr = I + r * E, Ar = Mr.inverse();
    MatrixXd sum = MatrixXd::Zero(n, n);
    for (int i = 0; i < r; ++i) sum += (I + i * E) * W * (I + i * E).transpose();
    const MatrixXd noises[] = {r * W, r * W + 0.5 * r * (r - 1) * (E * W + W * E.transpose()), sum};
    const char* names[] = {"lumped", "first-order", "PSD sum"};
    for (int s = 0; s < 3; ++s) {
      MatrixXd P = 2500 * I;
      double worst_mean = 0, worst_max = 0, min_ratio = 1e300;
      for (int c = 0; c < captures; ++c) {
        for (int k = 0; k < m / r; ++k) P = Ar * (P + noises[s]) * Ar.transpose();
        const VectorXd ratio = P.diagonal().cwiseSqrt().cwiseQuotient(sigma_ref[static_cast<size_t>(c)]);
        if (c >= 5) {
          worst_mean = std::max(worst_mean, (ratio.array() - 1).abs().mean());
          worst_max = std::max(worst_max, (ratio.array() - 1).abs().maxCoeff());
          min_ratio = std::min(min_ratio, ratio.minCoeff());
        }
        update(P, c % 2);
      }
      std::printf("%3d  %-12s %21.2f%% %19.2f%% %16.4f\n", r, names[s], 100 * worst_mean, 100 * worst_max, min_ratio);
    }
  }
}
