#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <functional>
#include <mutex>

#include "chordal_completion.h"
#include "cholmod_cholesky.h"
#include "congruence.h"
#include "dense_blas.h"
#include "thread_scope.h"
#include "fieldsense/error.h"
#include "fieldsense/filter/information_filter.h"
#include "fieldsense/filter/ring_pattern.h"

namespace fieldsense::filter {
namespace {

using SpMat = Eigen::SparseMatrix<double>;
using detail::Chordal;
using detail::Completion;
using detail::CompletionSnapshot;
using detail::completion_information;
using detail::completion_variances;
using detail::congruence_lower;
using detail::factor_matrix;
using detail::information_nees;
using detail::Form;
using detail::maxdet_factor;
using detail::padded;
using detail::positions_in;
using detail::RelabeledTranspose;
using detail::scatter_symmetric;
using detail::supernodes;
using detail::symmetric_layout;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

void InformationFilterOptions::validate() const {
  check_fields("filter", *this);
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
  check_indices(idx, size(), "covariance_block");
  const Eigen::MatrixXd B = cross_covariance(idx, idx);
  return 0.5 * (B + B.transpose());
}

Eigen::MatrixXd InformationFilter::cross_covariance(const std::vector<int>& rows, const std::vector<int>& cols) const {
  const int n = size();
  check_indices(rows, n, "cross_covariance");
  check_indices(cols, n, "cross_covariance");
  const Factor& F = [&]() -> const Factor& {
    const fieldsense::detail::ThreadScope threads(n < fieldsense::detail::kSerialBelow);
    return factor();  // before the parallel region: the factor is built once
  }();
  const Eigen::Index m = static_cast<Eigen::Index>(rows.size()), k = static_cast<Eigen::Index>(cols.size());
  Eigen::MatrixXd B(m, k);
  // Columns in chunks (memory n × chunk), the chunks shared among threads,
  // each with its own cholmod_common: 256 columns each, or two halves of
  // up to 512 (both threads busy on a few hundred columns); by the count
  // alone, so that the result does not depend on the threads.
  const Eigen::Index chunk = k > 512 ? 256 : std::max<Eigen::Index>(32, (k + 1) / 2);
  const long chunks = static_cast<long>((k + chunk - 1) / chunk);
  // One chunk: its solve on this thread alone. Outside an active region
  // the solve's BLAS otherwise runs on the whole team (64 columns of a
  // 10k-point belief took 136 ms on 2 threads, 14 ms on one).
  const fieldsense::detail::ThreadScope serial(chunks <= 1);
  std::exception_ptr error;  // an exception may not leave a parallel region
#pragma omp parallel if (chunks > 1)
  {
    detail::CholmodCommon common;
#pragma omp for schedule(dynamic, 1)
    for (long c = 0; c < chunks; ++c) {
      try {
        const Eigen::Index c0 = c * chunk, cn = std::min(chunk, k - c0);
        Eigen::MatrixXd E = Eigen::MatrixXd::Zero(n, cn);
        for (Eigen::Index a = 0; a < cn; ++a) E(cols[static_cast<size_t>(c0 + a)], a) = 1.0;
        const Eigen::MatrixXd X = F.chol.solve(E, common);
        for (Eigen::Index a = 0; a < cn; ++a)
          for (Eigen::Index r = 0; r < m; ++r) B(r, c0 + a) = X(rows[static_cast<size_t>(r)], a);
      } catch (...) {
#pragma omp critical
        if (!error) error = std::current_exception();
      }
    }
  }
  if (error) std::rethrow_exception(error);
  return B;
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
