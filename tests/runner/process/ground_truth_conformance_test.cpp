// What every process::GroundTruth must do: one typed suite run on each
// implementation (a new one joins the list of types). The tables hold a
// known linear field on a 6 × 5 × 4 lattice of 2 mm cells at t = 0 and 1 s;
// references are that field (stored as float) and the implementation's own
// point queries.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <random>
#include <vector>

#include "fieldsense/runner/process/ground_truth.h"
#include "support/linear_table.h"

namespace fieldsense::runner::process {
namespace {

constexpr double kH = 0.002;

// The lattice's nodes, and the table written with or without its grid.
std::shared_ptr<const GroundTruth> lattice_table(bool with_grid) {
  TableGrid grid;
  for (int i = 0; i < 6; ++i) grid.x.push_back((i + 0.5) * kH);
  for (int i = 0; i < 5; ++i) grid.y.push_back((i + 0.5) * kH);
  for (int i = 0; i < 4; ++i) grid.z.push_back((i + 0.5) * kH);
  const std::string file = (std::filesystem::temp_directory_path() /
                            ("fs_gt_conf_" + std::to_string(::getpid()) + (with_grid ? "_g" : "_s") + ".h5")).string();
  if (with_grid) {
    bench::write_linear_table(file, grid);
  } else {
    const long n = static_cast<long>(grid.x.size() * grid.y.size() * grid.z.size());
    Eigen::Matrix<double, Eigen::Dynamic, 3> nodes(n, 3);
    long c = 0;
    for (double z : grid.z)
      for (double y : grid.y)
        for (double x : grid.x) nodes.row(c++) << x, y, z;
    TableWriter w(file, nodes, std::vector<double>(static_cast<size_t>(n), 0.0), nullptr, {}, "name: scattered\n");
    for (int f = 0; f < 2; ++f) {
      ProcessFrame fr;
      fr.time = f, fr.index = f;
      fr.enthalpy.assign(static_cast<size_t>(n), 0.0);
      for (long i = 0; i < n; ++i) fr.temperature.push_back(static_cast<float>(bench::linear_field(nodes.row(i).transpose(), fr.time)));
      w.append(fr);
    }
    w.finish(ProcessSummary{});
  }
  auto gt = std::make_shared<const TableGroundTruth>(file);
  std::filesystem::remove(file);  // the reader keeps it open (POSIX)
  return gt;
}

struct GriddedTable {
  static constexpr bool kNaNOutside = true;  // trilinear within the grid, NaN beyond it
  static std::shared_ptr<const GroundTruth> make() { return lattice_table(true); }
};
// Without /grid: inverse-distance over the 8 nearest nodes, which has no
// extent (a point far off gets the nearest nodes' mean).
struct ScatteredTable {
  static constexpr bool kNaNOutside = false;
  static std::shared_ptr<const GroundTruth> make() { return lattice_table(false); }
};

template <typename Kind>
class GroundTruthConformance : public ::testing::Test {};
using Kinds = ::testing::Types<GriddedTable, ScatteredTable>;
TYPED_TEST_SUITE(GroundTruthConformance, Kinds);

bool same(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

TYPED_TEST(GroundTruthConformance, ManyPointsAreTheOnePointQueries) {
  const auto gt = TypeParam::make();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.002, 0.014);
  Eigen::Matrix<double, Eigen::Dynamic, 3> P(200, 3);
  for (int i = 0; i < P.rows(); ++i) P.row(i) << u(rng), u(rng), u(rng);
  for (double t : {0.0, 0.3, 1.0}) {
    const Eigen::VectorXd T = gt->temperatures(P, t);
    ASSERT_EQ(T.size(), P.rows());
    for (int i = 0; i < P.rows(); ++i) EXPECT_TRUE(same(T[i], gt->temperature(P.row(i).transpose(), t))) << i << " at " << t;
  }
  EXPECT_LE(gt->start_time(), gt->end_time());
}

// At a node: the stored field at the frame times, linear in time between.
TYPED_TEST(GroundTruthConformance, NodesHoldTheFieldLinearInTime) {
  const auto gt = TypeParam::make();
  const std::vector<Eigen::Vector3d> nodes = {Eigen::Vector3d(0.5 * kH, 0.5 * kH, 0.5 * kH), Eigen::Vector3d(3.5 * kH, 2.5 * kH, 1.5 * kH),
                                             Eigen::Vector3d(5.5 * kH, 4.5 * kH, 3.5 * kH)};
  for (const Eigen::Vector3d& node : nodes) {
    const double f0 = static_cast<float>(bench::linear_field(node, 0)), f1 = static_cast<float>(bench::linear_field(node, 1));
    EXPECT_NEAR(gt->temperature(node, 0), f0, 1e-9);
    EXPECT_NEAR(gt->temperature(node, 1), f1, 1e-9);
    EXPECT_NEAR(gt->temperature(node, 0.25), 0.75 * f0 + 0.25 * f1, 1e-9);
  }
}

TYPED_TEST(GroundTruthConformance, NoMaterialIsNaN) {
  if (!TypeParam::kNaNOutside) GTEST_SKIP() << "this table has no extent: inverse distance answers everywhere";
  const auto gt = TypeParam::make();
  EXPECT_TRUE(std::isnan(gt->temperature(Eigen::Vector3d(0.5, 0.5, 0.5), 0.5)));
  EXPECT_FALSE(std::isnan(gt->temperature(Eigen::Vector3d(3 * kH, 2.5 * kH, 2 * kH), 0.5)));
}

}  // namespace
}  // namespace fieldsense::runner::process
