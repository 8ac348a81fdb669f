// The maximum-determinant completion behind the sparse filter's
// prediction (docs/filter.md): internal to core/src/filter.
//
// The maximum-determinant completion on a chordal pattern (Dempster's covariance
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
#pragma once

#include <Eigen/SparseCore>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "cholmod_cholesky.h"
#include "thread_scope.h"
#include "fieldsense/filter/belief.h"

namespace fieldsense::filter::detail {

using SpMat = Eigen::SparseMatrix<double>;

// Fundamental supernodes of a chordal factor pattern: column j + 1 joins
// column j's supernode when struct(j) = {j} ∪ struct(j + 1).
std::vector<int> supernodes(const detail::SelectedInverse& F);

// G on F's layout from Q on F's layout (QF[p] = Q at entry p of F).
std::vector<double> maxdet_factor(const detail::SelectedInverse& F, const std::vector<int>& super,
                                  const std::vector<double>& QF, const std::string& what);

// The lower-triangular factor G on F's pattern, in the original ordering.
SpMat factor_matrix(const detail::SelectedInverse& F, const std::vector<double>& G);

// F's pattern in the original ordering, both triangles, as a compressed
// matrix with zero values, and where each entry p of F's layout (the lower
// triangle in F's ordering) lies in it: at lo[p] and up[p] (the same for a
// diagonal entry). Two bucket passes, by rows and then by columns, so that
// each column's rows come out sorted: no search, no triplet sort (the
// pattern changes at most steps of the default run, so this runs often: a
// binary search per entry costs 5 % of the run).
void symmetric_layout(const detail::SelectedInverse& F, SpMat& S, std::vector<int>& lo, std::vector<int>& up);

// Values QF on F's layout written into S (from symmetric_layout).
void scatter_symmetric(const std::vector<double>& QF, const std::vector<int>& lo, const std::vector<int>& up, SpMat& S);

// Y = G Gᵀ in the original ordering, both triangles, on F's pattern (the
// pattern of G Gᵀ for a factor on a chordal pattern). Supernode by
// supernode: its dense block B (the columns J over the clique's rows) adds
// B Bᵀ to the clique's entries, one BLAS syrk each, scattered into F's
// layout (the clique's rows below each of its rows lie in that row's
// column). Several times faster than the general sparse product.
std::vector<double> factor_product_on(const detail::SelectedInverse& F, const std::vector<int>& super,
                                      const std::vector<double>& G);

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
SpMat completion_information(const Completion& comp);

// diag P in the original ordering: the completion's inverse agrees with P
// on F, diagonal included.
Eigen::VectorXd completion_variances(const Completion& comp);

// NEES of the belief N(x, Y⁻¹) against x_true (Filter::nees). `Y` gives
// the information matrix; with `comp` (Y = G Gᵀ from that completion) a
// complete truth's NEES is ‖Gᵀ e‖², without forming Y.
double information_nees(const Eigen::VectorXd& x, const Eigen::VectorXd& x_true, const Completion* comp,
                        const std::function<const SpMat&()>& Y);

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

}  // namespace fieldsense::filter::detail
