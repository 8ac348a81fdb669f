// The mesh part's heat model against exact balances: the spot's absorbed
// energy on an insulated part, and lumped convective cooling at a small
// Biot number.
#include <gtest/gtest.h>

#include <cmath>

#include "../geometry/test_meshes.h"
#include "fieldsense/estimator.h"
#include "fieldsense/filter/filter.h"
#include "fieldsense/geometry/subdivision.h"
#include "fieldsense/model/mesh_heat_model.h"

namespace fieldsense::model {
namespace {

std::shared_ptr<const geometry::MeshPart> cube_part() {
  const geometry::TriangleMesh m = geometry::subdivide(
      geometry::testing::box_mesh(Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(0.04)), 4,
      geometry::SubdivisionScheme::kMidpoint);
  geometry::MeshPartOptions o;
  o.spacing = 0.005;
  return std::make_shared<const geometry::MeshPart>(geometry::make_mesh_part(m, o));
}

// A spot across the top face: travel to the start, heat at `power` along x.
geometry::ToolPath top_path(double power, double speed) {
  std::vector<geometry::ScanRow> rows = {{1, {0.005, 0.02, 0.04}, 0.0, 0.0},
                                         {0, {0.035, 0.02, 0.04}, power, speed},
                                         {1, {0.035, 0.02, 0.04}, 0.0, 1.0}};
  return geometry::tool_path_from_rows(rows);
}

double energy(const MeshHeatModel& m, const Eigen::VectorXd& T) {
  double e = 0;
  for (int i = 0; i < m.num_points(); ++i)
    e += m.options().material.density * m.options().material.specific_heat * m.part().volume[i] * T[i];
  return e;
}

TEST(MeshHeatModel, InsulatedPartStoresTheAbsorbedSpotEnergy) {
  MeshHeatModelOptions o;
  o.material.convection = 0;
  o.radiation = false;
  o.absorbed_fraction = 0.6;
  o.cvode.relative_tolerance = 1e-8;
  o.cvode.absolute_tolerance = 1e-8;
  const double power = 200, speed = 0.005;
  const geometry::ToolPath path = top_path(power, speed);
  MeshHeatModel model(cube_part(), path, o);
  Eigen::VectorXd x(0);
  double t = 0;
  ModelStep s = model.step(t, t + o.dt, x);
  ASSERT_EQ(static_cast<int>(s.entering.size()), model.num_points());
  ASSERT_EQ(s.M.rows(), model.num_points());
  EXPECT_TRUE((s.W.array() > 0).all());
  const double e0 = energy(model, s.entering_mean);
  x = s.mean, t += o.dt;
  while (t + o.dt <= path.end_time() + 1e-9) {
    s = model.step(t, t + o.dt, x);
    EXPECT_TRUE(s.entering.empty() && s.leaving.empty());
    x = s.mean, t += o.dt;
  }
  // Heating time: the segment of 30 mm at 5 mm/s, sampled at step midpoints.
  double heated = 0;
  for (double a = 0; a + o.dt <= t + 1e-9; a += o.dt) {
    const int seg = path.segment_at(a + 0.5 * o.dt);
    if (seg >= 0 && path.segments[static_cast<size_t>(seg)].power > 0) heated += o.dt;
  }
  EXPECT_NEAR(heated, 0.03 / speed, o.dt + 1e-9);
  EXPECT_NEAR((energy(model, x) - e0) / (o.absorbed_fraction * power * heated), 1.0, 1e-4);
  EXPECT_GT(x.maxCoeff(), 350);  // the spot heats its track
}

TEST(MeshHeatModel, ConvectiveCoolingMatchesTheLumpedSolution) {
  // Bi = h L / k ≈ 0.002: the part cools as one lump, mean excess
  // temperature ∝ exp(−h A t / (ρ c V)) with the part's own A and V.
  MeshHeatModelOptions o;
  o.material.convection = 15;
  o.material.conductivity = 300;
  o.radiation = false;
  o.absorbed_fraction = 0;
  o.initial_temperature = 600;
  MeshHeatModel model(cube_part(), top_path(0, 0.005), o);
  Eigen::VectorXd x(0);
  double t = 0;
  for (; t + o.dt <= 120 + 1e-9; t += o.dt) x = model.step(t, t + o.dt, x).mean;
  const auto& p = model.part();
  const double rc = o.material.density * o.material.specific_heat;
  const double lumped =
      300 + 300 * std::exp(-o.material.convection * p.area.sum() * t / (rc * p.volume.sum()));
  EXPECT_NEAR((energy(model, x) / (rc * p.volume.sum()) - 300) / (lumped - 300), 1.0, 0.01);
}

TEST(MeshHeatModel, RunsTheFilterPipeline) {
  // The model's steps through apply_step into both filters: the same mean.
  MeshHeatModelOptions o;
  MeshHeatModel model(cube_part(), top_path(100, 0.01), o);
  filter::InformationFilter sparse;
  filter::DenseKalmanFilter dense;
  double t = 0;
  for (int k = 0; k < 5; ++k, t += o.dt) {
    const ModelStep s = model.step(t, t + o.dt, sparse.mean());
    apply_step(sparse, s);
    apply_step(dense, s);
  }
  ASSERT_EQ(sparse.size(), model.num_points());
  EXPECT_LT((sparse.mean() - dense.mean()).norm(), 1e-9 * dense.mean().norm());
  EXPECT_NEAR((sparse.marginal_variances().array() / dense.marginal_variances().array()).mean(), 1.0, 0.01);
}

}  // namespace
}  // namespace fieldsense::model
