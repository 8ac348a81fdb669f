// References: a plate of known temperature (analytic ground truth), an
// occluder of another known temperature, and the configured noise.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "../../core/geometry/test_meshes.h"
#include "fieldsense/error.h"
#include "fieldsense/runner/camera/thermal_camera.h"
#include "two_level_truth.h"

namespace fieldsense::runner::camera {
namespace {


struct Rig {
  geometry::TriangleMesh plate = geometry::testing::box_mesh({-0.3, -0.3, -0.01}, {0.3, 0.3, 0.0});
  geometry::TriangleMesh torch = geometry::testing::box_mesh({-0.02, -0.02, 0.15}, {0.02, 0.02, 0.2});
  Eigen::Isometry3d X_WC = sensing::look_at({0, 0, 0.5}, {0, 0, 0}, {0, 1, 0});
  std::shared_ptr<const sensing::RaycastScene> scene;
  Rig(bool with_torch) {
    scene = std::make_shared<const sensing::RaycastScene>(plate, with_torch ? std::vector<geometry::TriangleMesh>{torch}
                                                                            : std::vector<geometry::TriangleMesh>{});
  }
  /// A frame at t = 0 of the plate at 1000 K and the torch at 500 K.
  ThermalFrame capture(const IrCameraOptions& o) const {
    EmulatedIrCamera cam(o, std::make_shared<testing::TwoLevelTruth>(1000.0, 500.0), [this](double) { return scene; },
                         [this] { return X_WC; });
    return cam.capture(0.0);
  }
};

// The camera without noise or offset.
IrCameraOptions noiseless() {
  IrCameraOptions o;
  o.netd = 0;
  o.offset_band = 0;
  return o;
}

TEST(EmulatedIrCamera, FlatPlateRendersItsTemperatureWithTheConfiguredNoise) {
  Rig rig(false);
  IrCameraOptions o;
  o.offset_band = 0;
  EmulatedIrCamera cam(o, std::make_shared<testing::TwoLevelTruth>(1000.0, 500.0), [&](double) { return rig.scene; }, [&] { return rig.X_WC; });
  const ThermalFrame f = cam.capture(1.0);
  ASSERT_EQ(f.width, 382);
  ASSERT_EQ(f.height, 288);
  double sum = 0, sum2 = 0;
  long n = 0;
  for (float v : f.kelvin) {
    ASSERT_TRUE(std::isfinite(v));  // the plate fills the view
    sum += v - 1000.0, sum2 += (v - 1000.0) * (v - 1000.0), ++n;
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  std::cout << "plate: mean error " << mean << " K, NETD measured " << sd << " K over " << n << " pixels\n";
  EXPECT_LT(std::abs(mean), 0.01);
  EXPECT_NEAR(sd, 0.08, 0.008);
  // The per-frame offset stays in its band and shifts the whole frame.
  IrCameraOptions b;
  b.netd = 0;
  EmulatedIrCamera off(b, std::make_shared<testing::TwoLevelTruth>(1000.0, 500.0), [&](double) { return rig.scene; }, [&] { return rig.X_WC; });
  const ThermalFrame g = off.capture(1.0);
  EXPECT_LE(std::abs(g.offset), 2.0);
  EXPECT_NEAR(g.at(10, 10), 1000.0 + g.offset, 1e-3);
}

TEST(EmulatedIrCamera, OccluderHidesThePlateAndMeasurementsReadThePlate) {
  Rig rig(true);
  const IrCameraOptions o = noiseless();
  const ThermalFrame f = rig.capture(o);
  EXPECT_NEAR(f.at(191, 144), 500.0, 1e-3);  // the centre pixel sees the torch
  EXPECT_NEAR(f.at(5, 5), 1000.0, 1e-3);     // a corner sees the plate
  // Measurement assembly: a point under the torch is not visible; a point
  // beside it is measured from its pixel.
  geometry::Vertices P(2, 3), N(2, 3);
  P << 0, 0, 0, 0.1, 0.05, 0;
  N << 0, 0, 1, 0, 0, 1;
  sensing::RaycastOptions ro;
  const sensing::Observation obs = sensing::raycast_visibility(*rig.scene, P, N, rig.X_WC, o.intrinsics, ro);
  ASSERT_EQ(obs.indices, std::vector<int>{1});
  const Measurement m = assemble_measurement(f, o.intrinsics, P, obs, o);
  ASSERT_EQ(m.indices, std::vector<int>{1});
  EXPECT_NEAR(m.z[0], 1000.0, 1e-3);
  EXPECT_GT(m.variance[0], 0);
  EXPECT_EQ(m.saturated, 0);
  // A camera whose range ends below the plate's 1000 K saturates there: the
  // reading is a bound, not a measurement, and is dropped.
  IrCameraOptions low = o;
  low.range_max = 900;
  const ThermalFrame fl = rig.capture(low);
  EXPECT_FLOAT_EQ(fl.at(5, 5), 900.0f);  // clamped in the frame
  const Measurement ml = assemble_measurement(fl, low.intrinsics, P, obs, low);
  EXPECT_TRUE(ml.indices.empty());
  EXPECT_EQ(ml.saturated, 1);
}

// A point on the plate just beside the torch's silhouette: its 4 × 4
// interpolation stencil holds pixels that see the torch (500 K, 0.3 m from
// the camera where the point is 0.5 m away). Without the scene they are
// interpolated over; with it they are not read, and the point reads the
// plate's 1000 K. A point whose nearest pixel sees the torch is not read.
TEST(AssembleMeasurement, PixelsThatSeeAnotherSurfaceAreNotRead) {
  Rig rig(true);
  const IrCameraOptions o = noiseless();
  const ThermalFrame f = rig.capture(o);
  const Eigen::Isometry3d X_CW = f.X_WC.inverse();
  // Along +x on the plate: the first point whose nearest pixel sees the
  // plate, a tenth of a pixel on: its neighbour towards the torch weighs
  // about half in the interpolation.
  const auto nearest_sees_plate = [&](double x) {
    const auto px = o.intrinsics.project(X_CW * Eigen::Vector3d(x, 0, 0));
    return std::abs(f.at(static_cast<int>(px->x()), static_cast<int>(px->y())) - 1000.0f) < 1e-3f;
  };
  double x = 0;
  while (!nearest_sees_plate(x)) x += 1e-5;
  const double pixel = 0.5 / o.intrinsics.fx;  // m per pixel on the plate
  geometry::Vertices P(2, 3), N(2, 3);
  P << x + 0.1 * pixel, 0, 0, x - 1.5 * pixel, 0, 0;
  N << 0, 0, 1, 0, 0, 1;
  sensing::Observation obs;
  obs.indices = {0, 1};
  obs.variance = Eigen::VectorXd::Zero(2);
  const Measurement mixed = assemble_measurement(f, o.intrinsics, P, obs, o);
  ASSERT_EQ(mixed.indices, (std::vector<int>{0, 1}));
  EXPECT_GT(std::abs(mixed.z[0] - 1000.0), 10.0);  // the torch's pixels mixed in
  const Measurement m = assemble_measurement(f, o.intrinsics, P, obs, o, 0, rig.scene.get());
  ASSERT_EQ(m.indices, std::vector<int>{0});  // point 1's nearest pixel sees the torch
  EXPECT_NEAR(m.z[0], 1000.0, 1e-3);
  // Off (pixel_match_depth 0): as without the scene.
  IrCameraOptions off = o;
  off.pixel_match_depth = 0;
  const Measurement n = assemble_measurement(f, o.intrinsics, P, obs, off, 0, rig.scene.get());
  ASSERT_EQ(n.indices.size(), 2u);
  EXPECT_DOUBLE_EQ(n.z[0], mixed.z[0]);
}

// A point 1 mm under the plate's top, seen from 0.5 m above: its reading's
// variance adds (factor × |∇T̂| × 1 mm)²; a point on the surface adds
// nothing, and without the scene or the gradient neither does.
TEST(AssembleMeasurement, APointUnderTheSurfaceAddsTheGradientOverItsDepth) {
  Rig rig(false);
  IrCameraOptions o = noiseless();
  o.depth_gradient_factor = 0.25;
  const ThermalFrame f = rig.capture(o);
  geometry::Vertices P(2, 3);
  P << 0.05, 0.02, -0.001, -0.04, 0.03, 0.0;
  sensing::Observation obs;
  obs.indices = {0, 1};
  obs.variance = Eigen::VectorXd::Constant(2, 4.0);
  const Eigen::VectorXd gradient = Eigen::VectorXd::Constant(2, 20000.0);  // K/m
  const Measurement plain = assemble_measurement(f, o.intrinsics, P, obs, o, 0, rig.scene.get());
  const Measurement deep = assemble_measurement(f, o.intrinsics, P, obs, o, 0, rig.scene.get(), &gradient);
  ASSERT_EQ(plain.indices, (std::vector<int>{0, 1}));
  ASSERT_EQ(deep.indices, plain.indices);
  // The line of sight meets the plate 1 mm / cos(angle to the vertical) before the point.
  const Eigen::Vector3d eye = rig.X_WC.translation(), p0 = P.row(0).transpose();
  const double depth = 0.001 * (p0 - eye).norm() / (eye.z() - p0.z());
  EXPECT_NEAR(deep.variance[0] - plain.variance[0], std::pow(0.25 * 20000.0 * depth, 2), 0.01);
  EXPECT_NEAR(deep.depth_variance[0], deep.variance[0] - plain.variance[0], 1e-9);  // kept apart for the noise learning
  EXPECT_EQ(plain.depth_variance, Eigen::VectorXd::Zero(2));
  EXPECT_NEAR(deep.variance[1], plain.variance[1], 1e-3);
  EXPECT_DOUBLE_EQ(deep.z[0], plain.z[0]);
  const Measurement no_scene = assemble_measurement(f, o.intrinsics, P, obs, o, 0, nullptr, &gradient);
  EXPECT_DOUBLE_EQ(no_scene.variance[0], assemble_measurement(f, o.intrinsics, P, obs, o).variance[0]);
  o.depth_gradient_factor = 0;
  EXPECT_DOUBLE_EQ(assemble_measurement(f, o.intrinsics, P, obs, o, 0, rig.scene.get(), &gradient).variance[0], plain.variance[0]);
  const Eigen::VectorXd short_gradient = Eigen::VectorXd::Zero(1);
  EXPECT_THROW(assemble_measurement(f, o.intrinsics, P, obs, o, 0, rig.scene.get(), &short_gradient), InputError);
}

// The reading at a point's projection: a frame holding a quadratic field
// of the pixel centres is read exactly by the 4 × 4 Catmull–Rom, a linear
// one next to a NaN pixel by the 2 × 2 bilinear, and next to a NaN on the
// 2 × 2 too the nearest pixel is taken; a saturated pixel is never
// interpolated over. The noise term is NETD² Σ w² (analytic weights).
TEST(AssembleMeasurement, InterpolatesTheFrameAtTheProjection) {
  IrCameraOptions o;
  o.netd = 0.5;
  o.offset_band = 0;
  const sensing::PinholeCamera cam = o.intrinsics;
  ThermalFrame f;
  f.width = cam.width, f.height = cam.height;
  f.kelvin.resize(static_cast<size_t>(f.width * f.height));
  const auto quadratic = [](double x, double y) { return 900 + 0.8 * x - 0.5 * y + 0.004 * x * x - 0.003 * x * y + 0.002 * y * y; };
  const auto fill = [&](const auto& field) {
    for (int v = 0; v < f.height; ++v)
      for (int u = 0; u < f.width; ++u) f.kelvin[static_cast<size_t>(v * f.width + u)] = static_cast<float>(field(u + 0.5, v + 0.5));
  };
  // Points at chosen pixel positions, 0.5 m in front of the camera (C = W).
  const std::vector<Eigen::Vector2d> at = {{100.3, 80.7}, {200.85, 150.1}, {52.25, 41.25}};
  geometry::Vertices P(static_cast<Eigen::Index>(at.size()), 3);
  for (size_t k = 0; k < at.size(); ++k)
    P.row(static_cast<Eigen::Index>(k)) << (at[k].x() - cam.cx) / cam.fx * 0.5, (at[k].y() - cam.cy) / cam.fy * 0.5, 0.5;
  sensing::Observation obs;
  obs.indices = {0, 1, 2};
  obs.variance = Eigen::VectorXd::Zero(3);
  fill(quadratic);
  Measurement m = assemble_measurement(f, cam, P, obs, o);
  ASSERT_EQ(m.indices.size(), 3u);
  for (size_t k = 0; k < at.size(); ++k) {
    // float storage: ≈ 1e-4 K at 900 K
    EXPECT_NEAR(m.z[static_cast<Eigen::Index>(k)], quadratic(at[k].x(), at[k].y()), 2e-3) << k;
  }
  // Σ w² of the Catmull–Rom weights per axis (t = 0.5: 164/256).
  const auto w2 = [](double x) {
    const double x2 = x * x, x3 = x2 * x;
    const double w[4] = {0.5 * (-x + 2 * x2 - x3), 0.5 * (2 - 5 * x2 + 3 * x3), 0.5 * (x + 4 * x2 - 3 * x3), 0.5 * (x3 - x2)};
    return w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + w[3] * w[3];
  };
  EXPECT_NEAR(w2(0.5), 164.0 / 256, 1e-15);
  EXPECT_NEAR(m.variance[0], 0.25 * w2(0.8) * w2(0.2), 1e-9);
  EXPECT_NEAR(m.variance[2], 0.25 * w2(0.75) * w2(0.75), 1e-9);
  // A linear field with a NaN two pixels off: bilinear, still exact.
  const auto linear = [](double x, double y) { return 700 + 2 * x + 1.5 * y; };
  fill(linear);
  f.kelvin[static_cast<size_t>(82 * f.width + 101)] = std::numeric_limits<float>::quiet_NaN();  // in the 4 × 4 of point 0
  m = assemble_measurement(f, cam, P, obs, o);
  EXPECT_NEAR(m.z[0], linear(100.3, 80.7), 2e-3);
  const double wx = 100.3 - 0.5 - 99, wy = 80.7 - 0.5 - 80;
  EXPECT_NEAR(m.variance[0], 0.25 * ((1 - wx) * (1 - wx) + wx * wx) * ((1 - wy) * (1 - wy) + wy * wy), 1e-9);
  // A NaN in its 2 × 2 as well: the nearest pixel (100, 80), NETD².
  f.kelvin[static_cast<size_t>(81 * f.width + 100)] = std::numeric_limits<float>::quiet_NaN();
  m = assemble_measurement(f, cam, P, obs, o);
  EXPECT_NEAR(m.z[0], linear(100.5, 80.5), 2e-3);
  EXPECT_NEAR(m.variance[0], 0.25, 1e-12);
  // A saturated neighbour of point 1: not read through (the nearest pixel).
  fill(linear);
  f.kelvin[static_cast<size_t>(150 * f.width + 201)] = static_cast<float>(o.range_max);
  m = assemble_measurement(f, cam, P, obs, o);
  EXPECT_NEAR(m.z[1], linear(200.5, 150.5), 2e-3);
}

}  // namespace
}  // namespace fieldsense::runner::camera
