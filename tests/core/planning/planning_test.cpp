// References: log-determinants of dense matrices (the information form of
// the gain, ½[log det(Y + Cᵀ V⁻¹ C) − log det Y], against our covariance
// block route), the scalar formula ½ log(1 + σ²/V), and hand-built beliefs
// whose best view is known.
#include <gtest/gtest.h>
#include <omp.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <random>

#include "fieldsense/error.h"
#include "fieldsense/filter/filter.h"
#include "fieldsense/geometry/neighbour_graph.h"
#include "fieldsense/model/thermal_network.h"
#include "fieldsense/planning/planner.h"

namespace fieldsense::planning {
namespace {

using SpMat = Eigen::SparseMatrix<double>;
using sensing::Observation;

// A 2,000-point belief with correlations: a 20 × 25 × 4 lattice, a few
// predictions and one update of the sparse filter.
const filter::InformationFilter& correlated_belief() {
  static const filter::InformationFilter belief = [] {
  std::vector<std::array<int, 3>> ijk;
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 25; ++j)
      for (int i = 0; i < 20; ++i) ijk.push_back({i, j, k});
  const Eigen::Vector3d h(0.002, 0.002, 0.0015);
  const geometry::NeighbourGraph g = geometry::lattice_graph(ijk, h);
  model::ThermalNetwork net;
  net.resize(static_cast<int>(ijk.size()));
  for (int p = 0; p < net.size(); ++p) net.capacity[p] = 7900 * 500 * h.prod();
  for (const auto& e : g.edges) net.links.push_back({e.i, e.j, 20 * e.factor});
  const SpMat M = model::implicit_step_matrix(net.jacobian(Eigen::VectorXd::Constant(net.size(), 1000)), 0.15);
  const int n = net.size();
  filter::InformationFilter f;
  f.add_variables(Eigen::VectorXd::Constant(n, 1000), Eigen::VectorXd::Constant(n, 400));
  for (int s = 0; s < 2; ++s) f.predict(M, Eigen::VectorXd::Constant(n, 7.5), f.mean());
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0, r = 0; i < n; i += 7) t.emplace_back(r++, i, 1.0);
  SpMat C((n + 6) / 7, n);
  C.setFromTriplets(t.begin(), t.end());
  f.update(C, Eigen::VectorXd::Constant(C.rows(), 9.0), C * f.mean());
  return f;
  }();
  return belief;
}

std::vector<Observation> random_views(int n, int count, int size, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> start(0, n - 1);
  std::uniform_real_distribution<double> var(1.0, 16.0);
  std::vector<Observation> views;
  for (int v = 0; v < count; ++v) {
    // A compact patch (neighbouring indices) like a camera footprint, plus a few scattered points.
    std::vector<int> idx;
    const int s0 = start(rng);
    for (int k = 0; k < size; ++k) idx.push_back((s0 + k * (k % 3 == 0 ? 1 : 20)) % n);
    std::sort(idx.begin(), idx.end());
    idx.erase(std::unique(idx.begin(), idx.end()), idx.end());
    Observation o;
    o.indices = idx;
    o.variance.resize(static_cast<Eigen::Index>(idx.size()));
    for (auto& x : o.variance) x = var(rng);
    views.push_back(o);
  }
  return views;
}

double dense_log_det(const Eigen::MatrixXd& A) {
  const Eigen::LLT<Eigen::MatrixXd> llt(A);
  EXPECT_EQ(llt.info(), Eigen::Success);
  return 2.0 * llt.matrixLLT().diagonal().array().log().sum();
}

TEST(InformationGain, EqualsTheDenseInformationFormReference) {
  const filter::InformationFilter& f = correlated_belief();
  const int n = f.size();
  ASSERT_EQ(n, 2000);
  const std::vector<Observation> views = random_views(n, 8, 60, 4);
  const std::vector<double> ig = information_gains(f, views);
  const Eigen::MatrixXd Y(f.information());
  const double ld = dense_log_det(Y);
  for (size_t v = 0; v < views.size(); ++v) {
    Eigen::MatrixXd Yp = Y;
    for (size_t k = 0; k < views[v].indices.size(); ++k)
      Yp(views[v].indices[k], views[v].indices[k]) += 1.0 / views[v].variance[static_cast<Eigen::Index>(k)];
    const double ref = 0.5 * (dense_log_det(Yp) - ld);
    EXPECT_NEAR(ig[v], ref, 1e-8 * std::abs(ref)) << "view " << v;
    EXPECT_GT(ig[v], 0);
  }
}

TEST(InformationGain, BitIdenticalWithOneAndTwoThreads) {
  const filter::InformationFilter& f = correlated_belief();
  const std::vector<Observation> views = random_views(f.size(), 40, 80, 9);
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  const std::vector<double> one = information_gains(f, views);
  omp_set_num_threads(2);
  const std::vector<double> two = information_gains(f, views);
  omp_set_num_threads(saved);
  ASSERT_EQ(one.size(), two.size());
  for (size_t v = 0; v < one.size(); ++v) EXPECT_EQ(one[v], two[v]) << "view " << v;
}

// The expected error reduction against the dense Kalman update: P from the
// dense inverse of the information matrix, P' = P − P Cᵀ (C P Cᵀ + V)⁻¹ C P
// per view, Σ (√P_ii − √P'_ii) over the union of the views' points.
TEST(ErrorReduction, EqualsTheDenseKalmanUpdate) {
  const filter::InformationFilter& f = correlated_belief();
  const int n = f.size();
  const std::vector<Observation> views = random_views(n, 6, 60, 5);
  const std::vector<double> red = error_reductions(f, views);
  const Eigen::MatrixXd P = Eigen::MatrixXd(f.information()).inverse();
  std::vector<int> u;
  for (const auto& v : views) u.insert(u.end(), v.indices.begin(), v.indices.end());
  std::sort(u.begin(), u.end());
  u.erase(std::unique(u.begin(), u.end()), u.end());
  for (size_t v = 0; v < views.size(); ++v) {
    const Eigen::Index m = static_cast<Eigen::Index>(views[v].indices.size());
    Eigen::MatrixXd C = Eigen::MatrixXd::Zero(m, n);
    for (Eigen::Index k = 0; k < m; ++k) C(k, views[v].indices[static_cast<size_t>(k)]) = 1.0;
    const Eigen::MatrixXd S = C * P * C.transpose() + Eigen::MatrixXd(views[v].variance.asDiagonal());
    const Eigen::MatrixXd Pp = P - P * C.transpose() * S.llt().solve(C * P);
    double ref = 0;
    for (int i : u) ref += std::sqrt(P(i, i)) - std::sqrt(Pp(i, i));
    EXPECT_NEAR(red[v], ref, 1e-8 * ref) << "view " << v;
    // More than the view's own points: the correlations reach beyond it.
    double own = 0;
    for (int i : views[v].indices) own += std::sqrt(P(i, i)) - std::sqrt(Pp(i, i));
    EXPECT_GT(ref, own * (1 + 1e-6)) << "view " << v;
  }
  EXPECT_THROW(error_reductions(f, {Observation{{n}, Eigen::VectorXd::Ones(1)}}), InputError);
  EXPECT_THROW(error_reductions(f, {Observation{{0}, Eigen::VectorXd::Zero(1)}}), InputError);
  EXPECT_TRUE(error_reductions(f, {}).empty());
}

TEST(ErrorReduction, BitIdenticalWithOneAndTwoThreads) {
  const filter::InformationFilter& f = correlated_belief();
  const std::vector<Observation> views = random_views(f.size(), 40, 80, 9);
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  const std::vector<double> one = error_reductions(f, views);
  omp_set_num_threads(2);
  const std::vector<double> two = error_reductions(f, views);
  omp_set_num_threads(saved);
  ASSERT_EQ(one.size(), two.size());
  for (size_t v = 0; v < one.size(); ++v) EXPECT_EQ(one[v], two[v]) << "view " << v;
}

// Where the two criteria part: on a diagonal belief a view of one point of
// variance 2,500 K² against a view of ten of 40 K² (readings of 4 K²). The
// information gain prefers the ten (10 · ½ log 11 = 12.0 against ½ log 626
// = 3.22), the error reduction the one (50 − √(2500·4/2504) = 48.0 K
// against 10 (√40 − √(160/44)) = 44.2 K).
TEST(ErrorReduction, WeighsAPointByHowFarOffItCanBe) {
  filter::DenseKalmanFilter f;
  Eigen::VectorXd var = Eigen::VectorXd::Constant(11, 40.0);
  var[0] = 2500;
  f.add_variables(Eigen::VectorXd::Constant(11, 1000), var);
  Observation one{{0}, Eigen::VectorXd::Constant(1, 4.0)}, ten;
  for (int i = 1; i <= 10; ++i) ten.indices.push_back(i);
  ten.variance = Eigen::VectorXd::Constant(10, 4.0);
  const std::vector<double> ig = information_gains(f, {one, ten}), red = error_reductions(f, {one, ten});
  EXPECT_NEAR(ig[0], 0.5 * std::log(626.0), 1e-12);
  EXPECT_NEAR(ig[1], 5 * std::log(11.0), 1e-12);
  EXPECT_NEAR(red[0], 50 - std::sqrt(2500.0 * 4 / 2504), 1e-12);
  EXPECT_NEAR(red[1], 10 * (std::sqrt(40.0) - std::sqrt(160.0 / 44)), 1e-12);
  const std::vector<CandidateView> views(2);
  EXPECT_EQ(best_view(ig, views, Rule::kInformationRate), 1);
  EXPECT_EQ(best_view(red, views, Rule::kErrorRate), 0);
  EXPECT_EQ(parse_rule("error_rate"), Rule::kErrorRate);
  EXPECT_THROW(best_view_bounded(f, {one, ten}, views, Rule::kErrorRate), InputError);
}

// The bounded search picks the exhaustive search's view (best_view over
// information_gains) with its exact gain, by either rule, on views of very
// different sizes and travel times (where most are stopped by their bound)
// and on views of one size (where the bound prunes less); the same choice
// and gain with one thread and two.
TEST(InformationGain, BoundedChoiceIsTheExhaustiveBest) {
  const filter::InformationFilter& f = correlated_belief();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> travel(0.5, 12.0);
  for (const bool mixed : {true, false}) {
    std::vector<Observation> views;
    for (int v = 0; v < 30; ++v) {
      const int size = mixed ? 5 + 7 * v % 150 : 90;
      views.push_back(random_views(f.size(), 1, size, 100 + static_cast<unsigned>(v))[0]);
    }
    std::vector<CandidateView> cands(views.size());
    for (auto& c : cands) c.travel_time = travel(rng);
    const std::vector<double> gains = information_gains(f, views);
    for (const Rule rule : {Rule::kMaxInformation, Rule::kInformationRate}) {
      const int want = best_view(gains, cands, rule, 0.5);
      const int saved = omp_get_max_threads();
      omp_set_num_threads(1);
      const BoundedChoice one = best_view_bounded(f, views, cands, rule, 0.5);
      omp_set_num_threads(2);
      const BoundedChoice two = best_view_bounded(f, views, cands, rule, 0.5);
      omp_set_num_threads(saved);
      const std::string what = std::string(mixed ? "mixed sizes, " : "one size, ") + to_string(rule);
      EXPECT_EQ(one.view, want) << what;
      EXPECT_NEAR(one.gain, gains[static_cast<size_t>(want)], 1e-10 * gains[static_cast<size_t>(want)]) << what;
      EXPECT_EQ(two.view, one.view) << what;
      EXPECT_EQ(two.gain, one.gain) << what;
      EXPECT_GE(one.scored, one.completed);
      EXPECT_LE(one.scored, static_cast<int>(views.size()));
      if (mixed) {
        EXPECT_LT(one.completed, 10) << what;  // the bound stops the rest
        EXPECT_LT(one.columns, 2000) << what;
      }
    }
  }
  EXPECT_EQ(best_view_bounded(f, {}, {}, Rule::kMaxInformation).view, -1);
  EXPECT_THROW(best_view_bounded(f, random_views(f.size(), 2, 10, 1), std::vector<CandidateView>(1), Rule::kMaxInformation), InputError);
  EXPECT_THROW(best_view_bounded(f, random_views(f.size(), 1, 10, 1), std::vector<CandidateView>(1), Rule::kMaxUncertainty), InputError);
}

// With a relative gap g the choice scores at least 1/(1 + g) of the
// exhaustive best, its gain is that view's exact gain, fewer columns are
// solved as g grows, and the result does not depend on the thread count.
TEST(InformationGain, BoundedChoiceWithinTheRelativeGap) {
  const filter::InformationFilter& f = correlated_belief();
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> travel(0.5, 12.0);
  for (const bool mixed : {true, false}) {
    std::vector<Observation> views;
    for (int v = 0; v < 30; ++v) views.push_back(random_views(f.size(), 1, mixed ? 5 + 7 * v % 150 : 90, 200 + static_cast<unsigned>(v))[0]);
    std::vector<CandidateView> cands(views.size());
    for (auto& c : cands) c.travel_time = travel(rng);
    const std::vector<double> gains = information_gains(f, views);
    for (const Rule rule : {Rule::kMaxInformation, Rule::kInformationRate}) {
      const auto score = [&](int v) { return view_score(gains[static_cast<size_t>(v)], cands[static_cast<size_t>(v)].travel_time + 0.5, rule); };
      const double best = score(best_view(gains, cands, rule, 0.5));
      long columns = best_view_bounded(f, views, cands, rule, 0.5).columns;
      for (const double gap : {0.01, 0.05, 0.2}) {
        const std::string what = std::string(mixed ? "mixed sizes, " : "one size, ") + to_string(rule) + ", gap " + std::to_string(gap);
        const int saved = omp_get_max_threads();
        omp_set_num_threads(1);
        const BoundedChoice one = best_view_bounded(f, views, cands, rule, 0.5, gap);
        omp_set_num_threads(2);
        const BoundedChoice two = best_view_bounded(f, views, cands, rule, 0.5, gap);
        omp_set_num_threads(saved);
        ASSERT_GE(one.view, 0) << what;
        EXPECT_GE(score(one.view) * (1 + gap), best * (1 - 1e-12)) << what;
        EXPECT_NEAR(one.gain, gains[static_cast<size_t>(one.view)], 1e-10 * one.gain) << what;
        EXPECT_LE(one.columns, columns) << what;
        columns = one.columns;
        EXPECT_EQ(two.view, one.view) << what;
        EXPECT_EQ(two.gain, one.gain) << what;
      }
    }
  }
  const std::vector<Observation> v = random_views(f.size(), 2, 10, 1);
  EXPECT_THROW(best_view_bounded(f, v, std::vector<CandidateView>(2), Rule::kMaxInformation, 0.5, -0.01), InputError);
  EXPECT_THROW(best_view_bounded(f, v, std::vector<CandidateView>(2), Rule::kMaxInformation, 0.5, 1.5), InputError);
}

// Where the gap changes the choice: view a's four points are tied
// together (their differences read to 1 K²), so its a-priori bound (from
// the marginal variances) is far above its gain; view b's three
// independent points have bound = gain, between a's gain and bound. Scored
// first, a is the best found; b is scored on only while its bound beats
// that by more than the gap.
TEST(InformationGain, RelativeGapStopsAtAViewWithinIt) {
  filter::DenseKalmanFilter f;
  f.add_variables(Eigen::VectorXd::Constant(7, 1000), Eigen::VectorXd::Constant(7, 100));
  std::vector<Eigen::Triplet<double>> t;
  for (int r = 0; r < 3; ++r) t.emplace_back(r, r, 1.0), t.emplace_back(r, r + 1, -1.0);
  SpMat C(3, 7);
  C.setFromTriplets(t.begin(), t.end());
  f.update(C, Eigen::VectorXd::Constant(3, 1.0), C * f.mean());
  const Observation a{{0, 1, 2, 3}, Eigen::VectorXd::Constant(4, 4.0)}, b{{4, 5, 6}, Eigen::VectorXd::Constant(3, 16.0)};
  const std::vector<double> g = information_gains(f, {a, b});
  const Eigen::VectorXd d = f.marginal_variances();
  double bound_a = 0;
  for (int i = 0; i < 4; ++i) bound_a += 0.5 * std::log1p(d[i] / 4);
  ASSERT_NEAR(g[1], 1.5 * std::log1p(100.0 / 16), 1e-12);  // b's bound is its gain
  ASSERT_GT(bound_a, g[1]);
  ASSERT_LT(g[0] * 1.7, bound_a);
  ASSERT_GT(g[0] * 1.7, g[1]);
  const std::vector<CandidateView> cands(2);
  EXPECT_EQ(best_view_bounded(f, {a, b}, cands, Rule::kMaxInformation).view, 1);
  const double need = g[1] / g[0] - 1;  // the gap beyond which b is not scored
  EXPECT_EQ(best_view_bounded(f, {a, b}, cands, Rule::kMaxInformation, 0.5, need * 0.98).view, 1);
  const BoundedChoice within = best_view_bounded(f, {a, b}, cands, Rule::kMaxInformation, 0.5, std::min(1.0, need * 1.02));
  EXPECT_EQ(within.view, 0);
  EXPECT_EQ(within.scored, 1);
  EXPECT_NEAR(within.gain, g[0], 1e-12 * g[0]);
}

// The gain of a view once another is observed, against the dense
// information form with both views' readings added (the chain rule
// IG(v | g) = IG(g ∪ v) − IG(g)); a view given itself is its second,
// independent reading.
TEST(InformationGain, ConditionalGainsEqualTheDenseTwoViewReference) {
  const filter::InformationFilter& f = correlated_belief();
  const std::vector<Observation> given = random_views(f.size(), 3, 60, 11);
  std::vector<Observation> views = random_views(f.size(), 6, 50, 12);
  views.push_back(given[1]);
  const Eigen::MatrixXd G = conditional_information_gains(f, given, views);
  ASSERT_EQ(G.rows(), 3);
  ASSERT_EQ(G.cols(), 7);
  const Eigen::MatrixXd Y(f.information());
  const auto add = [](Eigen::MatrixXd& A, const Observation& o) {
    for (size_t k = 0; k < o.indices.size(); ++k) A(o.indices[k], o.indices[k]) += 1.0 / o.variance[static_cast<Eigen::Index>(k)];
  };
  for (size_t g = 0; g < given.size(); ++g) {
    Eigen::MatrixXd Yg = Y;
    add(Yg, given[g]);
    const double ldg = dense_log_det(Yg);
    for (size_t v = 0; v < views.size(); ++v) {
      Eigen::MatrixXd Ygv = Yg;
      add(Ygv, views[v]);
      const double ref = 0.5 * (dense_log_det(Ygv) - ldg);
      EXPECT_NEAR(G(static_cast<Eigen::Index>(g), static_cast<Eigen::Index>(v)), ref, 1e-7 * std::abs(ref)) << g << ", " << v;
    }
  }
  // Conditioning only lowers a gain (submodularity), and nothing given: the plain gains.
  const std::vector<double> ig = information_gains(f, views);
  for (Eigen::Index g = 0; g < G.rows(); ++g)
    for (Eigen::Index v = 0; v < G.cols(); ++v) EXPECT_LE(G(g, v), ig[static_cast<size_t>(v)] * (1 + 1e-12));
  EXPECT_EQ(conditional_information_gains(f, {}, views).size(), 0);
}

// A belief given other cameras' readings (what the static cameras add when
// the robot's camera frames): its gains equal the conditional gains of the
// dense two-view route above, and its mean stays.
TEST(InformationGain, GivenReadingsGainsEqualTheConditionalGains) {
  const filter::InformationFilter& f = correlated_belief();
  const std::vector<Observation> given = random_views(f.size(), 1, 70, 21);
  const std::vector<Observation> views = random_views(f.size(), 8, 50, 22);
  const std::unique_ptr<filter::Filter> g = given_readings(f, given[0]);
  const std::vector<double> on_given = information_gains(*g, views);
  const Eigen::MatrixXd G = conditional_information_gains(f, given, views);
  for (size_t v = 0; v < views.size(); ++v)
    EXPECT_NEAR(on_given[v], G(0, static_cast<Eigen::Index>(v)), 1e-7 * G(0, static_cast<Eigen::Index>(v))) << "view " << v;
  EXPECT_LT((g->mean() - f.mean()).cwiseAbs().maxCoeff(), 1e-9);
  Observation outside;
  outside.indices = {f.size()};
  outside.variance = Eigen::VectorXd::Ones(1);
  EXPECT_THROW(given_readings(f, outside), InputError);
}

// A diagonal belief: variances 1, 4, 9, 16 K², means 500, 900, 700, 600 K.
filter::DenseKalmanFilter diagonal_belief() {
  filter::DenseKalmanFilter f;
  f.add_variables(Eigen::Vector4d(500, 900, 700, 600), Eigen::Vector4d(1, 4, 9, 16));
  return f;
}

Observation single(int i, double var) {
  Observation o;
  o.indices = {i};
  o.variance = Eigen::VectorXd::Constant(1, var);
  return o;
}

TEST(Policies, PickTheAnalyticallyExpectedView) {
  const filter::DenseKalmanFilter f = diagonal_belief();
  EXPECT_EQ(paper_target(f, Rule::kMaxValue), 1);
  EXPECT_EQ(paper_target(f, Rule::kMaxUncertainty), 3);
  EXPECT_EQ(paper_target(f, Rule::kMaxUncertainty, {0, 1, 2}), 2);
  const std::vector<Observation> obs = {single(0, 4), single(1, 4), single(2, 4), single(3, 4)};
  const std::vector<double> ig = information_gains(f, obs);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(ig[static_cast<size_t>(i)], 0.5 * std::log(1 + (i + 1.0) * (i + 1.0) / 4), 1e-14);
  std::vector<CandidateView> views(4);
  EXPECT_EQ(best_view(ig, views, Rule::kMaxInformation), 3);
  // Information rate: the most informative view is 20 s away, the next 1 s.
  views[0].travel_time = views[1].travel_time = 10;
  views[3].travel_time = 20;
  views[2].travel_time = 1;
  EXPECT_EQ(best_view(ig, views, Rule::kInformationRate, 0.5), 2);
  EXPECT_THROW(best_view(ig, views, Rule::kMaxValue), InputError);
  EXPECT_THROW(parse_rule("hottest"), InputError);
  EXPECT_EQ(parse_rule("information_rate"), Rule::kInformationRate);
}

// Reference: the dense prediction through the lumped step M_τ = I + (τ/dt)(M − I),
// P' = M_τ⁻¹ (P + (τ/dt) W) M_τ⁻ᵀ, formed with a dense inverse.
TEST(Planning, PredictionToArrivalIsTheLumpedStep) {
  filter::DenseKalmanFilter f;
  const int n = 6;
  f.add_variables(Eigen::VectorXd::LinSpaced(n, 600, 1100), Eigen::VectorXd::LinSpaced(n, 20, 70));
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i) {
    t.emplace_back(i, i, 1.3);
    if (i + 1 < n) t.emplace_back(i, i + 1, -0.15), t.emplace_back(i + 1, i, -0.15);
  }
  SpMat M(n, n);
  M.setFromTriplets(t.begin(), t.end());
  const Eigen::VectorXd W = Eigen::VectorXd::Constant(n, 3.0);
  const double dt = 0.15, tau = 2.4, r = tau / dt;
  const std::unique_ptr<filter::Filter> ahead = predict_to_arrival(f, M, W, dt, tau);
  const Eigen::MatrixXd Mt = Eigen::MatrixXd::Identity(n, n) + r * (Eigen::MatrixXd(M) - Eigen::MatrixXd::Identity(n, n));
  const Eigen::MatrixXd Mi = Mt.inverse();
  const Eigen::MatrixXd P = Mi * (f.covariance() + Eigen::MatrixXd(r * W.asDiagonal())) * Mi.transpose();
  EXPECT_LT((ahead->covariance_block({0, 1, 2, 3, 4, 5}) - P).cwiseAbs().maxCoeff(), 1e-10 * P.diagonal().maxCoeff());
  EXPECT_EQ(ahead->mean(), f.mean());
  EXPECT_EQ(f.marginal_variances(), Eigen::VectorXd::LinSpaced(n, 20, 70));  // the belief itself untouched
  EXPECT_THROW(predict_to_arrival(f, M, Eigen::VectorXd::Constant(n - 1, 3.0), dt, tau), InputError);
}

TEST(Policies, GreedyBatchConditionsOnTheViewsChosen) {
  const filter::DenseKalmanFilter f = diagonal_belief();
  // Views 0 and 1 both see point 3 (σ² = 16); view 2 sees point 2 (σ² = 9).
  const std::vector<Observation> obs = {single(3, 4), single(3, 4), single(2, 4)};
  const BatchSelection b = greedy_batch(f, obs, 2);
  ASSERT_EQ(b.views.size(), 2u);
  EXPECT_EQ(b.views[0], 0);
  EXPECT_NEAR(b.gains[0], 0.5 * std::log(1 + 16.0 / 4), 1e-12);
  // After view 0, point 3 has σ² = 16·4/20 = 3.2: a second look gains ½ log(1.8) < ½ log(3.25).
  EXPECT_EQ(b.views[1], 2);
  EXPECT_NEAR(b.gains[1], 0.5 * std::log(1 + 9.0 / 4), 1e-12);
  const BatchSelection c = greedy_batch(f, obs, 3);
  ASSERT_EQ(c.views.size(), 3u);
  EXPECT_NEAR(c.gains[2], 0.5 * std::log(1 + 3.2 / 4), 1e-12);
}

TEST(CandidateViews, PaperRuleAndSphere) {
  const Eigen::Vector3d c(0, 0, 0), p(0.1, 0, 0);
  const CandidateView v = paper_view(p, c, 0.4);
  EXPECT_LT((v.X_WC.translation() - Eigen::Vector3d(0.5, 0, 0)).norm(), 1e-12);  // stand-off 0.4 m beyond the point
  EXPECT_LT((v.X_WC.linear().col(2) - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-12);  // looking back along −d
  EXPECT_THROW(paper_view(c, c), InputError);
  const std::vector<CandidateView> s = sphere_views(c, 0.5, 100, true);
  ASSERT_EQ(s.size(), 100u);
  for (const auto& w : s) {
    EXPECT_NEAR(w.X_WC.translation().norm(), 0.5, 1e-12);
    EXPECT_GE(w.X_WC.translation().z(), 0);
    EXPECT_LT((w.X_WC.linear().col(2) + w.X_WC.translation().normalized()).norm(), 1e-9);  // looks at the centre
  }
  // Keep-out and reachability.
  const std::vector<CandidateView> kept = filter_views(
      s, [](const Eigen::Isometry3d& X) -> std::optional<double> {
        if (X.translation().x() < 0) return std::nullopt;
        return X.translation().norm();
      },
      {Eigen::AlignedBox3d(Eigen::Vector3d(-1, -1, 0.45), Eigen::Vector3d(1, 1, 1))});
  for (const auto& w : kept) {
    EXPECT_GE(w.X_WC.translation().x(), 0);
    EXPECT_LT(w.X_WC.translation().z(), 0.45);
    EXPECT_NEAR(w.travel_time, 0.5, 1e-12);
  }
  EXPECT_GT(kept.size(), 20u);
  EXPECT_LT(kept.size(), 60u);
}

}  // namespace
}  // namespace fieldsense::planning
