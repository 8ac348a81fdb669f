#include "chordal_completion.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <exception>

#include "dense_blas.h"
#include "fieldsense/error.h"

namespace fieldsense::filter::detail {

std::vector<int> supernodes(const detail::SelectedInverse& F) {
  const int n = static_cast<int>(F.perm.size());
  std::vector<int> super{0};
  for (int j = 0; j + 1 < n; ++j) {
    const int cj = F.colptr[static_cast<size_t>(j) + 1] - F.colptr[static_cast<size_t>(j)];
    const int cn = F.colptr[static_cast<size_t>(j) + 2] - F.colptr[static_cast<size_t>(j) + 1];
    const bool chain = cj == cn + 1 && cj > 1 && F.rowind[static_cast<size_t>(F.colptr[static_cast<size_t>(j)]) + 1] == j + 1;
    if (!chain) super.push_back(j + 1);
  }
  super.push_back(n);
  return super;
}

std::vector<double> maxdet_factor(const detail::SelectedInverse& F, const std::vector<int>& super,
                                  const std::vector<double>& QF, const std::string& what) {
  const int n = static_cast<int>(F.perm.size());
  const int ns = static_cast<int>(super.size()) - 1;
  std::vector<double> G(F.rowind.size(), 0.0);
  int failed_col = -1;
  bool bad_layout = false;
#pragma omp parallel
  {
    std::vector<int> pos(static_cast<size_t>(n), -1);  // row → position in the clique (per thread)
    Eigen::MatrixXd K;
#pragma omp for schedule(dynamic, 4)
    for (int sn = 0; sn < ns; ++sn) {
      const int j0 = super[static_cast<size_t>(sn)], nj = super[static_cast<size_t>(sn) + 1] - j0;
      const int s0 = F.colptr[static_cast<size_t>(j0)];
      const int sz = F.colptr[static_cast<size_t>(j0) + 1] - s0;
      const int* rows = F.rowind.data() + s0;
      for (int a = 0; a < sz; ++a) pos[static_cast<size_t>(rows[a])] = a;
      // K reversed (index sz − 1 − a), so that its ordinary Cholesky is the
      // reverse Cholesky of K.
      K.resize(sz, sz);
      for (int b = 0; b < sz; ++b) {
        const int c = rows[b];
        for (int p = F.colptr[static_cast<size_t>(c)]; p < F.colptr[static_cast<size_t>(c) + 1]; ++p) {
          const int a = pos[static_cast<size_t>(F.rowind[static_cast<size_t>(p)])];
          if (a < 0) continue;
          K(sz - 1 - a, sz - 1 - b) = K(sz - 1 - b, sz - 1 - a) = QF[static_cast<size_t>(p)];
        }
      }
      for (int a = 0; a < sz; ++a) pos[static_cast<size_t>(rows[a])] = -1;
      if (!detail::blas::potrf_lower(K)) {  // K's lower triangle becomes R, Kr = R Rᵀ
#pragma omp critical
        failed_col = failed_col < 0 ? j0 : std::min(failed_col, j0);
        continue;
      }
      // U = rev(R) (upper), U⁻ᵀ = rev(R⁻ᵀ): the first nj columns of U⁻ᵀ are
      // the last nj columns of R⁻ᵀ reversed. R⁻ᵀ is upper: its column
      // sz − 1 − t has rows 0 … sz − 1 − t, i.e. rows t … sz − 1 of U⁻ᵀ.
      Eigen::MatrixXd X = Eigen::MatrixXd::Zero(sz, nj);
      for (int t = 0; t < nj; ++t) X(sz - 1 - t, t) = 1.0;
      detail::blas::trsm_lower('L', 'T', 1.0, K, X);  // Rᵀ X = E
      for (int t = 0; t < nj; ++t) {
        const int j = j0 + t;
        const int p0 = F.colptr[static_cast<size_t>(j)];
        if (F.colptr[static_cast<size_t>(j) + 1] - p0 != sz - t) {  // not a supernode: a bug, reported below
#pragma omp critical
          bad_layout = true;
          break;
        }
        for (int a = t; a < sz; ++a) G[static_cast<size_t>(p0 + a - t)] = X(sz - 1 - a, t);
      }
    }
  }
  if (bad_layout) throw InternalError(what + ": a supernode's columns do not nest (max-det completion)");
  if (failed_col >= 0)
    throw NumericalError(what + ": the covariance block of column " + std::to_string(failed_col) +
                         " is not positive definite (max-det completion)");
  return G;
}

SpMat factor_matrix(const detail::SelectedInverse& F, const std::vector<double>& G) {
  const int n = static_cast<int>(F.perm.size());
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(G.size());
  for (int j = 0; j < n; ++j)
    for (int p = F.colptr[static_cast<size_t>(j)]; p < F.colptr[static_cast<size_t>(j) + 1]; ++p)
      t.emplace_back(F.perm[static_cast<size_t>(F.rowind[static_cast<size_t>(p)])], F.perm[static_cast<size_t>(j)],
                     G[static_cast<size_t>(p)]);
  SpMat L(n, n);
  L.setFromTriplets(t.begin(), t.end());
  return L;
}

void symmetric_layout(const detail::SelectedInverse& F, SpMat& S, std::vector<int>& lo, std::vector<int>& up) {
  const int n = static_cast<int>(F.perm.size());
  const size_t nnzF = F.rowind.size();
  std::vector<int> rstart(static_cast<size_t>(n) + 1, 0), outer(static_cast<size_t>(n) + 1, 0);
  for (int j = 0; j < n; ++j)
    for (int p = F.colptr[static_cast<size_t>(j)]; p < F.colptr[static_cast<size_t>(j) + 1]; ++p) {
      const int a = F.perm[static_cast<size_t>(F.rowind[static_cast<size_t>(p)])], b = F.perm[static_cast<size_t>(j)];
      ++rstart[static_cast<size_t>(a) + 1], ++outer[static_cast<size_t>(b) + 1];
      if (a != b) ++rstart[static_cast<size_t>(b) + 1], ++outer[static_cast<size_t>(a) + 1];
    }
  for (int i = 0; i < n; ++i) {
    rstart[static_cast<size_t>(i) + 1] += rstart[static_cast<size_t>(i)];
    outer[static_cast<size_t>(i) + 1] += outer[static_cast<size_t>(i)];
  }
  const int total = outer[static_cast<size_t>(n)];
  // By rows: (column, slot), slot = 2p for (a, b), 2p + 1 for (b, a).
  std::vector<int> rcol(static_cast<size_t>(total)), rslot(static_cast<size_t>(total)), next(rstart.begin(), rstart.end() - 1);
  for (int j = 0; j < n; ++j)
    for (int p = F.colptr[static_cast<size_t>(j)]; p < F.colptr[static_cast<size_t>(j) + 1]; ++p) {
      const int a = F.perm[static_cast<size_t>(F.rowind[static_cast<size_t>(p)])], b = F.perm[static_cast<size_t>(j)];
      int q = next[static_cast<size_t>(a)]++;
      rcol[static_cast<size_t>(q)] = b, rslot[static_cast<size_t>(q)] = 2 * p;
      if (a != b) {
        q = next[static_cast<size_t>(b)]++;
        rcol[static_cast<size_t>(q)] = a, rslot[static_cast<size_t>(q)] = 2 * p + 1;
      }
    }
  S = SpMat(n, n);
  S.resizeNonZeros(total);
  std::copy(outer.begin(), outer.end(), S.outerIndexPtr());
  std::fill(S.valuePtr(), S.valuePtr() + total, 0.0);
  lo.resize(nnzF);
  up.resize(nnzF);
  next.assign(outer.begin(), outer.end() - 1);
  for (int r = 0; r < n; ++r)
    for (int e = rstart[static_cast<size_t>(r)]; e < rstart[static_cast<size_t>(r) + 1]; ++e) {
      const int q = next[static_cast<size_t>(rcol[static_cast<size_t>(e)])]++;
      S.innerIndexPtr()[q] = r;
      const int slot = rslot[static_cast<size_t>(e)];
      if (slot % 2 == 0) {
        lo[static_cast<size_t>(slot / 2)] = q;
        if (r == rcol[static_cast<size_t>(e)]) up[static_cast<size_t>(slot / 2)] = q;  // diagonal
      } else {
        up[static_cast<size_t>(slot / 2)] = q;
      }
    }
}

void scatter_symmetric(const std::vector<double>& QF, const std::vector<int>& lo, const std::vector<int>& up, SpMat& S) {
  double* v = S.valuePtr();
  for (size_t p = 0; p < QF.size(); ++p) v[lo[p]] = v[up[p]] = QF[p];
}

std::vector<double> factor_product_on(const detail::SelectedInverse& F, const std::vector<int>& super,
                                      const std::vector<double>& G) {
  std::vector<double> YF(F.rowind.size(), 0.0);
  Eigen::MatrixXd B, C;
  for (size_t sn = 0; sn + 1 < super.size(); ++sn) {
    const int j0 = super[sn], nj = super[sn + 1] - j0;
    const int s0 = F.colptr[static_cast<size_t>(j0)];
    const int sz = F.colptr[static_cast<size_t>(j0) + 1] - s0;
    const int* rows = F.rowind.data() + s0;
    B.setZero(sz, nj);
    for (int t = 0; t < nj; ++t) {
      const double* g = G.data() + F.colptr[static_cast<size_t>(j0 + t)];  // rows[t], …, rows[sz − 1]
      for (int a = t; a < sz; ++a) B(a, t) = g[a - t];
    }
    C.resize(sz, sz);
    detail::blas::syrk_lower(1.0, B, 0.0, C);
    for (int b = 0; b < sz; ++b) {
      const int c = rows[b];
      int p = F.colptr[static_cast<size_t>(c)];
      const int pend = F.colptr[static_cast<size_t>(c) + 1];
      for (int a = b; a < sz; ++a) {
        while (p < pend && F.rowind[static_cast<size_t>(p)] < rows[a]) ++p;
        if (p == pend || F.rowind[static_cast<size_t>(p)] != rows[a])
          throw InternalError("factor_product: the chordal pattern misses an entry of a clique");
        YF[static_cast<size_t>(p)] += C(a, b);
      }
    }
  }
  return YF;
}

SpMat completion_information(const Completion& comp) {
  // One BLAS syrk per supernode: on one thread below kSerialBelow. Called
  // outside a serial scope (add_variables, queries, a snapshot's thread),
  // OpenBLAS' OpenMP build ran these small syrks on a team whose barriers
  // took 14 % of the default run's CPU time.
  const Chordal& ch = comp.chordal();
  const std::vector<double>& G = comp.G();
  const fieldsense::detail::ThreadScope threads(static_cast<int>(ch.F.perm.size()) < fieldsense::detail::kSerialBelow);
  SpMat Y = ch.layout;  // every value overwritten
  scatter_symmetric(factor_product_on(ch.F, ch.super, G), ch.lo, ch.up, Y);
  return Y;
}

Eigen::VectorXd completion_variances(const Completion& comp) {
  const detail::SelectedInverse& F = comp.chordal().F;
  Eigen::VectorXd d(static_cast<Eigen::Index>(F.perm.size()));
  for (size_t j = 0; j < F.perm.size(); ++j) d[F.perm[j]] = comp.P()[static_cast<size_t>(F.colptr[j])];
  return d;
}

double information_nees(const Eigen::VectorXd& x, const Eigen::VectorXd& x_true, const Completion* comp,
                        const std::function<const SpMat&()>& Y) {
  const int n = static_cast<int>(x.size());
  const std::vector<int> known = known_entries(x_true, n);
  if (static_cast<int>(known.size()) < n) {
    // The marginal precision of the known set K is the Schur complement
    // Y_KK − Y_KU Y_UU⁻¹ Y_UK (U: the unknown entries), so with e_U = 0
    // and y = Y e: NEES = e_Kᵀ y_K − y_Uᵀ Y_UU⁻¹ y_U — one factorization of
    // the (small) unknown block.
    const SpMat& Y0 = Y();
    const fieldsense::detail::ThreadScope threads(n < fieldsense::detail::kSerialBelow);
    Eigen::VectorXd e = Eigen::VectorXd::Zero(n);
    std::vector<int> where(static_cast<size_t>(n), -1), unknown;  // where: position in U
    for (int i = 0; i < n; ++i)
      if (std::isfinite(x_true[i])) e[i] = x_true[i] - x[i];
      else where[static_cast<size_t>(i)] = static_cast<int>(unknown.size()), unknown.push_back(i);
    const Eigen::VectorXd y = Y0 * e;
    std::vector<Eigen::Triplet<double>> t;
    for (int i : unknown)
      for (SpMat::InnerIterator it(Y0, i); it; ++it)
        if (where[static_cast<size_t>(it.row())] >= 0)
          t.emplace_back(where[static_cast<size_t>(it.row())], where[static_cast<size_t>(i)], it.value());
    const auto nu = static_cast<Eigen::Index>(unknown.size());
    SpMat Yuu(nu, nu);
    Yuu.setFromTriplets(t.begin(), t.end());
    detail::SparseCholesky chol;
    chol.factorize(Yuu, "information filter nees: factorization of the unknown entries' block", nullptr, detail::Triangle::kUpper);
    const Eigen::VectorXd yu = y(unknown);
    return e.dot(y) - yu.dot(chol.solve(yu));
  }
  const Eigen::VectorXd e = x_true - x;
  if (comp) {
    // Y = G Gᵀ (F's ordering): eᵀ Y e = ‖Gᵀ e‖².
    const detail::SelectedInverse& F = comp->chordal().F;
    const std::vector<double>& G = comp->G();
    double s = 0;
    for (int j = 0; j < n; ++j) {
      double v = 0;
      for (int p = F.colptr[static_cast<size_t>(j)]; p < F.colptr[static_cast<size_t>(j) + 1]; ++p)
        v += G[static_cast<size_t>(p)] * e[F.perm[static_cast<size_t>(F.rowind[static_cast<size_t>(p)])]];
      s += v * v;
    }
    return s;
  }
  return e.dot(Y() * e);
}

}  // namespace fieldsense::filter::detail
