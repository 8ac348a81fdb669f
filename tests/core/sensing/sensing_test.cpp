// References: the pinhole formulas by hand, the frame conventions' axes,
// the paper's cylinder figure (fig:rot-proj: the near half observed), and a
// brute-force double-precision ray–triangle test over every triangle of the
// bunny (Möller–Trumbore) for the Embree visibility.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "../geometry/test_meshes.h"
#include "fieldsense/error.h"
#include "fieldsense/geometry/mesh_io.h"
#include "fieldsense/sensing/camera.h"
#include "fieldsense/sensing/visibility.h"

namespace fieldsense::sensing {
namespace {

using geometry::TriangleMesh;
using geometry::Vertices;

TEST(Camera, IrDefaultIntrinsicsFromTheFieldOfView) {
  const PinholeCamera c = PinholeCamera::ir_default();
  EXPECT_EQ(c.width, 382);
  EXPECT_EQ(c.height, 288);
  EXPECT_NEAR(c.fx, 191.0 / std::tan(26.5 * std::numbers::pi / 180), 1e-9);
  EXPECT_NEAR(c.fy, 144.0 / std::tan(19.0 * std::numbers::pi / 180), 1e-9);
  // A point on the edge of the horizontal field of view projects to u = width.
  const double z = 1.0, x = std::tan(26.5 * std::numbers::pi / 180);
  EXPECT_NEAR(c.project({x, 0, z})->x(), 382.0, 1e-9);
  EXPECT_FALSE(c.project({0, 0, -1}).has_value());
  EXPECT_TRUE(c.in_frustum({0, 0, 0.5}));
  EXPECT_FALSE(c.in_frustum({0, 0, 0.05}));  // nearer than 0.1 m
  EXPECT_FALSE(c.in_frustum({0, 0, 2.5}));   // beyond 2 m
  EXPECT_FALSE(c.in_frustum({1.0, 0, 0.5})); // outside the image
  // ray() inverts project().
  const Eigen::Vector3d p(0.1, -0.05, 0.7);
  const Eigen::Vector2d uv = *c.project(p);
  EXPECT_LT((c.ray(uv.x(), uv.y()) - p.normalized()).norm(), 1e-12);
  EXPECT_THROW(PinholeCamera::from_fov(382, 288, 190, 38), InputError);
}

TEST(Camera, LookAtAndTheTwoConventions) {
  const Eigen::Isometry3d X_WC = look_at({-1, 0, 0}, {0, 0, 0});
  // Optical: z forward (+x world), x right (−y world, z up), y down.
  EXPECT_LT((X_WC.linear().col(2) - Eigen::Vector3d::UnitX()).norm(), 1e-12);
  EXPECT_LT((X_WC.linear().col(0) + Eigen::Vector3d::UnitY()).norm(), 1e-12);
  EXPECT_LT((X_WC.linear().col(1) + Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  EXPECT_NEAR(X_WC.linear().determinant(), 1.0, 1e-12);
  // Paper: x forward, y left, z up — here the world axes themselves.
  const Eigen::Isometry3d X_WS = paper_from_optical(X_WC);
  EXPECT_LT((X_WS.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT((optical_from_paper(X_WS).matrix() - X_WC.matrix()).norm(), 1e-12);
  EXPECT_THROW(look_at({0, 0, 1}, {0, 0, 0}), InputError);  // parallel to up
}

// fig:rot-proj: a cylinder seen from the side; the paper's rule observes
// the half facing the sensor.
TEST(PaperVisibility, CylinderNearHalfObserved) {
  const double R = 0.05;
  Vertices P(36 * 10, 3);
  for (int k = 0; k < 10; ++k)
    for (int a = 0; a < 36; ++a) {
      const double phi = 2 * std::numbers::pi * (a + 0.5) / 36;
      P.row(k * 36 + a) << R * std::cos(phi), R * std::sin(phi), 0.01 * k;
    }
  Eigen::Isometry3d X_WS = Eigen::Isometry3d::Identity();
  X_WS.translation() << -0.5, 0, 0.045;  // on −x, looking along +x
  const std::vector<int> seen = paper_visibility(P, X_WS, 0.1);
  std::vector<char> is_seen(static_cast<size_t>(P.rows()), 0);
  for (int i : seen) is_seen[static_cast<size_t>(i)] = 1;
  for (int i = 0; i < P.rows(); ++i) EXPECT_EQ(is_seen[static_cast<size_t>(i)] != 0, P(i, 0) < 0) << "point " << i;
  EXPECT_EQ(seen.size(), 180u);
  // Rotating the sensor to look along −y from +y observes the +y half.
  const Eigen::Isometry3d X_WS2 = paper_from_optical(look_at({0, 0.5, 0.045}, {0, 0, 0.045}));
  for (int i : paper_visibility(P, X_WS2, 0.1)) EXPECT_GT(P(i, 1), 0);
  EXPECT_THROW(paper_visibility(P, X_WS, 0.6), InputError);
}

// Möller–Trumbore in double: the nearest hit distance along the ray, +inf if none.
double brute_force_first_hit(const TriangleMesh& m, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  double best = std::numeric_limits<double>::infinity();
  for (int f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    const Eigen::Vector3d e1 = b - a, e2 = c - a, p = d.cross(e2);
    const double det = e1.dot(p);
    if (std::abs(det) < 1e-18) continue;
    const Eigen::Vector3d s = o - a;
    const double u = s.dot(p) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = d.dot(q) / det;
    if (v < 0 || u + v > 1) continue;
    const double t = e2.dot(q) / det;
    if (t > 0 && t < best) best = t;
  }
  return best;
}

TEST(RaycastVisibility, BunnyAgreesWithBruteForce) {
  geometry::MeshReadOptions ro;
  ro.scale = 1.0;
  TriangleMesh mesh = geometry::read_mesh(geometry::testing::bunny_path(), ro).mesh;
  // Scale to ≈ 0.15 m across, centred at the origin.
  const Eigen::AlignedBox3d box = geometry::bounding_box(mesh);
  const double s = 0.15 / box.sizes().maxCoeff();
  for (int i = 0; i < mesh.num_vertices(); ++i) mesh.V.row(i) = s * (mesh.V.row(i) - box.center().transpose());
  const Vertices N = geometry::vertex_normals(mesh);
  const RaycastScene scene(mesh);
  const PinholeCamera cam = PinholeCamera::ir_default();
  RaycastOptions opt;
  opt.surface_tolerance = 1e-5;
  const double cos_max = std::cos(opt.max_incidence_deg * std::numbers::pi / 180);
  int total_seen = 0, checked_occluded = 0;
  for (const Eigen::Vector3d& eye : {Eigen::Vector3d(0.4, 0.1, 0.1), Eigen::Vector3d(-0.2, 0.3, -0.15), Eigen::Vector3d(0.05, -0.35, 0.2)}) {
    const Eigen::Isometry3d X_WC = look_at(eye, Eigen::Vector3d::Zero());
    const Observation obs = raycast_visibility(scene, mesh.V, N, X_WC, cam, opt);
    ASSERT_EQ(obs.variance.size(), static_cast<Eigen::Index>(obs.indices.size()));
    std::vector<char> seen(static_cast<size_t>(mesh.num_vertices()), 0);
    for (int i : obs.indices) seen[static_cast<size_t>(i)] = 1;
    total_seen += static_cast<int>(obs.indices.size());
    for (int i = 0; i < mesh.num_vertices(); ++i) {
      const Eigen::Vector3d p = mesh.V.row(i);
      const Eigen::Vector3d to_cam = eye - p;
      const double dist = to_cam.norm();
      const bool frustum = cam.in_frustum(X_WC.inverse() * p);
      const bool facing = N.row(i).dot(to_cam / dist) >= cos_max;
      if (seen[static_cast<size_t>(i)]) {
        EXPECT_TRUE(frustum) << "vertex " << i;
        EXPECT_TRUE(facing) << "vertex " << i;
      }
      if (!frustum || !facing) continue;
      const double hit = brute_force_first_hit(mesh, eye, -to_cam / dist);
      const bool occluded = hit < dist - 1e-4;   // clearly something in front
      const bool clear = hit > dist - 1e-7;      // clearly nothing in front
      if (occluded) {
        ++checked_occluded;
        EXPECT_FALSE(seen[static_cast<size_t>(i)]) << "occluded vertex " << i << " reported visible (hit at " << hit << " of " << dist << ")";
      }
      if (clear) {
        EXPECT_TRUE(seen[static_cast<size_t>(i)]) << "unoccluded vertex " << i << " not reported";
      }
    }
  }
  std::cout << "bunny: " << total_seen << " vertex sightings over 3 views, " << checked_occluded << " occluded candidates checked\n";
  EXPECT_GT(total_seen, 500);
  EXPECT_GT(checked_occluded, 50);
}

TEST(RaycastVisibility, OccluderHidesPointsAndBadInputIsNamed) {
  const TriangleMesh box = geometry::testing::box_mesh({-0.05, -0.05, -0.05}, {0.05, 0.05, 0.05});
  Vertices P(1, 3), N(1, 3);
  P << -0.05, 0, 0;  // centre of the −x face
  N << -1, 0, 0;
  const Eigen::Isometry3d X_WC = look_at({-0.5, 0, 0}, {0, 0, 0});
  const PinholeCamera cam = PinholeCamera::ir_default();
  EXPECT_EQ(raycast_visibility(RaycastScene(box), P, N, X_WC, cam).indices.size(), 1u);
  const TriangleMesh torch = geometry::testing::box_mesh({-0.3, -0.01, -0.01}, {-0.28, 0.01, 0.01});
  EXPECT_TRUE(raycast_visibility(RaycastScene(box, {torch}), P, N, X_WC, cam).indices.empty());
  // Facing away: the normal turned to +x.
  Vertices Nb(1, 3);
  Nb << 1, 0, 0;
  EXPECT_TRUE(raycast_visibility(RaycastScene(box), P, Nb, X_WC, cam).indices.empty());
  // Variance at normal incidence within the reference distance is σ².
  const Observation o = raycast_visibility(RaycastScene(box), P, N, X_WC, cam);
  EXPECT_NEAR(o.variance[0], 4.0, 1e-9);
  RaycastOptions bad;
  bad.max_incidence_deg = 120;
  EXPECT_THROW(raycast_visibility(RaycastScene(box), P, N, X_WC, cam, bad), InputError);
}

}  // namespace
}  // namespace fieldsense::sensing

namespace fieldsense::sensing {
namespace {

// Reference: the entries picked by hand.
TEST(ObservationMatrix, PicksTheObservedEntriesAndNamesABadIndex) {
  const Eigen::SparseMatrix<double> C = observation_matrix({4, 0, 2}, 5);
  EXPECT_EQ(C.rows(), 3);
  EXPECT_EQ(C.cols(), 5);
  EXPECT_EQ(C.nonZeros(), 3);
  const Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(5, 10, 50);
  EXPECT_EQ(Eigen::VectorXd(C * x), Eigen::Vector3d(50, 10, 30));
  EXPECT_EQ(observation_matrix({}, 5).rows(), 0);
  try {
    observation_matrix({1, 5}, 5);
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("index 5 (row 1) is outside the state of 5"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace fieldsense::sensing
