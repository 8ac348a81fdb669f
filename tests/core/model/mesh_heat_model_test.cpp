// The mesh part's heat model against exact balances: the spot's absorbed
// energy on an insulated part, and lumped convective cooling at a small
// Biot number.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "../geometry/test_meshes.h"
#include "fieldsense/error.h"
#include "fieldsense/estimator.h"
#include "fieldsense/filter/filter.h"
#include "fieldsense/geometry/subdivision.h"
#include "fieldsense/model/mesh_heat_model.h"

namespace fieldsense::model {
namespace {

std::shared_ptr<const geometry::MeshPart> cube_part(double spacing = 0.005) {
  const geometry::TriangleMesh m = geometry::subdivide(
      geometry::testing::box_mesh(Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(0.04)), 4,
      geometry::SubdivisionScheme::kMidpoint);
  geometry::MeshPartOptions o;
  o.spacing = spacing;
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

// The active region (MeshHeatModelOptions::active_radius): a 40 mm cube at
// 3 mm, a 200 W spot across its top at 5 mm/s, then 3 s of cooling.
MeshHeatModelOptions region_options() {
  MeshHeatModelOptions o;
  o.absorbed_fraction = 0.8;
  o.spot_radius = 0.003;
  o.active_radius = 0.008;
  o.active_hold = 2;
  o.active_update = 1;
  return o;
}

TEST(MeshHeatModel, RegionHoldsThePointsNearTheSpotsPath) {
  const MeshHeatModelOptions o = region_options();
  const auto part = cube_part(0.003);
  const geometry::ToolPath path = top_path(200, 0.005);
  MeshHeatModel model(part, path, o);
  const int n = part->size();
  Eigen::VectorXd x(0);
  std::vector<int> before;
  int changes = 0, max_state = 0, boundary_cases = 0;
  for (double t = 0; t + o.dt <= path.end_time() + 3 + 1e-9; t += o.dt) {
    const ModelStep s = model.step(t, t + o.dt, x);
    // Brute force: the heated path over the update's window, sampled every
    // 2 ms (10 µm of travel), against every point.
    const double e = std::floor(t / o.active_update + 1e-9);
    const double a = e * o.active_update - o.active_hold, b = (e + 1) * o.active_update + o.dt;
    std::vector<int> expected;
    for (int i = 0; i < n; ++i) {
      double d = INFINITY;
      for (const geometry::PathSegment& seg : path.segments) {
        if (!(seg.power > 0)) continue;
        for (double tau = std::max(a, seg.t_start); tau <= std::min(b, seg.t_end) + 1e-12; tau += 2e-3)
          d = std::min(d, (part->points.p_WP.row(i).transpose() - path.position(tau)).norm());
      }
      if (std::abs(d - o.active_radius) < 1e-5) ++boundary_cases;
      if (d <= o.active_radius) expected.push_back(i);
    }
    std::vector<int> state = model.active();
    std::sort(state.begin(), state.end());
    EXPECT_EQ(state, expected) << "t = " << t;
    // Every point the spot heats in this step is in the state.
    const ThermalNetwork full = model.network(t, t + o.dt);
    for (int i = 0; i < n; ++i)
      if (full.source[i] > 0) {
        EXPECT_TRUE(std::binary_search(state.begin(), state.end(), i)) << i << " at t = " << t;
      }
    // Leaving names points of the state before, entering new ones.
    std::vector<int> kept;
    for (size_t k = 0, l = 0; k < before.size(); ++k) {
      if (l < s.leaving.size() && s.leaving[l] == static_cast<int>(k)) ++l;
      else kept.push_back(before[k]);
    }
    kept.insert(kept.end(), s.entering.begin(), s.entering.end());
    EXPECT_EQ(kept, model.active()) << "t = " << t;
    ASSERT_EQ(s.mean.size(), static_cast<Eigen::Index>(model.active().size()));
    ASSERT_EQ(s.M.rows(), s.mean.size());
    changes += !s.leaving.empty() || !s.entering.empty();
    max_state = std::max(max_state, static_cast<int>(state.size()));
    before = model.active();
    x = s.mean;
  }
  EXPECT_EQ(boundary_cases, 0);  // no point within 10 µm of the radius: the sets compare exactly
  EXPECT_GE(changes, 8);         // it follows the spot, once per second
  EXPECT_LT(max_state, n / 3);
  EXPECT_TRUE(model.active().empty());  // 3 s after the spot went off, with a 2 s hold
}

TEST(MeshHeatModel, RegionApproximatesTheWholePartsMean) {
  // Open loop, each model on its own mean: the region's mean on its points
  // against the whole part's at the same points, over the spot's 6 s. A
  // point that leaves keeps its last estimate, and a point outside stays at
  // its own: its neighbours in the state couple to that, so heat spreading
  // past the radius is held back. CVODE tight, so that the difference is the
  // region's (at the default reltol 1e-4 the two integrations alone differ
  // by up to 15 K at the spot: CVODE's error norm averages over the part's
  // cold points).
  MeshHeatModelOptions o = region_options();
  o.cvode.relative_tolerance = 1e-6;
  o.cvode.absolute_tolerance = 1e-6;
  const auto part = cube_part(0.003);
  const geometry::ToolPath path = top_path(200, 0.005);
  std::vector<Eigen::VectorXd> whole_means;
  {
    MeshHeatModelOptions w = o;
    w.active_radius = 0;
    MeshHeatModel whole(part, path, w);
    Eigen::VectorXd x(0);
    for (double t = 0; t + o.dt <= path.end_time() + 1e-9; t += o.dt) whole_means.push_back(x = whole.step(t, t + o.dt, x).mean);
  }
  const auto worst_for = [&](double radius) {
    MeshHeatModelOptions w = o;
    w.active_radius = radius;
    MeshHeatModel region(part, path, w);
    Eigen::VectorXd x(0);
    double worst = 0, t = 0;
    for (const Eigen::VectorXd& xw : whole_means) {
      x = region.step(t, t + o.dt, x).mean;
      t += o.dt;
      const std::vector<int>& ids = region.active();
      for (size_t k = 0; k < ids.size(); ++k) worst = std::max(worst, std::abs(x[static_cast<Eigen::Index>(k)] - xw[ids[k]]));
    }
    return worst;
  };
  double rise = 0;
  for (const Eigen::VectorXd& xw : whole_means) rise = std::max(rise, xw.maxCoeff() - o.initial_temperature);
  const double w8 = worst_for(0.008), w12 = worst_for(0.012), w16 = worst_for(0.016);
  std::printf("region vs whole part, worst on the region's points: %.2f / %.2f / %.2f K at R = 8 / 12 / 16 mm; peak rise %.1f K\n",
              w8, w12, w16, rise);
  EXPECT_GT(rise, 200);
  EXPECT_LT(w12, 0.02 * rise);  // measured 6.6 K of 545 K
  EXPECT_LT(w16, 0.25 * w8);    // and it goes away as the region grows (2.1 against 16.4 K)
}

TEST(MeshHeatModel, RegionCoveringThePartEqualsEveryPoint) {
  MeshHeatModelOptions o = region_options();
  o.active_radius = 1.0;  // m: every point, through the region's code
  const auto part = cube_part(0.003);
  const geometry::ToolPath path = top_path(200, 0.005);
  MeshHeatModel region(part, path, o);
  o.active_radius = 0;
  MeshHeatModel whole(part, path, o);
  Eigen::VectorXd xr(0), xw(0);
  for (double t = 0; t + o.dt <= 4 + 1e-9; t += o.dt) {
    const ModelStep r = region.step(t, t + o.dt, xr), w = whole.step(t, t + o.dt, xw);
    ASSERT_EQ(r.mean.size(), w.mean.size());
    EXPECT_EQ(r.entering, w.entering);
    EXPECT_EQ(r.mean, w.mean) << "t = " << t;
    EXPECT_EQ(r.W, w.W);
    ASSERT_EQ(r.M.nonZeros(), w.M.nonZeros());
    EXPECT_EQ(Eigen::SparseMatrix<double>(r.M - w.M).norm(), 0.0);
    xr = r.mean, xw = w.mean;
  }
}

TEST(MeshHeatModel, RegionCheckpointRestoresTheSameSteps) {
  const MeshHeatModelOptions o = region_options();
  const auto part = cube_part(0.003);
  const geometry::ToolPath path = top_path(200, 0.005);
  MeshHeatModel a(part, path, o), b(part, path, o);
  Eigen::VectorXd x(0);
  double t = 0;
  for (; t < 2.0; t += o.dt) x = a.step(t, t + o.dt, x).mean;
  // The next step starts the update at 2 s: a's CVODE restarts there too.
  b.restore(a.checkpoint());
  EXPECT_EQ(b.active(), a.active());
  Eigen::VectorXd y = x;
  for (int k = 0; k < 10; ++k, t += o.dt) {
    const ModelStep sa = a.step(t, t + o.dt, x), sb = b.step(t, t + o.dt, y);
    if (k == 0) {
      EXPECT_FALSE(sa.entering.empty() && sa.leaving.empty());
    }
    EXPECT_EQ(sa.leaving, sb.leaving);
    EXPECT_EQ(sa.entering, sb.entering);
    EXPECT_EQ(sa.mean, sb.mean) << "t = " << t;
    x = sa.mean, y = sb.mean;
  }
  // A checkpoint that does not fit is refused.
  ModelCheckpoint bad = a.checkpoint();
  bad.values["boundary_T"].resize(3);
  try {
    b.restore(bad);
    ADD_FAILURE() << "accepted a boundary of 3 temperatures";
  } catch (const fieldsense::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'boundary_T' has 3 entries"), std::string::npos) << e.what();
  }
  bad = a.checkpoint();
  bad.values.erase("epoch");
  EXPECT_THROW(b.restore(bad), fieldsense::InputError);
  // A radius below the heated points' reach is refused naming the key.
  MeshHeatModelOptions small = o;
  small.active_radius = 0.005;
  try {
    MeshHeatModel m(part, path, small);
    ADD_FAILURE() << "accepted active_radius 0.005";
  } catch (const fieldsense::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("model.active_radius"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace fieldsense::model
