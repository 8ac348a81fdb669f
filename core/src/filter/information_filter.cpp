#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <functional>
#include <mutex>

#include "cholmod_cholesky.h"
#include "dense_blas.h"
#include "thread_scope.h"
#include "fieldsense/error.h"
#include "fieldsense/filter/filter.h"

namespace fieldsense::filter {
namespace {

using SpMat = Eigen::SparseMatrix<double>;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

SpMat ring_pattern(const SpMat& graph, int k) {
  const int n = static_cast<int>(graph.rows());
  if (graph.cols() != n) throw InputError("ring_pattern: the graph's matrix is not square");
  // The symmetric adjacency (pattern of graph + graphᵀ, no diagonal).
  std::vector<std::vector<int>> adj(static_cast<size_t>(n));
  for (int c = 0; c < n; ++c)
    for (SpMat::InnerIterator it(graph, c); it; ++it) {
      const int r = static_cast<int>(it.row());
      if (r == c) continue;
      adj[static_cast<size_t>(c)].push_back(r);
      adj[static_cast<size_t>(r)].push_back(c);
    }
  // A breadth-first search of depth k from every vertex (a stamp per
  // source marks the visited vertices): n × (ring size) work, no sparse
  // matrix products.
  std::vector<int> stamp(static_cast<size_t>(n), -1), outer(static_cast<size_t>(n) + 1, 0), inner, frontier, next;
  for (int j = 0; j < n; ++j) {
    const size_t first = inner.size();
    stamp[static_cast<size_t>(j)] = j;
    inner.push_back(j);
    frontier.assign(1, j);
    for (int d = 0; d < k && !frontier.empty(); ++d) {
      next.clear();
      for (int v : frontier)
        for (int w : adj[static_cast<size_t>(v)])
          if (stamp[static_cast<size_t>(w)] != j) {
            stamp[static_cast<size_t>(w)] = j;
            inner.push_back(w);
            next.push_back(w);
          }
      frontier.swap(next);
    }
    std::sort(inner.begin() + static_cast<std::ptrdiff_t>(first), inner.end());
    outer[static_cast<size_t>(j) + 1] = static_cast<int>(inner.size());
  }
  SpMat R(n, n);
  R.resizeNonZeros(static_cast<Eigen::Index>(inner.size()));
  std::copy(outer.begin(), outer.end(), R.outerIndexPtr());
  std::copy(inner.begin(), inner.end(), R.innerIndexPtr());
  std::fill(R.valuePtr(), R.valuePtr() + inner.size(), 1.0);
  return R;
}

void InformationFilterOptions::validate() const {
  if (pattern_rings < 1)
    throw InputError("filter.pattern_rings = " + std::to_string(pattern_rings) + ": must be ≥ 1");
  if (padding_rings < 0)
    throw InputError("filter.padding_rings = " + std::to_string(padding_rings) + ": must be ≥ 0");
  // Options of the truncating projection only: refused rather than ignored.
  if (prediction == SparsePrediction::kMaxDet && compensate)
    throw InputError("filter.compensate = true: applies to filter.prediction = truncate only (max_det drops nothing to compensate)");
  if (prediction == SparsePrediction::kMaxDet && padding_rings != InformationFilterOptions{}.padding_rings)
    throw InputError("filter.padding_rings = " + std::to_string(padding_rings) +
                     ": applies to filter.prediction = truncate only (max_det computes no padded intermediate)");
}

struct InformationFilter::Factor {
  detail::SparseCholesky chol;
};

InformationFilter::InformationFilter(const InformationFilterOptions& options) : options_(options) {
  options_.validate();
  summary_.pattern_rings_used = options_.pattern_rings;
}
InformationFilter::~InformationFilter() = default;
InformationFilter::InformationFilter(InformationFilter&&) noexcept = default;
InformationFilter& InformationFilter::operator=(InformationFilter&&) noexcept = default;

void InformationFilter::add_variables(const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) {
  const Eigen::Index n = x_.size(), m = mean.size();
  if (variance.size() != m) throw InputError("add_variables: one variance per mean");
  for (Eigen::Index i = 0; i < m; ++i)
    if (!(std::isfinite(variance[i]) && variance[i] > 0) || !std::isfinite(mean[i]))
      throw InputError("add_variables: variable " + std::to_string(i) + " has mean " + std::to_string(mean[i]) +
                       " and variance " + std::to_string(variance[i]) + "; expected finite values, variance > 0");
  x_.conservativeResize(n + m);
  x_.tail(m) = mean;
  // The new variables are the last columns, each its diagonal entry alone:
  // Y's compressed arrays with m columns appended.
  Y();
  Y_.makeCompressed();
  const SpMat& Y0 = Y_;
  const auto nnz0 = static_cast<Eigen::Index>(Y0.outerIndexPtr()[n]);
  SpMat Y(n + m, n + m);
  Y.resizeNonZeros(nnz0 + m);
  std::copy(Y0.outerIndexPtr(), Y0.outerIndexPtr() + n + 1, Y.outerIndexPtr());
  std::copy(Y0.innerIndexPtr(), Y0.innerIndexPtr() + nnz0, Y.innerIndexPtr());
  std::copy(Y0.valuePtr(), Y0.valuePtr() + nnz0, Y.valuePtr());
  for (Eigen::Index i = 0; i < m; ++i) {
    Y.innerIndexPtr()[nnz0 + i] = static_cast<int>(n + i);
    Y.valuePtr()[nnz0 + i] = 1.0 / variance[i];
    Y.outerIndexPtr()[n + i + 1] = static_cast<int>(nnz0 + i + 1);
  }
  Y_ = std::move(Y);
  factor_valid_ = false;
  maxdet_.reset();
}

void InformationFilter::restore(const Eigen::VectorXd& mean, const SpMat& Y) {
  if (Y.rows() != mean.size() || Y.cols() != mean.size())
    throw InputError("InformationFilter::restore: Y is " + std::to_string(Y.rows()) + " × " + std::to_string(Y.cols()) +
                     ", the mean has " + std::to_string(mean.size()) + " entries");
  if (!mean.allFinite()) throw InputError("InformationFilter::restore: the mean is not finite");
  for (Eigen::Index k = 0; k < Y.nonZeros(); ++k)
    if (!std::isfinite(Y.valuePtr()[k])) throw InputError("InformationFilter::restore: Y has a non-finite entry");
  x_ = mean;
  Y_ = Y;
  Y_.makeCompressed();
  y_pending_ = false;
  factor_valid_ = false;
  maxdet_.reset();
}

FilterState InformationFilter::checkpoint() const {
  FilterState s;
  s.kind = "sparse";
  s.mean = x_;
  s.information = Y();
  return s;
}

void InformationFilter::restore(const FilterState& state) {
  if (state.kind != "sparse") throw InputError("InformationFilter::restore: the state is of a " + state.kind + " filter");
  restore(state.mean, state.information);
}

void InformationFilter::remove_variables(const std::vector<int>& indices) {
  if (indices.empty()) return;
  const int n = size();
  const fieldsense::detail::ThreadScope threads(n < fieldsense::detail::kSerialBelow);
  std::vector<int> where(static_cast<size_t>(n), 0);  // ≥ 0: kept position, < 0: −(removed position) − 1
  std::vector<char> drop(static_cast<size_t>(n), 0);
  for (int i : indices) {
    if (i < 0 || i >= n) throw InputError("remove_variables: index " + std::to_string(i) + " outside the state");
    drop[static_cast<size_t>(i)] = 1;
  }
  int nk = 0, nl = 0;
  for (int i = 0; i < n; ++i) where[static_cast<size_t>(i)] = drop[static_cast<size_t>(i)] ? -(++nl) : nk++;
  std::vector<Eigen::Triplet<double>> tk, tl, tlk;
  const SpMat& Y0 = Y();
  for (int c = 0; c < n; ++c)
    for (SpMat::InnerIterator it(Y0, c); it; ++it) {
      const int r = static_cast<int>(it.row());
      const int wr = where[static_cast<size_t>(r)], wc = where[static_cast<size_t>(c)];
      if (wr >= 0 && wc >= 0) tk.emplace_back(wr, wc, it.value());
      else if (wr < 0 && wc < 0) tl.emplace_back(-wr - 1, -wc - 1, it.value());
      else if (wr < 0) tlk.emplace_back(-wr - 1, wc, it.value());
    }
  SpMat Ykk(nk, nk), Yll(nl, nl), Ylk(nl, nk);
  Ykk.setFromTriplets(tk.begin(), tk.end());
  Yll.setFromTriplets(tl.begin(), tl.end());
  Ylk.setFromTriplets(tlk.begin(), tlk.end());
  // Exact marginal precision Ykk − Ykl Yll⁻¹ Ylk, fill included: the fill
  // couples the kept points bordering the removed set (a dense block over
  // the border, once per retired layer). Cutting it back to Ykk's pattern
  // here lost positive definiteness on the AM runs; the next prediction's
  // max-det projection brings the pattern back to the k-ring, positive
  // definite by construction (docs/filter.md).
  std::vector<int> border;
  for (int c = 0; c < nk; ++c)
    if (Ylk.col(c).nonZeros() > 0) border.push_back(c);
  if (!border.empty()) {
    detail::SparseCholesky chol;
    chol.factorize(Yll, "information filter: marginalization (factor of the removed block)", nullptr, detail::Triangle::kUpper);
    Eigen::MatrixXd B(nl, static_cast<Eigen::Index>(border.size()));
    for (size_t b = 0; b < border.size(); ++b) B.col(static_cast<Eigen::Index>(b)) = Eigen::VectorXd(Ylk.col(border[b]));
    const Eigen::MatrixXd X = chol.solve(B);
    const Eigen::MatrixXd D = B.transpose() * X;  // Ykl Yll⁻¹ Ylk on the border
    std::vector<Eigen::Triplet<double>> td;
    td.reserve(border.size() * border.size());
    for (size_t b = 0; b < border.size(); ++b)
      for (size_t a = 0; a < border.size(); ++a)
        td.emplace_back(border[a], border[b], -0.5 * (D(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) +
                                                      D(static_cast<Eigen::Index>(b), static_cast<Eigen::Index>(a))));
    SpMat Dk(nk, nk);
    Dk.setFromTriplets(td.begin(), td.end());
    Ykk += Dk;
  }
  Eigen::VectorXd x(nk);
  for (int i = 0; i < n; ++i)
    if (where[static_cast<size_t>(i)] >= 0) x[where[static_cast<size_t>(i)]] = x_[i];
  x_ = std::move(x);
  Y_ = std::move(Ykk);
  Y_.makeCompressed();
  factor_valid_ = false;
  maxdet_.reset();
}

void InformationFilter::predict(const SpMat& M, const Eigen::VectorXd& W, const Eigen::VectorXd& mean) {
  const auto t0 = std::chrono::steady_clock::now();
  const int n = size();
  const fieldsense::detail::ThreadScope threads(n < fieldsense::detail::kSerialBelow);
  if (M.rows() != n || M.cols() != n || W.size() != n || mean.size() != n)
    throw InputError("predict: M, W and the mean must match the state size " + std::to_string(n));
  if (!(W.array() > 0).all()) throw InputError("predict: process noise W must be > 0 for the information prediction");
  if (options_.prediction == SparsePrediction::kMaxDet) predict_maxdet(M, W);
  else {
    Y();
    maxdet_.reset();
    predict_truncate(M, W);
  }
  factor_valid_ = false;
  x_ = mean;
  summary_.size = n;
  // Y's stored entries: when Y is held as G Gᵀ, the chordal pattern's (both triangles).
  if (!y_pending_) summary_.information_nonzeros = static_cast<long>(Y_.nonZeros());
  summary_.predict_seconds = seconds_since(t0);
}

namespace {

// Maximum-determinant completion on a chordal pattern (Dempster's covariance
// selection; the closed form for chordal patterns, e.g. Vandenberghe &
// Andersen, "Chordal Graphs and Semidefinite Optimization", §10): given the
// entries of a covariance Q on the pattern F of a Cholesky factor (columns
// in elimination order, rows below the diagonal I_j), the inverse of the
// completion with the largest determinant is Y = G Gᵀ with G lower
// triangular on F,
//   G_{:,j} = √d_j (e_j − Σ_{i∈I_j} u_i e_i),  Q_II u = Q_Ij,  d_j = 1 / (Q_jj − Q_jI u),
// positive definite whenever every Q_{jI,jI} is, and with (Y⁻¹)_ij = Q_ij
// on F: the sparse Gaussian closest to Q in KL divergence.
//
// Column j depends only on the trailing block of the clique K = Q_{jI,jI},
// so a supernode (columns J sharing one clique J ∪ I) is done at once: with
// the reverse Cholesky K = U Uᵀ (U upper), K⁻¹ = U⁻ᵀ U⁻¹ and the columns J
// of G are the first |J| columns of U⁻ᵀ. One dense factorization per
// supernode instead of one per column.

// Fundamental supernodes of a chordal factor pattern: column j + 1 joins
// column j's supernode when struct(j) = {j} ∪ struct(j + 1).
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

// G on F's layout from Q on F's layout (QF[p] = Q at entry p of F).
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

// Y = G Gᵀ in the original ordering.
// The lower-triangular factor G on F's pattern, in the original ordering.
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

// F's pattern in the original ordering, both triangles, as a compressed
// matrix with zero values, and where each entry p of F's layout (the lower
// triangle in F's ordering) lies in it: at lo[p] and up[p] (the same for a
// diagonal entry). Two bucket passes, by rows and then by columns, so that
// each column's rows come out sorted: no search, no triplet sort (the
// pattern changes at most steps of the default run, so this runs often: a
// binary search per entry costs 5 % of the run).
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

// Values QF on F's layout written into S (from symmetric_layout).
void scatter_symmetric(const std::vector<double>& QF, const std::vector<int>& lo, const std::vector<int>& up, SpMat& S) {
  double* v = S.valuePtr();
  for (size_t p = 0; p < QF.size(); ++p) v[lo[p]] = v[up[p]] = QF[p];
}

// Y = G Gᵀ in the original ordering, both triangles, on F's pattern (the
// pattern of G Gᵀ for a factor on a chordal pattern). Supernode by
// supernode: its dense block B (the columns J over the clique's rows) adds
// B Bᵀ to the clique's entries, one BLAS syrk each, scattered into F's
// layout (the clique's rows below each of its rows lie in that row's
// column). Several times faster than the general sparse product.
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

// Mᵀ with its rows relabeled (row i to inv[i]; none: kept), each column's
// rows descending, and where each entry's value is in M's arrays (src):
// built once per pattern, its values gathered per prediction.
struct RelabeledTranspose {
  std::vector<int> ptr, row, src;
  std::vector<double> val;
  RelabeledTranspose() = default;
  RelabeledTranspose(const SpMat& M, const std::vector<int>* inv) {
    const auto n = static_cast<size_t>(M.rows());
    ptr.assign(n + 1, 0);
    for (Eigen::Index q = 0; q < M.nonZeros(); ++q) ++ptr[static_cast<size_t>(M.innerIndexPtr()[q]) + 1];
    for (size_t a = 0; a < n; ++a) ptr[a + 1] += ptr[a];
    row.resize(static_cast<size_t>(M.nonZeros()));
    src.resize(row.size());
    std::vector<int> next(ptr.begin(), ptr.end() - 1);
    for (Eigen::Index i = 0; i < M.outerSize(); ++i)
      for (int q = M.outerIndexPtr()[i]; q < M.outerIndexPtr()[i + 1]; ++q) {
        const auto a = static_cast<size_t>(M.innerIndexPtr()[q]);
        const auto r = static_cast<size_t>(next[a]++);
        row[r] = inv ? (*inv)[static_cast<size_t>(i)] : static_cast<int>(i);
        src[r] = q;
      }
    std::vector<std::pair<int, int>> col;
    for (size_t a = 0; a < n; ++a) {
      col.clear();
      for (int r = ptr[a]; r < ptr[a + 1]; ++r) col.emplace_back(row[static_cast<size_t>(r)], src[static_cast<size_t>(r)]);
      std::sort(col.begin(), col.end(), [](const auto& x, const auto& y) { return x.first > y.first; });
      for (size_t b = 0; b < col.size(); ++b)
        row[static_cast<size_t>(ptr[a]) + b] = col[b].first, src[static_cast<size_t>(ptr[a]) + b] = col[b].second;
    }
    val.assign(row.size(), 0.0);
    gather(M);
  }
  void gather(const SpMat& M) {
    for (size_t r = 0; r < src.size(); ++r) val[r] = M.valuePtr()[src[r]];
  }
};

// The lower triangle of Π Mᵀ S M Πᵀ (S symmetric, both triangles stored,
// M and S in the original ordering; Π the permutation with row k of the
// result row perm[k] of Mᵀ S M, inv its inverse; none: the identity),
// column by column with dense accumulators: t = S M(:,j), j = perm[k], then
// the rows of Mᵀ t that land at or below k (Mt = Mᵀ relabeled by inv, its
// rows descending: each column is read until its rows fall above). `form`:
// kValues overwrites `out`'s values on its pattern (from a build with the
// same patterns of M and S and the same permutation); kPattern makes `out`'s
// pattern — the structural pattern with `extra`'s (original ordering)
// added — with zero values, kPatternAndValues both. A few flops per entry of the result — CHOLMOD
// assembling the Gram matrix X Xᵀ (X = Mᵀ Ĝ) inside its factorization had
// been 40 % of a prediction at 1k; given in its factor's ordering, lower
// triangle, CHOLMOD factors the result as it is (analyze_permuted).
enum class Form { kValues, kPattern, kPatternAndValues };
void congruence_lower(const SpMat& M, const RelabeledTranspose& Mt, const SpMat& S, const SpMat* extra, SpMat& out, Form form,
                      const std::vector<int>* perm = nullptr, const std::vector<int>* inv = nullptr) {
  const bool build = form != Form::kValues;
  const int last_pass = form == Form::kPattern ? 1 : 2;
  const int n = static_cast<int>(M.rows());  // column a of Mt (= Mᵀ): row a of M
  const auto col_of = [perm](int k) { return perm ? (*perm)[static_cast<size_t>(k)] : k; };
  const auto row_to = [inv](Eigen::Index i) { return inv ? (*inv)[static_cast<size_t>(i)] : static_cast<int>(i); };
  const int* tp = Mt.ptr.data();
  const int* tr = Mt.row.data();
  const double* tv = Mt.val.data();
  std::vector<std::vector<int>> rows(build ? static_cast<size_t>(n) : 0);
  // Pass 1 (build): the pattern; pass 2: the values.
  // `out` on the pattern gathered by pass 1, zero values.
  const auto make_pattern = [&] {
    std::vector<int> outer(static_cast<size_t>(n) + 1, 0);
    for (int j = 0; j < n; ++j) outer[static_cast<size_t>(j) + 1] = outer[static_cast<size_t>(j)] + static_cast<int>(rows[static_cast<size_t>(j)].size());
    out = SpMat(n, n);
    out.resizeNonZeros(outer[static_cast<size_t>(n)]);
    std::copy(outer.begin(), outer.end(), out.outerIndexPtr());
    for (int j = 0; j < n; ++j) std::copy(rows[static_cast<size_t>(j)].begin(), rows[static_cast<size_t>(j)].end(), out.innerIndexPtr() + outer[static_cast<size_t>(j)]);
    std::fill(out.valuePtr(), out.valuePtr() + outer[static_cast<size_t>(n)], 0.0);
    rows.clear();
  };
  for (int pass = build ? 1 : 2; pass <= last_pass; ++pass) {
    if (pass == 2 && build) make_pattern();
#pragma omp parallel
    {
      std::vector<double> tw(static_cast<size_t>(n), 0.0), yw(pass == 2 ? static_cast<size_t>(n) : 0, 0.0);
      std::vector<int> tmark(static_cast<size_t>(n), -1), ymark(pass == 1 ? static_cast<size_t>(n) : 0, -1), tl;
#pragma omp for schedule(dynamic, 32)
      for (int j = 0; j < n; ++j) {  // column j of the result: column col_of(j) of Mᵀ S M
        tl.clear();
        for (SpMat::InnerIterator mb(M, col_of(j)); mb; ++mb)
          for (SpMat::InnerIterator sa(S, static_cast<int>(mb.row())); sa; ++sa) {
            const auto a = static_cast<size_t>(sa.row());
            if (tmark[a] != j) tmark[a] = j, tw[a] = 0.0, tl.push_back(static_cast<int>(a));
            tw[a] += sa.value() * mb.value();
          }
        if (pass == 1) {
          std::vector<int>& r = rows[static_cast<size_t>(j)];
          for (int a : tl)
            for (int q = tp[a]; q < tp[a + 1] && tr[q] >= j; ++q) {
              const int i = tr[q];
              if (ymark[static_cast<size_t>(i)] != j) ymark[static_cast<size_t>(i)] = j, r.push_back(i);
            }
          if (extra)
            for (SpMat::InnerIterator e(*extra, col_of(j)); e; ++e) {
              const int i = row_to(e.row());
              if (i >= j && ymark[static_cast<size_t>(i)] != j) ymark[static_cast<size_t>(i)] = j, r.push_back(i);
            }
          std::sort(r.begin(), r.end());
          continue;
        }
        for (int a : tl) {
          const double ta = tw[static_cast<size_t>(a)];
          for (int q = tp[a]; q < tp[a + 1] && tr[q] >= j; ++q) yw[static_cast<size_t>(tr[q])] += tv[q] * ta;
        }
        const int* ri = out.innerIndexPtr();
        double* v = out.valuePtr();
        for (int p = out.outerIndexPtr()[j]; p < out.outerIndexPtr()[j + 1]; ++p) {
          v[p] = yw[static_cast<size_t>(ri[p])];
          yw[static_cast<size_t>(ri[p])] = 0.0;
        }
      }
    }
  }
  if (form == Form::kPattern) make_pattern();
}

// Where each entry p of F's layout lies in Z's layout (both lower
// triangles, each in its own ordering): F's entries bucketed by Z's
// column, each column of Z scattered once — no search per entry.
std::vector<int> positions_in(const detail::SelectedInverse& Z, const detail::SelectedInverse& F, const std::string& what) {
  const int n = static_cast<int>(F.perm.size());
  const size_t nnzF = F.rowind.size();
  std::vector<int> start(static_cast<size_t>(n) + 1, 0), zrow(nnzF), slot(nnzF), out(nnzF, -1);
  const auto in_z = [&](int j, int p) {
    const int a = Z.inv_perm[static_cast<size_t>(F.perm[static_cast<size_t>(F.rowind[static_cast<size_t>(p)])])];
    const int b = Z.inv_perm[static_cast<size_t>(F.perm[static_cast<size_t>(j)])];
    return std::pair<int, int>(std::max(a, b), std::min(a, b));  // (row, column) of the lower triangle
  };
  for (int j = 0; j < n; ++j)
    for (int p = F.colptr[static_cast<size_t>(j)]; p < F.colptr[static_cast<size_t>(j) + 1]; ++p) ++start[static_cast<size_t>(in_z(j, p).second) + 1];
  for (int i = 0; i < n; ++i) start[static_cast<size_t>(i) + 1] += start[static_cast<size_t>(i)];
  std::vector<int> next(start.begin(), start.end() - 1), where(static_cast<size_t>(n), -1);
  for (int j = 0; j < n; ++j)
    for (int p = F.colptr[static_cast<size_t>(j)]; p < F.colptr[static_cast<size_t>(j) + 1]; ++p) {
      const auto [r, col] = in_z(j, p);
      const int e = next[static_cast<size_t>(col)]++;
      zrow[static_cast<size_t>(e)] = r, slot[static_cast<size_t>(e)] = p;
    }
  for (int col = 0; col < n; ++col) {
    const int q0 = Z.colptr[static_cast<size_t>(col)], q1 = Z.colptr[static_cast<size_t>(col) + 1];
    for (int q = q0; q < q1; ++q) where[static_cast<size_t>(Z.rowind[static_cast<size_t>(q)])] = q;
    for (int e = start[static_cast<size_t>(col)]; e < start[static_cast<size_t>(col) + 1]; ++e) {
      const int q = where[static_cast<size_t>(zrow[static_cast<size_t>(e)])];
      if (q < 0) throw InternalError(what + " misses an entry of F");
      out[static_cast<size_t>(slot[static_cast<size_t>(e)])] = q;
    }
    for (int q = q0; q < q1; ++q) where[static_cast<size_t>(Z.rowind[static_cast<size_t>(q)])] = -1;
  }
  return out;
}

// A matrix with A's values on pattern(A) ∪ pattern(P) (explicit zeros elsewhere).
SpMat padded(const SpMat& A, const SpMat& P) {
  SpMat B = A + 0.0 * P;
  B.makeCompressed();
  return B;
}

// The chordal pattern F of the max-det prediction and what depends on it
// alone: its supernodes and F's layout in the original ordering (both
// triangles, zero values; entry p of F's layout at lo[p] and up[p]).
// Immutable once built: shared by a filter, its copies and its snapshots.
struct Chordal {
  detail::SelectedInverse F;  // pattern and ordering (values unused)
  std::vector<int> super;
  SpMat layout;
  std::vector<int> lo, up;
};

// The max-det completion of a covariance P on F: Y = G Gᵀ with (Y⁻¹)_F = P.
// G is computed when first asked for, once, on whichever thread asks (a
// prediction followed by another needs only P); P changes only while the
// completion is not shared (reset_variables copies it first).
class Completion {
 public:
  Completion(std::shared_ptr<const Chordal> chordal, std::vector<double> P, std::string what)
      : chordal_(std::move(chordal)), P_(std::move(P)), what_(std::move(what)) {}
  // A copy of P, and of G if it is there already: never waits for G being
  // computed on another thread (the copy computes its own when asked).
  Completion(const Completion& o) : chordal_(o.chordal_), P_(o.P_), what_(o.what_) {
    const std::unique_lock<std::mutex> lock(o.mutex_, std::try_to_lock);
    if (lock.owns_lock() && o.ready_) {
      G_ = o.G_;
      ready_ = true;
    }
  }
  Completion& operator=(const Completion&) = delete;
  const Chordal& chordal() const { return *chordal_; }
  const std::vector<double>& P() const { return P_; }
  // G on F's layout; a NumericalError (naming `what`) if a clique's block
  // of P is not positive definite.
  const std::vector<double>& G() const {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (!ready_) {
      const fieldsense::detail::ThreadScope threads(static_cast<int>(chordal_->F.perm.size()) < fieldsense::detail::kSerialBelow);
      G_ = maxdet_factor(chordal_->F, chordal_->super, P_, what_);
      ready_ = true;
    }
    return G_;
  }
  // For reset_variables (unshared only): P's entries, and G's where G is
  // computed already (else G follows from P when asked for).
  std::vector<double>& P_to_reset() { return P_; }
  void set_G_if_computed(size_t p, double v) {
    if (ready_) G_[p] = v;
  }
  void recomplete(std::string what) {
    ready_ = false;
    G_.clear();
    what_ = std::move(what);
  }

 private:
  std::shared_ptr<const Chordal> chordal_;
  std::vector<double> P_;
  std::string what_;
  mutable std::mutex mutex_;
  mutable std::vector<double> G_;
  mutable bool ready_ = false;
};

// Y = G Gᵀ in the original ordering, on F's layout.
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

// diag P in the original ordering: the completion's inverse agrees with P
// on F, diagonal included.
Eigen::VectorXd completion_variances(const Completion& comp) {
  const detail::SelectedInverse& F = comp.chordal().F;
  Eigen::VectorXd d(static_cast<Eigen::Index>(F.perm.size()));
  for (size_t j = 0; j < F.perm.size(); ++j) d[F.perm[j]] = comp.P()[static_cast<size_t>(F.colptr[j])];
  return d;
}

// NEES of the belief N(x, Y⁻¹) against x_true (Filter::nees). `Y` gives
// the information matrix; with `comp` (Y = G Gᵀ from that completion) a
// complete truth's NEES is ‖Gᵀ e‖², without forming Y.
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

// A snapshot sharing a completion: the mean copied, Y formed only if a
// NEES with unknown entries asks for it.
class CompletionSnapshot final : public BeliefSnapshot {
 public:
  CompletionSnapshot(Eigen::VectorXd x, std::shared_ptr<const Completion> comp) : x_(std::move(x)), comp_(std::move(comp)) {}
  const Eigen::VectorXd& mean() const override { return x_; }
  Eigen::VectorXd marginal_variances() const override { return completion_variances(*comp_); }
  double nees(const Eigen::VectorXd& x_true) const override {
    return information_nees(x_, x_true, comp_.get(), [this]() -> const SpMat& {
      if (Y_.rows() != x_.size()) Y_ = completion_information(*comp_);
      return Y_;
    });
  }

 private:
  Eigen::VectorXd x_;
  std::shared_ptr<const Completion> comp_;
  mutable SpMat Y_;
};

}  // namespace

// What the max-det prediction reuses while the model's pattern stays: the
// chordal pattern F with its ordering and supernodes, the symbolic analyses
// of the two factorizations, and the completion of the covariance P on F
// when Y is the last prediction's output (then P on F needs no new
// factorization).
struct InformationFilter::MaxDetCache {
  std::vector<int> key_outer, key_inner;  // M's pattern
  std::shared_ptr<const Chordal> chordal;
  detail::SparseCholesky chol_y, chol_b;
  // Mᵀ, its rows in chol_b's ordering (RelabeledTranspose), its values
  // gathered from M's per prediction: no transposition.
  RelabeledTranspose Mt;
  // Ŝ on F's layout (chordal->layout), and
  // Y_b = Mᵀ Ŝ M's lower triangle on its pattern (with F's) in chol_b's
  // ordering b_perm (b_inv its inverse), once chol_b holds the analysis of
  // that pattern (b_analyzed).
  SpMat S, Yb;
  std::vector<int> b_perm, b_inv;
  bool b_analyzed = false;
  std::vector<int> f_in_b;  // entry p of F at f_in_b[p] in the selected inverse of chol_b's factor
  // When Y is the last prediction's output: its completion, P = the
  // covariance on F — the max-det completion agrees with it on F, so the
  // entries of Y⁻¹ on F need no selected inversion.
  std::shared_ptr<Completion> comp;
  bool matches(const SpMat& M) const {
    return static_cast<Eigen::Index>(key_outer.size()) == M.outerSize() + 1 &&
           static_cast<Eigen::Index>(key_inner.size()) == M.nonZeros() &&
           std::equal(key_outer.begin(), key_outer.end(), M.outerIndexPtr()) &&
           std::equal(key_inner.begin(), key_inner.end(), M.innerIndexPtr());
  }
};

const InformationFilter::Factor& InformationFilter::factor() const {
  if (!factor_) factor_ = std::make_unique<Factor>();
  if (!factor_valid_) {
    const fieldsense::detail::ThreadScope threads(size() < fieldsense::detail::kSerialBelow);
    // Y on the chordal pattern of the last max-det prediction (plus the
    // diagonal of point measurements): its perfect elimination ordering
    // factors it without fill (4k lattice: 1.0 M entries, 0.36 GFLOP against
    // 1.6 M, 1.0 GFLOP with CHOLMOD's own ordering).
    const std::vector<int>* ordering =
        maxdet_ && static_cast<int>(maxdet_->chordal->F.perm.size()) == size() ? &maxdet_->chordal->F.perm : nullptr;
    factor_->chol.factorize(Y(), "information filter: factorization of Y", ordering, detail::Triangle::kUpper);
    factor_valid_ = true;
  }
  return *factor_;
}

const SpMat& InformationFilter::Y() const {
  if (y_pending_) {
    Y_ = completion_information(*maxdet_->comp);
    y_pending_ = false;
  }
  return Y_;
}

void InformationFilter::predict_maxdet(const SpMat& M, const Eigen::VectorXd& W) {
  const int n = size();
  if (!maxdet_ || !maxdet_->matches(M)) {
    const auto tp = std::chrono::steady_clock::now();
    maxdet_ = std::make_unique<MaxDetCache>();
    auto& c = *maxdet_;
    c.key_outer.assign(M.outerIndexPtr(), M.outerIndexPtr() + M.outerSize() + 1);
    c.key_inner.assign(M.innerIndexPtr(), M.innerIndexPtr() + M.nonZeros());
    // The chordal pattern F: the filled pattern of the k-ring of the model graph.
    const SpMat A = ring_pattern(M, options_.pattern_rings);
    detail::SparseCholesky pattern_chol;
    pattern_chol.analyze(A);  // the symbolic factor's pattern is all F needs
    auto chordal = std::make_shared<Chordal>();
    chordal->F = pattern_chol.factor_pattern();
    chordal->super = supernodes(chordal->F);
    symmetric_layout(chordal->F, chordal->layout, chordal->lo, chordal->up);
    c.S = chordal->layout;
    c.chordal = std::move(chordal);
    ++summary_.pattern_rebuilds;
    summary_.pattern_seconds += seconds_since(tp);
  }
  auto& c = *maxdet_;
  const Chordal& ch = *c.chordal;
  const detail::SelectedInverse& F = ch.F;
  const size_t nnzF = F.rowind.size();
  // Q on F's layout from a selected inverse Z: directly when Z has F's
  // layout, else by lookup.
  const auto gather = [&](const detail::SelectedInverse& Z, std::vector<double>& QF) {
    QF.resize(nnzF);
    if (Z.perm == F.perm && Z.colptr == F.colptr && Z.rowind == F.rowind) {
      std::copy(Z.values.begin(), Z.values.end(), QF.begin());
      return;
    }
#pragma omp parallel for schedule(dynamic, 64)
    for (int j = 0; j < n; ++j)
      for (int p = F.colptr[static_cast<size_t>(j)]; p < F.colptr[static_cast<size_t>(j) + 1]; ++p)
        QF[static_cast<size_t>(p)] = Z.at(F.perm[static_cast<size_t>(F.rowind[static_cast<size_t>(p)])], F.perm[static_cast<size_t>(j)]);
  };
  std::vector<double> QF;
  // 1. P on F, exactly, from the current Y (selected inversion), then + W.
  if (c.comp) {
    QF = c.comp->P();
  } else {
    c.chol_y.factorize(padded(Y(), ch.layout), "information filter predict: factorization of Y", &F.perm,
                       detail::Triangle::kUpper);
    gather(c.chol_y.selected_inverse(), QF);
  }
  for (int j = 0; j < n; ++j) QF[static_cast<size_t>(F.colptr[static_cast<size_t>(j)])] += W[F.perm[static_cast<size_t>(j)]];
  // 2. Ŝ ≈ (P + W)⁻¹: the max-det completion of P + W on F, Ŝ = Ĝ Ĝᵀ.
  const std::vector<double> ghat = maxdet_factor(F, ch.super, QF, "information filter predict (P + W)");
  {
    const std::vector<double> SF = factor_product_on(F, ch.super, ghat);
    scatter_symmetric(SF, ch.lo, ch.up, c.S);
  }
  // 3. The exact prediction of that Gaussian, Y_b = Mᵀ Ŝ M, formed and
  // factored by CHOLMOD. Its ordering is the cheapest to factor of COLAMD
  // on X (Y_b = X Xᵀ, X = Mᵀ Ĝ), two nested dissections of Y_b's pattern
  // and, where COLAMD's is heavy, METIS on X (analyze_gram), analyzed once
  // per pattern; Y_b is then formed in that ordering, lower triangle
  // (congruence_lower), which CHOLMOD's factorization reads as it is
  // (analyze_permuted: no permutation and transposition of Y_b per
  // prediction, 4 % of the default run). Ĝ's pattern is added to X's, and
  // F's to Y_b's, as explicit zeros, so that the factor holds F whatever
  // M's diagonal: the selected inversion below must cover F.
  if (!c.b_analyzed) {
    const SpMat Ghat = factor_matrix(F, ghat);
    const SpMat Mt = M.transpose();
    const SpMat X = Mt * Ghat + 0.0 * Ghat;
    congruence_lower(M, RelabeledTranspose(M, nullptr), c.S, &c.S, c.Yb, Form::kPattern);  // original ordering: for the analysis
    c.chol_b.analyze_gram(X, &c.Yb, detail::Triangle::kLower);
    c.b_perm = c.chol_b.ordering();
    c.b_inv.assign(c.b_perm.size(), 0);
    for (size_t k = 0; k < c.b_perm.size(); ++k) c.b_inv[static_cast<size_t>(c.b_perm[k])] = static_cast<int>(k);
    c.Mt = RelabeledTranspose(M, &c.b_inv);
    congruence_lower(M, c.Mt, c.S, &c.S, c.Yb, Form::kPatternAndValues, &c.b_perm, &c.b_inv);
    c.chol_b.analyze_permuted(c.Yb, c.b_perm);
    c.b_analyzed = true;
  } else {
    c.Mt.gather(M);
    congruence_lower(M, c.Mt, c.S, nullptr, c.Yb, Form::kValues, &c.b_perm, &c.b_inv);
  }
  c.chol_b.factorize_analyzed(c.Yb, "information filter predict: factorization of Mᵀ S M", detail::Triangle::kLower);
  summary_.factor_flops = c.chol_b.flops();
  const detail::SelectedInverse& Pb = c.chol_b.selected_inverse();
  summary_.factor_nonzeros = static_cast<long>(Pb.values.size());
  // 4. Back to F: the max-det completion of the predicted covariance on F
  // — its factor G computed when first needed (the next prediction starts
  // from P itself). (F's entries located once per analysis in Pb's layout.)
  if (c.f_in_b.empty()) c.f_in_b = positions_in(Pb, F, "information filter predict: the factor of Mᵀ S M");
  QF.resize(nnzF);
  for (size_t p = 0; p < nnzF; ++p) QF[p] = Pb.values[static_cast<size_t>(c.f_in_b[p])];
  c.comp = std::make_shared<Completion>(c.chordal, std::move(QF), "information filter predict (P⁻)");
  y_pending_ = true;  // Y = G Gᵀ, formed when asked for (Y())
  summary_.information_nonzeros = 2 * static_cast<long>(nnzF) - n;
}

void InformationFilter::predict_truncate(const SpMat& M, const Eigen::VectorXd& W) {
  const int n = size();
  const int k = options_.pattern_rings, pad = options_.padding_rings;
  const SpMat Pk = ring_pattern(M, k);
  const SpMat Ppad = pad > 0 ? ring_pattern(M, k + pad) : Pk;
  const Eigen::VectorXd Winv = W.cwiseInverse();
  // A = Y + W⁻¹ on the padded pattern (explicit zeros kept for the analysis).
  SpMat A = Y() + SpMat(Winv.asDiagonal()) + 0.0 * Ppad;
  A.makeCompressed();
  if (!factor_) factor_ = std::make_unique<Factor>();
  factor_->chol.factorize(A, "information filter predict: factorization of Y + W⁻¹", nullptr, detail::Triangle::kUpper);
  summary_.factor_flops = factor_->chol.flops();
  const detail::SelectedInverse& Z = factor_->chol.selected_inverse();
  summary_.factor_nonzeros = static_cast<long>(Z.values.size());
  // S = W⁻¹ − W⁻¹ Z W⁻¹ on the padded pattern (Woodbury).
  SpMat S = Ppad;
  for (int c = 0; c < n; ++c)
    for (SpMat::InnerIterator it(S, c); it; ++it) {
      const int r = static_cast<int>(it.row());
      const double z = Z.at(r, c);
      FIELDSENSE_DEMAND(std::isfinite(z));
      it.valueRef() = (r == c ? Winv[r] : 0.0) - Winv[r] * z * Winv[c];
    }
  // Y⁻ = Mᵀ S M, exact on the k-ring, truncated there.
  SpMat Yfull = SpMat(M.transpose()) * (S * M);
  SpMat Ynew = Yfull.cwiseProduct(Pk);
  if (options_.compensate) {
    // Conservative truncation: the dropped entries E (beyond the k-ring) are
    // replaced by diag(Σ_j |E_ij|), so that Y_exact − Y_new = E + R ⪰ 0
    // (diagonally dominant): less information than exact, never more.
    Eigen::VectorXd r = Eigen::VectorXd::Zero(n);
    const SpMat E = Yfull - Ynew;
    for (int c = 0; c < n; ++c)
      for (SpMat::InnerIterator it(E, c); it; ++it)
        if (it.row() != c) r[c] += std::abs(it.value());
    Ynew -= SpMat(r.asDiagonal());
  }
  Y_ = 0.5 * (Ynew + SpMat(Ynew.transpose()));
  Y_.makeCompressed();
}

void InformationFilter::reset_variables(const std::vector<int>& indices, const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) {
  const int n = size();
  check_reset(indices, mean, variance, n);
  if (indices.empty()) return;
  const fieldsense::detail::ThreadScope threads(n < fieldsense::detail::kSerialBelow);
  std::vector<double> var(static_cast<size_t>(n), 0.0);  // > 0: reset to this variance
  for (size_t a = 0; a < indices.size(); ++a) var[static_cast<size_t>(indices[a])] = variance[static_cast<Eigen::Index>(a)];
  if (maxdet_ && maxdet_->comp) {
    // Y = the max-det completion of P on F: zero the variables' rows and
    // columns of P on F and set their variances. Uncorrelated already, G
    // changes only on their diagonal (G's column j is √d_j (e_j − u) with
    // u = 0, and no other column reaches row j); else G is completed anew.
    auto& c = *maxdet_;
    if (c.comp.use_count() > 1) c.comp = std::make_shared<Completion>(*c.comp);  // shared with a copy or a snapshot
    Completion& comp = *c.comp;
    std::vector<double>& P = comp.P_to_reset();
    const detail::SelectedInverse& F = c.chordal->F;
    bool coupled = false;
    for (int j = 0; j < n; ++j) {
      const int gj = F.perm[static_cast<size_t>(j)];
      const int p0 = F.colptr[static_cast<size_t>(j)], p1 = F.colptr[static_cast<size_t>(j) + 1];
      if (var[static_cast<size_t>(gj)] > 0) {
        P[static_cast<size_t>(p0)] = var[static_cast<size_t>(gj)];
        comp.set_G_if_computed(static_cast<size_t>(p0), 1.0 / std::sqrt(var[static_cast<size_t>(gj)]));
      }
      for (int p = p0 + 1; p < p1; ++p) {
        const int gi = F.perm[static_cast<size_t>(F.rowind[static_cast<size_t>(p)])];
        if (var[static_cast<size_t>(gi)] > 0 || var[static_cast<size_t>(gj)] > 0) {
          coupled = coupled || P[static_cast<size_t>(p)] != 0.0;
          P[static_cast<size_t>(p)] = 0.0;
        }
      }
    }
    if (coupled) comp.recomplete("information filter reset");
    y_pending_ = true;
  } else {
    const SpMat& Y0 = Y();
    bool coupled = false;
    for (int i : indices)
      for (SpMat::InnerIterator it(Y0, i); it; ++it)
        if (it.row() != i && it.value() != 0.0) coupled = true;
    if (!coupled) {
      // Uncorrelated: only the diagonal entries change (Y stores both
      // triangles, so column i holds all of row i).
      for (int i : indices)
        for (SpMat::InnerIterator it(Y_, i); it; ++it)
          if (it.row() == i) it.valueRef() = 1.0 / var[static_cast<size_t>(i)];
    } else {
      // Exact: marginalize them out, append them as independent priors and
      // move them back to their places.
      std::vector<int> sorted = indices;
      std::sort(sorted.begin(), sorted.end());
      Eigen::VectorXd m(static_cast<Eigen::Index>(sorted.size())), v(m.size());
      for (size_t a = 0; a < sorted.size(); ++a) v[static_cast<Eigen::Index>(a)] = var[static_cast<size_t>(sorted[a])];
      m.setZero();
      remove_variables(sorted);
      add_variables(m, v);
      // State order now: the kept variables, then `sorted`; back to the original.
      Eigen::VectorXi to(n);  // new position → original index
      std::vector<char> is_reset(static_cast<size_t>(n), 0);
      for (int i : sorted) is_reset[static_cast<size_t>(i)] = 1;
      int k = 0;
      for (int i = 0; i < n; ++i)
        if (!is_reset[static_cast<size_t>(i)]) to[k++] = i;
      for (int i : sorted) to[k++] = i;
      const Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> perm(to);
      SpMat Yp;
      Yp = Y().twistedBy(perm);  // P Y Pᵀ: entry (a, b) to (to[a], to[b])
      Y_ = std::move(Yp);
      Y_.makeCompressed();
      x_ = Eigen::VectorXd(perm * x_);
      maxdet_.reset();
    }
  }
  for (size_t a = 0; a < indices.size(); ++a) x_[indices[a]] = mean[static_cast<Eigen::Index>(a)];
  factor_valid_ = false;
}

void InformationFilter::update(const SpMat& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z) {
  const auto t0 = std::chrono::steady_clock::now();
  check_measurement(C, V, z, size());
  if (C.rows() == 0) return;
  const fieldsense::detail::ThreadScope threads(size() < fieldsense::detail::kSerialBelow);
  const SpMat CtVinv = SpMat(C.transpose()) * SpMat(V.cwiseInverse().asDiagonal());
  Y_ = Y() + CtVinv * C;
  Y_.makeCompressed();
  factor_valid_ = false;
  if (maxdet_) maxdet_->comp.reset();
  const Eigen::VectorXd innovation = z - C * x_;
  x_ += factor().chol.solve(Eigen::VectorXd(CtVinv * innovation));
  summary_.update_seconds = seconds_since(t0);
}

Eigen::VectorXd InformationFilter::marginal_variances() const {
  const fieldsense::detail::ThreadScope threads(size() < fieldsense::detail::kSerialBelow);
  // Y from the last prediction: the max-det completion of the covariance P on F.
  if (maxdet_ && maxdet_->comp) return completion_variances(*maxdet_->comp);
  const detail::SelectedInverse& Z = factor().chol.selected_inverse();
  Eigen::VectorXd d(size());
  for (int i = 0; i < size(); ++i) d[i] = Z.at(i, i);
  return d;
}

Eigen::MatrixXd InformationFilter::covariance_block(const std::vector<int>& idx) const {
  const int n = size();
  for (int i : idx)
    if (i < 0 || i >= n) throw InputError("covariance_block: index " + std::to_string(i) + " outside the state of " + std::to_string(n));
  const Factor& F = [&]() -> const Factor& {
    const fieldsense::detail::ThreadScope threads(n < fieldsense::detail::kSerialBelow);
    return factor();  // before the parallel region: the factor is built once
  }();
  const Eigen::Index m = static_cast<Eigen::Index>(idx.size());
  Eigen::MatrixXd B(m, m);
  // Columns in chunks (memory n × chunk), the chunks shared among threads,
  // each with its own cholmod_common.
  const Eigen::Index chunk = 256;
  const long chunks = static_cast<long>((m + chunk - 1) / chunk);
  std::exception_ptr error;  // an exception may not leave a parallel region
#pragma omp parallel if (chunks > 1)
  {
    detail::CholmodCommon common;
#pragma omp for schedule(dynamic, 1)
    for (long c = 0; c < chunks; ++c) {
      try {
        const Eigen::Index c0 = c * chunk, cn = std::min(chunk, m - c0);
        Eigen::MatrixXd E = Eigen::MatrixXd::Zero(n, cn);
        for (Eigen::Index a = 0; a < cn; ++a) E(idx[static_cast<size_t>(c0 + a)], a) = 1.0;
        const Eigen::MatrixXd X = F.chol.solve(E, common);
        for (Eigen::Index a = 0; a < cn; ++a)
          for (Eigen::Index r = 0; r < m; ++r) B(r, c0 + a) = X(idx[static_cast<size_t>(r)], a);
      } catch (...) {
#pragma omp critical
        if (!error) error = std::current_exception();
      }
    }
  }
  if (error) std::rethrow_exception(error);
  return 0.5 * (B + B.transpose());
}

std::unique_ptr<Filter> InformationFilter::clone() const {
  auto c = std::make_unique<InformationFilter>(options_);
  c->x_ = x_;
  c->Y_ = Y();
  c->summary_ = summary_;
  // The prediction's pattern and analyses: a prediction on the copy with
  // the same model pattern (the planner's look-ahead) reuses them.
  if (maxdet_) c->maxdet_ = std::make_unique<MaxDetCache>(*maxdet_);
  return c;
}

double InformationFilter::log_det_information() const { return factor().chol.log_det(); }

Eigen::MatrixXd InformationFilter::covariance_times(const Eigen::MatrixXd& R) const {
  if (R.rows() != size()) throw InputError("covariance_times: R has " + std::to_string(R.rows()) + " rows, the state " + std::to_string(size()));
  if (R.cols() == 0 || size() == 0) return Eigen::MatrixXd::Zero(R.rows(), R.cols());
  const fieldsense::detail::ThreadScope threads(size() < fieldsense::detail::kSerialBelow);
  return factor().chol.solve(R);
}

void InformationFilter::shift_mean(const Eigen::VectorXd& delta) {
  if (delta.size() != size()) throw InputError("shift_mean: delta has " + std::to_string(delta.size()) + " entries, the state " + std::to_string(size()));
  x_ += delta;
}

double InformationFilter::nees(const Eigen::VectorXd& x_true) const {
  return information_nees(x_, x_true, y_pending_ ? maxdet_->comp.get() : nullptr, [this]() -> const SpMat& { return Y(); });
}

std::unique_ptr<const BeliefSnapshot> InformationFilter::snapshot() const {
  if (maxdet_ && maxdet_->comp) return std::make_unique<CompletionSnapshot>(x_, maxdet_->comp);
  return Filter::snapshot();
}

}  // namespace fieldsense::filter
