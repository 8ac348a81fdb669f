// What every filter::Filter must do, whatever its representation: one typed
// suite run on each kind (a new kind joins the list of types). References:
// the scalar Kalman update in closed form, and the filter's own run
// continued without a checkpoint.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <memory>

#include "chain_model.h"
#include "fieldsense/error.h"
#include "fieldsense/filter/filter.h"
#include "fieldsense/filter/parameter_filter.h"

namespace fieldsense::filter {
namespace {

struct Dense {
  static std::unique_ptr<Filter> make() { return std::make_unique<DenseKalmanFilter>(); }
};
struct SparseMaxDet {
  static std::unique_ptr<Filter> make() { return std::make_unique<InformationFilter>(); }
};
struct SparseTruncate {
  static std::unique_ptr<Filter> make() {
    InformationFilterOptions o;
    o.prediction = SparsePrediction::kTruncate;
    return std::make_unique<InformationFilter>(o);
  }
};
// Two model parameters beside a sparse state.
struct WithParameters {
  static std::unique_ptr<Filter> make() {
    return std::make_unique<ParameterFilter>(std::make_unique<InformationFilter>(), Eigen::Vector2d(1.0, 0.5),
                                             Eigen::Vector2d(0.04, 0.01).asDiagonal().toDenseMatrix());
  }
};

// 64 members; the taper of the chain's graph (4 edges) once predicted.
struct Ensemble {
  static std::unique_ptr<Filter> make() {
    EnsembleOptions o;
    o.members = 64;
    return std::make_unique<EnsembleKalmanFilter>(o);
  }
};

// The low-rank deficit filter at a tight tolerance.
struct LowRank {
  static std::unique_ptr<Filter> make() {
    LowRankOptions o;
    o.tolerance = 1e-10;
    return std::make_unique<LowRankFilter>(o);
  }
};

template <typename Kind>
class FilterConformance : public ::testing::Test {};
using Kinds = ::testing::Types<Dense, SparseMaxDet, SparseTruncate, WithParameters, Ensemble, LowRank>;
TYPED_TEST_SUITE(FilterConformance, Kinds);

// A chain of 40 cells, a few steps and two captures of alternate cells.
void drive(Filter& f, int from_step, int to_step) {
  const int n = f.size();
  const Eigen::SparseMatrix<double> M = testing::chain_step(n, 0.3, 0.01);
  const Eigen::VectorXd W = Eigen::VectorXd::Constant(n, 4.0);
  for (int s = from_step; s < to_step; ++s) {
    f.predict(M, W, f.mean() * 0.999);
    if (s % 3 == 2) {
      std::vector<int> seen;
      for (int i = s % 2; i < n; i += 2) seen.push_back(i);
      const Eigen::VectorXd z = Eigen::VectorXd::LinSpaced(static_cast<Eigen::Index>(seen.size()), 900, 1100);
      f.update(testing::selection(seen, n), Eigen::VectorXd::Constant(static_cast<Eigen::Index>(seen.size()), 9.0), z);
    }
  }
}

void started(const std::unique_ptr<Filter>& f) {
  f->add_variables(Eigen::VectorXd::LinSpaced(40, 800, 1200), Eigen::VectorXd::Constant(40, 2500.0));
}

// Reference: the closed form. An independent variable with prior N(m, p)
// measured as z with variance v: posterior mean m + p/(p+v)·(z − m),
// variance p·v/(p+v); the other variables untouched.
TYPED_TEST(FilterConformance, ScalarUpdateIsTheClosedForm) {
  const std::unique_ptr<Filter> f = TypeParam::make();
  f->add_variables(Eigen::Vector3d(1000, 800, 600), Eigen::Vector3d(400, 100, 900));
  f->update(testing::selection({1}, 3), Eigen::VectorXd::Constant(1, 25.0), Eigen::VectorXd::Constant(1, 830.0));
  const double p = 100, v = 25;
  EXPECT_NEAR(f->mean()[1], 800 + p / (p + v) * 30, 1e-9);
  const Eigen::VectorXd var = f->marginal_variances();
  EXPECT_NEAR(var[1], p * v / (p + v), 1e-9);
  EXPECT_NEAR(var[0], 400, 1e-9);
  EXPECT_NEAR(var[2], 900, 1e-9);
  EXPECT_NEAR(f->mean()[0], 1000, 1e-9);
}

// A run continued from checkpoint() in a new filter of the same kind
// computes what the uninterrupted one does: bit for bit from a checkpoint
// taken after an update (where the runner takes them), to rounding after a
// prediction (the max-det filter then holds the covariance on its pattern,
// the restored one factors Y).
TYPED_TEST(FilterConformance, RestoredCheckpointContinuesTheRun) {
  for (const int at : {6, 7}) {  // after the update of step 5; after the prediction of step 6
    const std::unique_ptr<Filter> a = TypeParam::make();
    started(a);
    drive(*a, 0, at);
    const FilterState state = a->checkpoint();
    const std::unique_ptr<Filter> b = TypeParam::make();
    b->restore(state);
    EXPECT_EQ(b->mean(), a->mean());
    drive(*a, at, 12);
    drive(*b, at, 12);
    const Eigen::VectorXd va = a->marginal_variances(), vb = b->marginal_variances();
    if (at == 6) {
      EXPECT_EQ(b->mean(), a->mean());
      EXPECT_EQ(vb, va);
      EXPECT_EQ(b->log_det_information(), a->log_det_information());
    } else {
      EXPECT_LT((b->mean() - a->mean()).cwiseAbs().maxCoeff(), 1e-9);
      EXPECT_LT(((vb - va).array() / va.array()).abs().maxCoeff(), 1e-10);
    }
  }
}

// A state of another kind, or with sizes that do not agree, is refused.
TYPED_TEST(FilterConformance, RestoreRefusesAStateThatDoesNotFit) {
  const std::unique_ptr<Filter> a = TypeParam::make();
  started(a);
  FilterState other = a->checkpoint();
  other.kind = other.kind == "dense" ? "sparse" : "dense";
  const std::unique_ptr<Filter> b = TypeParam::make();
  EXPECT_THROW(b->restore(other), InputError);
  FilterState short_mean = a->checkpoint();
  short_mean.mean.conservativeResize(10);
  EXPECT_THROW(b->restore(short_mean), InputError);
  FilterState nan_mean = a->checkpoint();
  nan_mean.mean[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(b->restore(nan_mean), InputError);
}

// cross_covariance(rows, cols) is the covariance block of their union read
// at rows × cols (rows and columns overlapping, in any order); an index
// outside the state is refused.
TYPED_TEST(FilterConformance, CrossCovarianceIsTheBlockOfTheUnion) {
  const std::unique_ptr<Filter> f = TypeParam::make();
  started(f);
  drive(*f, 0, 7);  // after a prediction: the max-det filter holds its completion
  const std::vector<int> rows = {3, 17, 0, 39, 8}, cols = {8, 21, 3};
  const std::vector<int> all = {0, 3, 8, 17, 21, 39};
  const Eigen::MatrixXd B = f->covariance_block(all), X = f->cross_covariance(rows, cols);
  ASSERT_EQ(X.rows(), 5);
  ASSERT_EQ(X.cols(), 3);
  const auto at = [&](int i) { return static_cast<Eigen::Index>(std::find(all.begin(), all.end(), i) - all.begin()); };
  const double scale = B.diagonal().maxCoeff();
  for (size_t r = 0; r < rows.size(); ++r)
    for (size_t c = 0; c < cols.size(); ++c)
      EXPECT_NEAR(X(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)), B(at(rows[r]), at(cols[c])), 1e-9 * scale)
          << rows[r] << ", " << cols[c];
  EXPECT_GT(std::abs(X(0, 0)), 1e-3 * scale);  // (3, 8): correlated along the chain
  EXPECT_THROW(f->cross_covariance({0, 40}, {1}), InputError);
  EXPECT_THROW(f->cross_covariance({0}, {-1}), InputError);
}

// A clone moves on its own: the original's belief stays.
TYPED_TEST(FilterConformance, CloneIsIndependent) {
  const std::unique_ptr<Filter> a = TypeParam::make();
  started(a);
  drive(*a, 0, 4);
  const Eigen::VectorXd mean = a->mean(), var = a->marginal_variances();
  const std::unique_ptr<Filter> c = a->clone();
  drive(*c, 4, 9);
  EXPECT_EQ(a->mean(), mean);
  EXPECT_EQ(a->marginal_variances(), var);
  EXPECT_GT((c->mean() - mean).cwiseAbs().maxCoeff(), 1.0);
}

}  // namespace
}  // namespace fieldsense::filter
