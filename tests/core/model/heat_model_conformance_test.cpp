// What every model::HeatModel must do, whatever part it follows: one typed
// suite run on each model (a new model joins the list of types).
// References: the bookkeeping of the state (sizes, indices), the sign
// structure of an implicit conduction step (M = I + dt·C⁻¹J with J the
// Jacobian of the heat losses: a positive diagonal ≥ 1, non-positive
// couplings, row sums ≥ 1), and the model's own run continued without a
// checkpoint.
#include <gtest/gtest.h>

#include <memory>

#include "../geometry/test_meshes.h"
#include "fieldsense/error.h"
#include "fieldsense/geometry/am_part.h"
#include "fieldsense/geometry/mesh_part.h"
#include "fieldsense/geometry/subdivision.h"
#include "fieldsense/model/heat_model.h"
#include "fieldsense/model/mesh_heat_model.h"

namespace fieldsense::model {
namespace {

// The AM part of two layers, deposited bead by bead.
struct Deposition {
  static std::unique_ptr<HeatModel> make() {
    geometry::AmPartOptions o;
    o.layers = 2;
    static const auto part = std::make_shared<const geometry::AmPart>(geometry::make_am_part(o));
    return std::make_unique<DepositionHeatModel>(part, HeatModelOptions{});
  }
};
// A 40 mm cube heated by a spot moving over its top.
struct MeshSpot {
  static std::unique_ptr<HeatModel> make() {
    static const auto part = [] {
      const geometry::TriangleMesh m = geometry::subdivide(
          geometry::testing::box_mesh(Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(0.04)), 3, geometry::SubdivisionScheme::kMidpoint);
      geometry::MeshPartOptions o;
      o.spacing = 0.008;
      return std::make_shared<const geometry::MeshPart>(geometry::make_mesh_part(m, o));
    }();
    const std::vector<geometry::ScanRow> rows = {
        {1, {0.005, 0.02, 0.04}, 0.0, 0.0}, {0, {0.035, 0.02, 0.04}, 150.0, 0.01}, {1, {0.035, 0.02, 0.04}, 0.0, 1.0}};
    return std::make_unique<MeshHeatModel>(part, geometry::tool_path_from_rows(rows), MeshHeatModelOptions{});
  }
};

template <typename Kind>
class HeatModelConformance : public ::testing::Test {};
using Kinds = ::testing::Types<Deposition, MeshSpot>;
TYPED_TEST_SUITE(HeatModelConformance, Kinds);

constexpr double kDt = 0.15;

// The state kept beside the model as a runner keeps it: entering points
// appended at their prior mean, leaving ones dropped, then the step's mean.
Eigen::VectorXd next_state(const ModelStep& s) { return s.mean; }

TYPED_TEST(HeatModelConformance, StepsKeepTheStateAndTheImplicitStepsShape) {
  const std::unique_ptr<HeatModel> model = TypeParam::make();
  Eigen::VectorXd x(0);
  int entered = 0, with_state = 0;
  for (int k = 0; k < 40; ++k) {
    const int n_before = static_cast<int>(model->active().size());
    ASSERT_EQ(x.size(), n_before);
    const ModelStep s = model->step(k * kDt, (k + 1) * kDt, x);
    const int n = static_cast<int>(model->active().size());
    EXPECT_EQ(n, n_before - static_cast<int>(s.leaving.size()) + static_cast<int>(s.entering.size())) << k;
    for (size_t a = 0; a < s.leaving.size(); ++a) {
      EXPECT_LT(s.leaving[a], n_before);
      if (a) {
        EXPECT_LT(s.leaving[a - 1], s.leaving[a]);
      }
    }
    for (int g : s.entering) {
      EXPECT_GE(g, 0);
      EXPECT_LT(g, model->num_points());
    }
    for (int r : s.reset) EXPECT_LT(r, n);
    EXPECT_EQ(s.entering_mean.size(), static_cast<Eigen::Index>(s.entering.size()));
    EXPECT_EQ(s.entering_var.size(), static_cast<Eigen::Index>(s.entering.size()));
    EXPECT_TRUE((s.entering_var.array() > 0).all());
    ASSERT_EQ(s.M.rows(), n);
    ASSERT_EQ(s.M.cols(), n);
    ASSERT_EQ(s.W.size(), n);
    ASSERT_EQ(s.mean.size(), n);
    EXPECT_TRUE(s.mean.allFinite());
    EXPECT_TRUE((s.W.array() >= 0).all());
    ASSERT_EQ(s.W_components.rows(), n);
    EXPECT_LT((s.W_components.rowwise().sum() - s.W).cwiseAbs().maxCoeff(), 1e-12 * (1 + s.W.cwiseAbs().maxCoeff()));
    const Eigen::VectorXd row_sums = s.M * Eigen::VectorXd::Ones(n);
    for (int i = 0; i < s.M.outerSize(); ++i)
      for (Eigen::SparseMatrix<double>::InnerIterator it(s.M, i); it; ++it) {
        if (it.row() == it.col()) EXPECT_GE(it.value(), 1.0);
        else EXPECT_LE(it.value(), 0.0);
      }
    if (n) {
      EXPECT_GE(row_sums.minCoeff(), 1.0 - 1e-12);
    }
    EXPECT_GE(s.cvode.steps, 0);
    entered += static_cast<int>(s.entering.size());
    with_state += n > 0;
    x = next_state(s);
  }
  EXPECT_GT(entered, 0);
  EXPECT_GT(with_state, 10);
}

// A model restored from checkpoint() computes what the original does from
// there, bit for bit: both restart their integrator on a mean that is not
// the one they returned (as the runner's mean is after a capture).
TYPED_TEST(HeatModelConformance, RestoredCheckpointContinuesBitForBit) {
  const std::unique_ptr<HeatModel> a = TypeParam::make();
  Eigen::VectorXd x(0);
  int k = 0;
  for (; k < 25; ++k) x = next_state(a->step(k * kDt, (k + 1) * kDt, x));
  const ModelCheckpoint c = a->checkpoint();
  const std::unique_ptr<HeatModel> b = TypeParam::make();
  b->restore(c);
  EXPECT_EQ(b->active(), a->active());
  Eigen::VectorXd xa = x.array() + 0.5, xb = xa;  // an update moved the mean
  for (int j = 0; j < 10; ++j, ++k) {
    const ModelStep sa = a->step(k * kDt, (k + 1) * kDt, xa), sb = b->step(k * kDt, (k + 1) * kDt, xb);
    ASSERT_EQ(sb.mean, sa.mean) << j;
    EXPECT_EQ(Eigen::MatrixXd(sb.M), Eigen::MatrixXd(sa.M)) << j;
    EXPECT_EQ(sb.W, sa.W) << j;
    EXPECT_EQ(sb.entering, sa.entering) << j;
    xa = sa.mean, xb = sb.mean;
  }
}

TYPED_TEST(HeatModelConformance, BadStepsAreRefusedNamingWhat) {
  const std::unique_ptr<HeatModel> model = TypeParam::make();
  Eigen::VectorXd x(0);
  for (int k = 0; k < 10; ++k) x = next_state(model->step(k * kDt, (k + 1) * kDt, x));
  ASSERT_GT(x.size(), 0);
  EXPECT_THROW(model->step(10 * kDt, 11 * kDt, Eigen::VectorXd::Constant(x.size() + 1, 300.0)), InputError);
  EXPECT_THROW(model->step(10 * kDt, 10 * kDt, x), InputError);
}

}  // namespace
}  // namespace fieldsense::model
