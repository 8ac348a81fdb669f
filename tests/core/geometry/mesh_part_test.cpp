// The mesh part's control points and finite-volume weights against
// independent references: the mesh's own volume and area, and the analytic
// slowest decay rate of heat conduction in an insulated cube.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <numbers>

#include "fieldsense/error.h"
#include "fieldsense/geometry/mesh_io.h"
#include "fieldsense/geometry/mesh_part.h"
#include "fieldsense/geometry/subdivision.h"
#include "test_meshes.h"

namespace fieldsense::geometry {
namespace {

// A cube of side L meshed finely enough that the surface selection finds
// vertices everywhere (midpoint subdivision keeps the geometry).
TriangleMesh fine_cube(double L, int levels) {
  return subdivide(testing::box_mesh(Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(L)), levels,
                   SubdivisionScheme::kMidpoint);
}

TEST(MeshPart, VolumesAndAreasAddUpToTheMesh) {
  const double L = 0.04;
  MeshPartOptions o;
  o.spacing = 0.005;
  const MeshPart p = make_mesh_part(fine_cube(L, 4), o);
  ASSERT_GT(p.num_surface, 50);
  ASSERT_GT(p.size() - p.num_surface, 100);
  for (int i = 0; i < p.size(); ++i) {
    EXPECT_EQ(p.points.kind[static_cast<size_t>(i)] == PointKind::kSurface, i < p.num_surface) << i;
    EXPECT_GT(p.volume[i], 0) << i;
  }
  // Skin (area · s/2) and cells (s³) tile the cube up to the lattice's
  // fit: interior cells are whole cubes at least s/2 inside.
  EXPECT_NEAR(p.area.sum(), 6 * L * L, 1e-9);
  EXPECT_NEAR(p.volume.sum() / (L * L * L), 1.0, 0.15);
  // Links: each pair once, positive.
  for (const GraphEdge& e : p.links) {
    EXPECT_LT(e.i, e.j);
    EXPECT_GT(e.factor, 0);
  }
}

TEST(MeshPart, SlowestConductionModeOfACubeDecaysAtTheAnalyticRate) {
  // Insulated cube, side L: the slowest non-uniform mode cos(πx/L) decays at
  // α (π/L)²; the network's: the second-smallest λ of K v = λ C v with
  // K the conductance Laplacian and C = ρ c V (here ρ c = 1, k = 1).
  const double L = 0.04;
  MeshPartOptions o;
  o.spacing = 0.004;
  const MeshPart p = make_mesh_part(fine_cube(L, 4), o);
  const int n = p.size();
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n, n);
  for (const GraphEdge& e : p.links) {
    K(e.i, e.i) += e.factor, K(e.j, e.j) += e.factor;
    K(e.i, e.j) -= e.factor, K(e.j, e.i) -= e.factor;
  }
  const Eigen::MatrixXd C = p.volume.asDiagonal();
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> es(K, C);
  ASSERT_EQ(es.info(), Eigen::Success);
  EXPECT_NEAR(es.eigenvalues()[0], 0.0, 1e-6 * es.eigenvalues()[1]);  // uniform: no decay
  const double exact = std::numbers::pi * std::numbers::pi / (L * L);
  EXPECT_NEAR(es.eigenvalues()[1] / exact, 1.0, 0.15) << es.eigenvalues()[1] << " vs " << exact;
  // The three slowest modes (one per axis) agree with one another.
  EXPECT_NEAR(es.eigenvalues()[3] / es.eigenvalues()[1], 1.0, 0.1);
}

TEST(MeshPart, BunnyAtTenThousandPoints) {
  // configs/bunny.yaml's part: the bunny scaled to ≈ 0.15 m, 4.2 mm spacing: ≈ 10,000 control points (issue
  // 9).
  MeshReadOptions ro;
  ro.scale = 0.015;
  const TriangleMesh bunny =
      subdivide(read_mesh(testing::bunny_path(), ro).mesh, 1, SubdivisionScheme::kLoop);
  MeshPartOptions o;
  o.spacing = 0.0042;
  const MeshPart p = make_mesh_part(bunny, o);
  std::printf("bunny: %d control points (%d surface), %zu links, extent %.3f m\n", p.size(), p.num_surface,
              p.links.size(), bounding_box(bunny).sizes().maxCoeff());
  EXPECT_NEAR(p.volume.sum() / signed_volume(bunny), 1.0, 0.15);
  EXPECT_GT(p.size(), 8000);
  EXPECT_LT(p.size(), 12000);
}

TEST(MeshPart, BadInputIsNamed) {
  MeshPartOptions o;
  o.spacing = 0;
  try {
    make_mesh_part(fine_cube(0.04, 2), o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("part.spacing = 0"), std::string::npos) << e.what();
  }
  o.spacing = 0.05;  // larger than the cube: no interior point
  EXPECT_THROW(make_mesh_part(fine_cube(0.04, 2), o), InputError);
}

}  // namespace
}  // namespace fieldsense::geometry
