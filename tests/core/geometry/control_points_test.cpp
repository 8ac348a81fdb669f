// References: the acceptance numbers for the bounding-box method on
// the bunny (counts ±10%, every point a vertex, spacing ratio ≤ 3, coverage
// ≤ 1.5 × median spacing, determinism), brute-force nearest neighbours, the
// generalized winding number for interior points, and a cube's analytic
// lattice count.
#include "fieldsense/geometry/control_points.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "fieldsense/error.h"
#include "fieldsense/geometry/inside.h"
#include "fieldsense/geometry/mesh_io.h"
#include "fieldsense/geometry/subdivision.h"
#include "test_meshes.h"

namespace fieldsense::geometry {
namespace {

const TriangleMesh& bunny() {
  static const TriangleMesh m = read_mesh(testing::bunny_path()).mesh;
  return m;
}

void check_paper_properties(const TriangleMesh& mesh, int n, double max_ratio, double max_coverage) {
  BoundingBoxSelectionOptions o;
  o.target_count = n;
  BoundingBoxSelectionSummary s;
  const ControlPointSet cp = select_bounding_box(mesh, o, &s);
  EXPECT_NEAR(cp.size(), n, 0.10 * n) << "N = " << n;
  EXPECT_EQ(s.count, cp.size());
  for (int i = 0; i < cp.size(); ++i) {
    ASSERT_GE(cp.vertex_id[static_cast<size_t>(i)], 0);
    EXPECT_TRUE(cp.p_WP.row(i) == mesh.V.row(cp.vertex_id[static_cast<size_t>(i)]));
    EXPECT_NEAR(cp.normal.row(i).norm(), 1.0, 1e-12);
    EXPECT_EQ(cp.kind[static_cast<size_t>(i)], PointKind::kSurface);
  }
  const ControlPointQuality q = quality(cp, mesh);
  EXPECT_LE(q.spacing_max / q.spacing_median, max_ratio) << "N = " << n;
  EXPECT_LE(q.coverage, max_coverage * q.spacing_median) << "N = " << n;
  const ControlPointSet again = select_bounding_box(mesh, o);
  EXPECT_EQ(again.vertex_id, cp.vertex_id);
  EXPECT_TRUE(again.p_WP == cp.p_WP);
}

TEST(ControlPoints, BunnyCountsSpacingAndCoverage) {
  for (int n : {100, 300, 600}) check_paper_properties(bunny(), n, 3.0, 1.5);
}

TEST(ControlPoints, RefinedBunnyTenThousand) {
  const TriangleMesh fine = subdivide(bunny(), 3);
  ASSERT_GT(fine.num_vertices(), 110000);
  check_paper_properties(fine, 10000, 3.0, 1.5);
}

TEST(ControlPoints, PaperExactModeMergesOnlyIdenticalVertices) {
  BoundingBoxSelectionOptions o;
  o.target_count = 300;
  o.merge_fraction = 0;
  BoundingBoxSelectionSummary s;
  const ControlPointSet cp = select_bounding_box(bunny(), o, &s);
  EXPECT_NEAR(cp.size(), 300, 30);
  // Brute force: map every grid sample of the reported spacing to its
  // nearest vertex and count the distinct ones.
  const Eigen::AlignedBox3d box = bounding_box(bunny());
  int n[3];
  for (int a = 0; a < 3; ++a) n[a] = std::max(1, static_cast<int>(std::lround(box.sizes()[a] / s.spacing_used)));
  std::vector<char> hit(static_cast<size_t>(bunny().num_vertices()), 0);
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const Eigen::Vector3d p = box.min() + Eigen::Vector3d((i + 0.5) * box.sizes().x() / n[0],
                                                              (j + 0.5) * box.sizes().y() / n[1],
                                                              (k + 0.5) * box.sizes().z() / n[2]);
        int best = 0;
        for (int v = 1; v < bunny().num_vertices(); ++v)
          if ((bunny().V.row(v).transpose() - p).squaredNorm() < (bunny().V.row(best).transpose() - p).squaredNorm()) best = v;
        hit[static_cast<size_t>(best)] = 1;
      }
  std::vector<int> expected;
  for (int v = 0; v < bunny().num_vertices(); ++v)
    if (hit[static_cast<size_t>(v)]) expected.push_back(v);
  EXPECT_EQ(cp.vertex_id, expected);
}

TEST(ControlPoints, SpacingModeAndValidation) {
  BoundingBoxSelectionOptions o;
  o.spacing = 1.0;  // bunny units are cm-scale: ~1
  const ControlPointSet cp = select_bounding_box(bunny(), o);
  EXPECT_GT(cp.size(), 50);
  BoundingBoxSelectionOptions bad;
  EXPECT_THROW(select_bounding_box(bunny(), bad), InputError);  // neither count nor spacing
  bad.target_count = 5000;  // more than the 1,839 vertices
  try {
    select_bounding_box(bunny(), bad);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("control_points.count = 5000"), std::string::npos) << e.what();
  }
}

TEST(InsideTest, AgreesWithWindingNumberOnTheBunny) {
  const InsideTester tester(bunny(), "bunny");
  std::mt19937 rng(42);
  const Eigen::AlignedBox3d box = bounding_box(bunny());
  std::uniform_real_distribution<double> ux(box.min().x(), box.max().x()), uy(box.min().y(), box.max().y()),
      uz(box.min().z(), box.max().z());
  int inside = 0;
  for (int s = 0; s < 2000; ++s) {
    const Eigen::Vector3d p(ux(rng), uy(rng), uz(rng));
    const double w = testing::winding_number(bunny(), p);
    if (std::abs(w - 0.5) < 0.1) continue;  // numerically on the surface: either answer is right
    EXPECT_EQ(tester.inside(p), w > 0.5) << p.transpose() << " w = " << w;
    inside += w > 0.5;
  }
  EXPECT_GT(inside, 200);  // the sample exercised both answers
}

TEST(InsideTest, RaysThroughEdgesAndVerticesOfACube) {
  const TriangleMesh cube = testing::box_mesh(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones());
  const InsideTester t(cube);
  // Axis rays from these points pass exactly through the diagonals of the
  // cube's face triangulation and through its vertices.
  EXPECT_TRUE(t.inside(Eigen::Vector3d(0.5, 0.5, 0.5)));
  EXPECT_TRUE(t.inside(Eigen::Vector3d(0.25, 0.25, 0.25)));
  EXPECT_FALSE(t.inside(Eigen::Vector3d(1.5, 0.5, 0.5)));
  EXPECT_FALSE(t.inside(Eigen::Vector3d(-0.5, 0.0, 0.0)));
  EXPECT_NEAR(distance_to_mesh(cube, Eigen::Vector3d(0.5, 0.5, 2.0)), 1.0, 1e-15);
  EXPECT_NEAR(distance_to_mesh(cube, Eigen::Vector3d(2.0, 2.0, 0.5)), std::sqrt(2.0), 1e-15);
}

TEST(InsideTest, LocalSurfaceDistanceEqualsBruteForce) {
  const SurfaceDistance sd(bunny());
  std::mt19937 rng(7);
  const Eigen::AlignedBox3d box = bounding_box(bunny());
  std::uniform_real_distribution<double> u(-0.2, 1.2);
  for (int s = 0; s < 300; ++s) {
    const Eigen::Vector3d t(u(rng), u(rng), u(rng));
    const Eigen::Vector3d p = box.min() + t.cwiseProduct(box.sizes());
    EXPECT_NEAR(sd.distance(p), distance_to_mesh(bunny(), p), 1e-12) << p.transpose();
  }
}

TEST(InteriorLattice, CubeCountIsAnalytic) {
  const TriangleMesh cube = testing::box_mesh(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones());
  // spacing 0.1: lattice centred in the box, 11 points per axis at 0, 0.1, ..
  // 1; keeping points ≥ 0.05 from the surface leaves 9³.
  const ControlPointSet cp = interior_lattice(cube, 0.1);
  EXPECT_EQ(cp.size(), 9 * 9 * 9);
  for (int i = 0; i < cp.size(); ++i) EXPECT_EQ(cp.kind[static_cast<size_t>(i)], PointKind::kInterior);
}

TEST(InteriorLattice, BunnyPointsAreInsideByWindingNumber) {
  const ControlPointSet cp = interior_lattice(bunny(), 0.8);
  ASSERT_GT(cp.size(), 100);
  for (int i = 0; i < cp.size(); ++i) {
    EXPECT_GT(testing::winding_number(bunny(), cp.p_WP.row(i).transpose()), 0.5);
    EXPECT_GE(distance_to_mesh(bunny(), cp.p_WP.row(i).transpose()), 0.4 - 1e-12);
  }
  TriangleMesh open = bunny();
  open.F.conservativeResize(open.F.rows() - 1, 3);
  EXPECT_THROW(interior_lattice(open, 0.8), InputError);
}

TEST(ManualPoints, CsvSurfaceInteriorAndErrors) {
  const TriangleMesh cube = testing::box_mesh(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones());
  const auto dir = std::filesystem::temp_directory_path();
  const std::string ok = (dir / "fs_manual_ok.csv").string();
  std::ofstream(ok) << "x,y,z,label\n1,1,1,corner\n0.5,0.5,0.5,centre\n0.5, 0.5, 1.0005\n";
  const ControlPointSet cp = read_manual_points(ok, cube, 1e-3);
  ASSERT_EQ(cp.size(), 3);
  EXPECT_EQ(cp.kind[0], PointKind::kSurface);
  EXPECT_EQ(cp.vertex_id[0], 7);
  EXPECT_EQ(cp.label[0], "corner");
  EXPECT_EQ(cp.kind[1], PointKind::kInterior);
  EXPECT_EQ(cp.kind[2], PointKind::kSurface);
  const std::string bad = (dir / "fs_manual_bad.csv").string();
  std::ofstream(bad) << "0.5,0.5,0.5\n2,2,2\n";
  try {
    read_manual_points(bad, cube, 1e-3);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("fs_manual_bad.csv: line 2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("outside"), std::string::npos) << e.what();
  }
  std::ofstream(bad) << "0.5,0.5,0.5\n0.5,0.5,zero\n";
  EXPECT_THROW(read_manual_points(bad, cube, 1e-3), InputError);
  std::filesystem::remove(ok);
  std::filesystem::remove(bad);
}

}  // namespace
}  // namespace fieldsense::geometry
