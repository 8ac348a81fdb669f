// References: Euler's formula (V' = V + E, F' = 4F), exactness of midpoint
// subdivision (volume unchanged), affine invariance and planarity of Loop
// subdivision (its weights sum to one).
#include "fieldsense/geometry/subdivision.h"

#include <gtest/gtest.h>

#include "fieldsense/error.h"
#include "fieldsense/geometry/mesh_io.h"
#include "test_meshes.h"

namespace fieldsense::geometry {
namespace {

TEST(Subdivision, BunnyCountsFollowEuler) {
  const TriangleMesh b = read_mesh(testing::bunny_path()).mesh;
  // Closed genus-0 mesh: E = 3F/2, V' = V + E.
  int v = b.num_vertices(), f = b.num_faces();
  const TriangleMesh r = subdivide(b, 3);
  for (int l = 0; l < 3; ++l) {
    v += 3 * f / 2;
    f *= 4;
  }
  EXPECT_EQ(r.num_vertices(), v);
  EXPECT_EQ(r.num_faces(), f);
  EXPECT_EQ(r.num_vertices(), 117570);
  EXPECT_TRUE(analyze_topology(r).closed());
  // Loop shrinks convex-ish shapes slightly; the bunny keeps most volume.
  EXPECT_NEAR(signed_volume(r) / signed_volume(b), 1.0, 0.02);
}

TEST(Subdivision, MidpointKeepsGeometryExactly) {
  const TriangleMesh b = read_mesh(testing::bunny_path()).mesh;
  const TriangleMesh r = subdivide(b, 2, SubdivisionScheme::kMidpoint);
  EXPECT_NEAR(signed_volume(r), signed_volume(b), 1e-12 * signed_volume(b));
  EXPECT_NEAR(surface_area(r), surface_area(b), 1e-12 * surface_area(b));
}

TEST(Subdivision, LoopIsAffineInvariantAndKeepsPlanesPlanar) {
  const TriangleMesh b = read_mesh(testing::bunny_path()).mesh;
  Eigen::Matrix3d A;
  A << 2, 0.1, 0, 0, 1, 0.3, 0.2, 0, 0.5;
  const Eigen::RowVector3d t(1, -2, 3);
  TriangleMesh moved = b;
  moved.V = (b.V * A.transpose()).rowwise() + t;
  const TriangleMesh r1 = subdivide(b, 1), r2 = subdivide(moved, 1);
  const Vertices r1_moved = (r1.V * A.transpose()).rowwise() + t;
  EXPECT_LT((r1_moved - r2.V).cwiseAbs().maxCoeff(), 1e-12);
  // A flat square (open mesh, crease rules on the boundary) stays flat.
  const TriangleMesh cube = testing::box_mesh(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones());
  TriangleMesh square;
  square.V = cube.V.topRows(4);  // the corners with z = 0
  square.F = cube.F.topRows(2);  // the z = 0 face
  const TriangleMesh rs = subdivide(square, 3);
  EXPECT_LT(rs.V.col(2).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_THROW(subdivide(b, -1), InputError);
}

}  // namespace
}  // namespace fieldsense::geometry
