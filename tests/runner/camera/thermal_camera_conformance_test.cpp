// What every camera::ThermalCamera must do (a real camera behind its SDK as
// much as the emulated one): one typed suite run on each camera (a new
// camera joins the list of types). The rig is a plate of one known
// temperature under a torch of another, seen from above; the references
// are those temperatures, the camera's own intrinsics and pose, and its
// stated noise (NETD, offset band).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <optional>

#include "../../core/geometry/test_meshes.h"
#include "fieldsense/runner/camera/thermal_camera.h"
#include "two_level_truth.h"

namespace fieldsense::runner::camera {
namespace {

constexpr double kPlate = 900.0, kTorch = 600.0;


struct Rig {
  std::shared_ptr<const sensing::RaycastScene> scene = std::make_shared<const sensing::RaycastScene>(
      geometry::testing::box_mesh({-0.15, -0.15, -0.01}, {0.15, 0.15, 0.0}),
      std::vector<geometry::TriangleMesh>{geometry::testing::box_mesh({-0.02, -0.02, 0.15}, {0.02, 0.02, 0.2})});
  Eigen::Isometry3d X_WC = sensing::look_at({0, 0, 0.5}, {0, 0, 0}, {0, 1, 0});
};

// A camera under test, with the noise it states: pixels of a surface at T
// read T + offset + N(0, netd²), |offset| ≤ offset_band.
struct Made {
  std::unique_ptr<ThermalCamera> camera;
  double netd = 0, offset_band = 0;
};

template <bool Noisy>
struct Emulated {
  static Made make(const Rig& rig) {
    IrCameraOptions o;
    if (!Noisy) o.netd = 0, o.offset_band = 0;
    return {std::make_unique<EmulatedIrCamera>(o, std::make_shared<testing::TwoLevelTruth>(kPlate, kTorch), [&rig](double) { return rig.scene; },
                                               [&rig] { return rig.X_WC; }),
            o.netd, o.offset_band};
  }
};

template <typename Kind>
class ThermalCameraConformance : public ::testing::Test {};
using Kinds = ::testing::Types<Emulated<false>, Emulated<true>>;
TYPED_TEST_SUITE(ThermalCameraConformance, Kinds);

// A frame has the intrinsics' size, the capture's time and the pose it was
// taken from; pixels off every surface are NaN, the rest in kelvin.
TYPED_TEST(ThermalCameraConformance, FrameHasTheIntrinsicsSizeTimeAndPose) {
  const Rig rig;
  const Made m = TypeParam::make(rig);
  const sensing::PinholeCamera& K = m.camera->intrinsics();
  for (double t : {0.0, 2.5}) {
    const ThermalFrame f = m.camera->capture(t);
    EXPECT_EQ(f.width, K.width);
    EXPECT_EQ(f.height, K.height);
    ASSERT_EQ(f.kelvin.size(), static_cast<size_t>(K.width) * static_cast<size_t>(K.height));
    EXPECT_EQ(f.time, t);
    EXPECT_LT((f.X_WC.matrix() - rig.X_WC.matrix()).norm(), 1e-12);
    for (float v : f.kelvin) {
      if (!std::isnan(v)) {
        EXPECT_GT(v, 0.0f);
      }
    }
    EXPECT_TRUE(std::isnan(f.at(0, 0)));  // the corner's ray passes beside the plate
    EXPECT_TRUE(std::isnan(f.at(K.width - 1, K.height - 1)));
    EXPECT_FALSE(std::isnan(f.at(K.width / 2, K.height / 2)));
  }
}

// The plate reads its temperature and the torch, nearer, hides it and reads
// its own, both within the stated noise: the mean of many pixels within
// offset band + 4 standard errors, their spread within 20 % of the NETD.
TYPED_TEST(ThermalCameraConformance, PixelsReadTheSurfaceTheyFirstHitWithinTheStatedNoise) {
  const Rig rig;
  const Made m = TypeParam::make(rig);
  const ThermalFrame f = m.camera->capture(1.0);
  const sensing::PinholeCamera& K = m.camera->intrinsics();
  // The centre pixel's ray meets the torch first; the pixel of a plate point
  // beside the torch's shadow meets the plate.
  const std::optional<Eigen::Vector2d> uv = K.project(rig.X_WC.inverse() * Eigen::Vector3d(0.06, 0.05, 0.0));
  if (!uv) {
    ADD_FAILURE() << "the plate point is outside the view";
    return;
  }
  const auto window = [&](int u0, int v0, int half) {
    double sum = 0, sum2 = 0;
    long n = 0;
    for (int v = v0 - half; v <= v0 + half; ++v)
      for (int u = u0 - half; u <= u0 + half; ++u) {
        const double x = f.at(u, v);
        EXPECT_TRUE(std::isfinite(x)) << u << ", " << v;
        sum += x, sum2 += x * x, ++n;
      }
    const double mean = sum / n;
    return std::pair{mean, std::sqrt(std::max(0.0, sum2 / n - mean * mean))};
  };
  const auto [torch, torch_sd] = window(K.width / 2, K.height / 2, 5);
  const auto [plate, plate_sd] = window(static_cast<int>(std::lround(uv->x())), static_cast<int>(std::lround(uv->y())), 5);
  const double tol = m.offset_band + 4 * m.netd / std::sqrt(121.0) + 1e-3;
  EXPECT_NEAR(torch, kTorch, tol);
  EXPECT_NEAR(plate, kPlate, tol);
  EXPECT_NEAR(plate - torch, kPlate - kTorch, 8 * m.netd / std::sqrt(121.0) + 1e-3);  // one frame, one offset
  EXPECT_NEAR(plate_sd, m.netd, 0.2 * m.netd + 1e-3);
  EXPECT_NEAR(torch_sd, m.netd, 0.2 * m.netd + 1e-3);
}

}  // namespace
}  // namespace fieldsense::runner::camera
