// References: a plate of known temperature (analytic ground truth), an
// occluder of another known temperature, and the configured noise.
#include <gtest/gtest.h>

#include <cmath>

#include "../../core/geometry/test_meshes.h"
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
};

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

TEST(EmulatedIrCamera, OccluderHidesThePlateAndMeasurementsUseTheNearestPixel) {
  Rig rig(true);
  IrCameraOptions o;
  o.netd = 0;
  o.offset_band = 0;
  EmulatedIrCamera cam(o, std::make_shared<testing::TwoLevelTruth>(1000.0, 500.0), [&](double) { return rig.scene; }, [&] { return rig.X_WC; });
  const ThermalFrame f = cam.capture(0.0);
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
  EmulatedIrCamera cam_low(low, std::make_shared<testing::TwoLevelTruth>(1000.0, 500.0), [&](double) { return rig.scene; }, [&] { return rig.X_WC; });
  const ThermalFrame fl = cam_low.capture(0.0);
  EXPECT_FLOAT_EQ(fl.at(5, 5), 900.0f);  // clamped in the frame
  const Measurement ml = assemble_measurement(fl, low.intrinsics, P, obs, low);
  EXPECT_TRUE(ml.indices.empty());
  EXPECT_EQ(ml.saturated, 1);
}

}  // namespace
}  // namespace fieldsense::runner::camera
