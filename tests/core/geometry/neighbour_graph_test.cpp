// References: exact partition of the surface area, the analytic edge count
// of a cubic lattice, constants in the Laplacian's null space, and the
// finite-volume consistency of the surface weights on a flat plate against
// the continuous Laplacian of x² + y² (= 4).
#include "fieldsense/geometry/neighbour_graph.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <queue>

#include "fieldsense/error.h"
#include "fieldsense/geometry/mesh_io.h"
#include "test_meshes.h"

namespace fieldsense::geometry {
namespace {

int components(const NeighbourGraph& g) {
  std::vector<std::vector<int>> adj(static_cast<size_t>(g.num_points()));
  for (const auto& e : g.edges) {
    adj[static_cast<size_t>(e.i)].push_back(e.j);
    adj[static_cast<size_t>(e.j)].push_back(e.i);
  }
  std::vector<int> seen(static_cast<size_t>(g.num_points()), 0);
  int c = 0;
  for (int s = 0; s < g.num_points(); ++s) {
    if (seen[static_cast<size_t>(s)]) continue;
    ++c;
    std::queue<int> q;
    q.push(s);
    seen[static_cast<size_t>(s)] = 1;
    while (!q.empty()) {
      const int v = q.front();
      q.pop();
      for (int w : adj[static_cast<size_t>(v)])
        if (!seen[static_cast<size_t>(w)]) seen[static_cast<size_t>(w)] = 1, q.push(w);
    }
  }
  return c;
}

TEST(NeighbourGraph, BunnySurfaceGraphPartitionsTheArea) {
  const TriangleMesh b = read_mesh(testing::bunny_path()).mesh;
  BoundingBoxSelectionOptions o;
  o.target_count = 300;
  const ControlPointSet cp = select_bounding_box(b, o);
  const NeighbourGraph g = surface_graph(b, cp);
  EXPECT_NEAR(g.measure.sum(), surface_area(b), 1e-12 * surface_area(b));
  EXPECT_EQ(components(g), 1);
  for (size_t k = 0; k < g.edges.size(); ++k) {
    EXPECT_LT(g.edges[k].i, g.edges[k].j);
    EXPECT_GT(g.edges[k].factor, 0);
    if (k > 0) {
      EXPECT_TRUE(g.edges[k - 1].i < g.edges[k].i || g.edges[k - 1].j < g.edges[k].j);
    }
  }
  // A surface Voronoi-like partition has about 6 neighbours per point.
  EXPECT_NEAR(2.0 * static_cast<double>(g.edges.size()) / cp.size(), 6.0, 1.0);
  const Eigen::SparseMatrix<double> L = graph_laplacian(g);
  EXPECT_LT((L * Eigen::VectorXd::Ones(cp.size())).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(NeighbourGraph, LatticeEdgeCountAndWeights) {
  std::vector<std::array<int, 3>> ijk;
  const int n = 5;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) ijk.push_back({i, j, k});
  const Eigen::Vector3d h(0.002, 0.002, 0.0015);
  const NeighbourGraph g = lattice_graph(ijk, h);
  EXPECT_EQ(static_cast<int>(g.edges.size()), 3 * n * n * (n - 1));
  EXPECT_DOUBLE_EQ(g.measure[0], h.prod());
  for (const auto& e : g.edges) {
    if (e.length == h.z()) {
      EXPECT_DOUBLE_EQ(e.factor, h.x() * h.y() / h.z());
    } else {
      EXPECT_DOUBLE_EQ(e.factor, h.y() * h.z() / h.x());
    }
  }
  // Linear fields are harmonic at interior points: (L x)_i = 0.
  const Eigen::SparseMatrix<double> L = graph_laplacian(g);
  Eigen::VectorXd f(g.num_points());
  for (int p = 0; p < g.num_points(); ++p) f[p] = 3.0 * ijk[static_cast<size_t>(p)][0] * h.x() - ijk[static_cast<size_t>(p)][2] * h.z();
  const Eigen::VectorXd Lf = L * f;
  for (int p = 0; p < g.num_points(); ++p) {
    const auto& c = ijk[static_cast<size_t>(p)];
    const bool interior = c[0] > 0 && c[1] > 0 && c[2] > 0 && c[0] < n - 1 && c[1] < n - 1 && c[2] < n - 1;
    if (interior) {
      EXPECT_NEAR(Lf[p], 0.0, 1e-18);
    }
  }
  ijk.push_back({0, 0, 0});
  EXPECT_THROW(lattice_graph(ijk, h), InputError);
}

TEST(NeighbourGraph, SurfaceWeightsAreConsistentOnAFlatPlate) {
  // A fine triangulated unit square, control points on a coarser sub-grid:
  // Σ_j factor_ij (f_i − f_j) / area_i → −∇²f = −4 for f = x² + y².
  const int m = 64, stride = 4;
  TriangleMesh plate;
  plate.V.resize((m + 1) * (m + 1), 3);
  for (int j = 0; j <= m; ++j)
    for (int i = 0; i <= m; ++i) plate.V.row(j * (m + 1) + i) << double(i) / m, double(j) / m, 0.0;
  plate.F.resize(2 * m * m, 3);
  for (int j = 0, f = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) {
      const int a = j * (m + 1) + i, b = a + 1, c = a + m + 1, d = c + 1;
      plate.F.row(f++) << a, b, d;
      plate.F.row(f++) << a, d, c;
    }
  ControlPointSet cp;
  std::vector<int> vids;
  for (int j = stride / 2; j <= m; j += stride)
    for (int i = stride / 2; i <= m; i += stride) vids.push_back(j * (m + 1) + i);
  cp.p_WP.resize(static_cast<Eigen::Index>(vids.size()), 3);
  cp.normal = Vertices::Zero(static_cast<Eigen::Index>(vids.size()), 3);
  for (size_t k = 0; k < vids.size(); ++k) cp.p_WP.row(static_cast<Eigen::Index>(k)) = plate.V.row(vids[k]);
  cp.vertex_id = vids;
  cp.kind.assign(vids.size(), PointKind::kSurface);
  cp.label.assign(vids.size(), "");
  const NeighbourGraph g = surface_graph(plate, cp);
  EXPECT_NEAR(g.measure.sum(), 1.0, 1e-12);
  Eigen::VectorXd f(cp.size());
  for (int p = 0; p < cp.size(); ++p) f[p] = cp.p_WP.row(p).head<2>().squaredNorm();
  const Eigen::VectorXd Lf = graph_laplacian(g) * f;
  int checked = 0;
  for (int p = 0; p < cp.size(); ++p) {
    const Eigen::Vector2d q = cp.p_WP.row(p).head<2>();
    if (q.minCoeff() < 0.2 || q.maxCoeff() > 0.8) continue;  // away from the boundary
    EXPECT_NEAR(-Lf[p] / g.measure[p], 4.0, 0.2) << q.transpose();
    ++checked;
  }
  EXPECT_GT(checked, 20);
}

// The heat equation's decay rates are the eigenvalues of M⁻¹L. On the unit
// sphere the Laplace–Beltrami spectrum is l(l+1): 0, 2 (×3), 6 (×5).
// Pointwise the two-point fluxes on irregular cells are only O(1)-accurate
// (quantization of the regions on the fine mesh), but the spectrum — what
// the model integrates — converges (docs/geometry.md).
TEST(NeighbourGraph, SphereSpectrumMatchesLaplaceBeltrami) {
  const TriangleMesh sphere = testing::icosphere(5);  // 10,242 vertices
  for (int n : {300, 1000}) {
    BoundingBoxSelectionOptions o;
    o.target_count = n;
    const ControlPointSet cp = select_bounding_box(sphere, o);
    const NeighbourGraph g = surface_graph(sphere, cp);
    const Eigen::VectorXd is = g.measure.cwiseSqrt().cwiseInverse();
    const Eigen::MatrixXd S = is.asDiagonal() * Eigen::MatrixXd(graph_laplacian(g)) * is.asDiagonal();
    const Eigen::VectorXd ev = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(S, Eigen::EigenvaluesOnly).eigenvalues();
    EXPECT_NEAR(ev[0], 0.0, 1e-10);
    for (int k = 1; k <= 3; ++k) EXPECT_NEAR(ev[k], 2.0, 0.02 * 2.0) << "N = " << n << ", k = " << k;
    for (int k = 4; k <= 8; ++k) EXPECT_NEAR(ev[k], 6.0, 0.04 * 6.0) << "N = " << n << ", k = " << k;
  }
}

}  // namespace
}  // namespace fieldsense::geometry
