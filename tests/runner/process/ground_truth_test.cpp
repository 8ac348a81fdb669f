// References: a linear field in space and time (trilinear and linear-in-time
// interpolation reproduce it exactly), the uninterrupted simulation (an
// interrupted and resumed one must equal it bit for bit), and the layout
// rules of docs/ground_truth.md (errors name the dataset).
#include "build_paths.h"
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <filesystem>

#include "../app/cli_runner.h"
#include "fieldsense/error.h"
#include "fieldsense/geometry/mesh_io.h"
#include "fieldsense/runner/process/ground_truth.h"
#include "support/linear_table.h"

namespace fieldsense::runner::process {
namespace {

std::string temp(const std::string& name) { return (std::filesystem::temp_directory_path() / name).string(); }

double linear_field(const Eigen::Vector3d& p, double t) { return 300 + 1e4 * p.x() - 5e3 * p.y() + 2e4 * p.z() + 3 * t; }

TEST(GroundTruthTable, InterpolatesALinearFieldExactly) {
  // A 6 × 5 × 4 grid of 1 mm cells; the cells with k = 3 never exist.
  TableGrid grid;
  for (int i = 0; i < 6; ++i) grid.x.push_back(0.0005 + 0.001 * i);
  for (int j = 0; j < 5; ++j) grid.y.push_back(0.0005 + 0.001 * j);
  for (int k = 0; k < 4; ++k) grid.z.push_back(0.0005 + 0.001 * k);
  Eigen::Matrix<double, Eigen::Dynamic, 3> nodes(6 * 5 * 3, 3);
  std::vector<double> act;
  int n = 0;
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 5; ++j)
      for (int i = 0; i < 6; ++i) {
        if (k == 3) {
          grid.node_of_cell.push_back(-1);
          continue;
        }
        grid.node_of_cell.push_back(n);
        nodes.row(n) << grid.x[static_cast<size_t>(i)], grid.y[static_cast<size_t>(j)], grid.z[static_cast<size_t>(k)];
        act.push_back(k == 2 ? 1.0 : 0.0);  // the top layer is born at t = 1
        ++n;
      }
  const std::string file = temp("fs_linear.h5");
  {
    TableWriter w(file, nodes, act, &grid, {{"voxel", 0.001, "m"}}, "name: linear\n");
    for (int f = 0; f < 4; ++f) {
      ProcessFrame fr;
      fr.time = 0.6 * f;
      fr.index = f;
      fr.enthalpy.assign(static_cast<size_t>(n), 0.0);
      for (int i = 0; i < n; ++i)
        fr.temperature.push_back(act[static_cast<size_t>(i)] <= fr.time ? static_cast<float>(linear_field(nodes.row(i).transpose(), fr.time))
                                                                         : std::nanf(""));
      w.append(fr);
    }
    w.finish(ProcessSummary{});
  }
  const TableGroundTruth gt(file);
  EXPECT_TRUE(gt.complete());
  EXPECT_EQ(gt.times().size(), 4u);
  EXPECT_EQ(gt.config_yaml(), "name: linear\n");
  // Inside the lower two layers, between frames: exact up to float storage.
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0.0011, 0.0023, 0.0007), Eigen::Vector3d(0.0045, 0.0005, 0.0013),
                                  Eigen::Vector3d(0.0030, 0.0040, 0.0010)})
    for (double t : {0.0, 0.3, 0.95, 1.7}) EXPECT_NEAR(gt.temperature(p, t), linear_field(p, t), 2e-4) << p.transpose() << " t " << t;
  // The top layer: present from t = 1.2 (the first frame after its birth).
  const Eigen::Vector3d top(0.0025, 0.0025, 0.0025);
  EXPECT_NEAR(gt.temperature(top, 1.5), linear_field(top, 1.5), 2e-4);
  // Above the material (k = 3 never exists): extrapolated from below, finite.
  EXPECT_TRUE(std::isfinite(gt.temperature(Eigen::Vector3d(0.002, 0.002, 0.0034), 1.5)));
  // Batch queries equal single ones.
  Eigen::Matrix<double, Eigen::Dynamic, 3> P(3, 3);
  P << 0.001, 0.001, 0.001, 0.002, 0.003, 0.0015, 0.004, 0.002, 0.0005;
  const Eigen::VectorXd b = gt.temperatures(P, 0.9);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(b[i], gt.temperature(P.row(i).transpose(), 0.9));
  std::filesystem::remove(file);
}

// Cells growing away from a fine core, as the substrate's do: the O(1)
// axis location must find the bracketing centres everywhere (a wrong one
// breaks the exactness on a linear field, weights being clamped to [0, 1]).
TEST(GroundTruthTable, InterpolatesExactlyOnAGrowingGrid) {
  TableGrid grid;
  const auto axis = [](std::vector<double>& c) {
    double x = 0, h = 0.004;
    for (int i = 0; i < 6; ++i, h /= 1.5) c.push_back(x += h);  // coarse, shrinking
    for (int i = 0; i < 12; ++i) c.push_back(x += 0.0005);       // fine core
    for (int i = 0; i < 6; ++i, h *= 1.5) c.push_back(x += h);   // growing again
  };
  axis(grid.x);
  axis(grid.y);
  for (int k = 0; k < 5; ++k) grid.z.push_back(0.001 * k + 0.0003 * k * k);
  const std::string file = temp("fs_growing.h5");
  bench::write_linear_table(file, grid);
  const TableGroundTruth gt(file);
  // 10,000 points (the parallel path) spread over the whole grid interior,
  // many of them exactly on cell centres.
  Eigen::Matrix<double, Eigen::Dynamic, 3> P(10000, 3);
  for (int i = 0; i < P.rows(); ++i) {
    const double a = (i * 0.6180339887) - std::floor(i * 0.6180339887), b = (i * 0.7548776662) - std::floor(i * 0.7548776662);
    const double e = (i * 0.5698402910) - std::floor(i * 0.5698402910);
    P.row(i) << grid.x.front() + a * (grid.x.back() - grid.x.front()), grid.y.front() + b * (grid.y.back() - grid.y.front()),
        grid.z.front() + e * (grid.z.back() - grid.z.front());
    if (i % 7 == 0) P.row(i) << grid.x[static_cast<size_t>(i % grid.x.size())], grid.y[static_cast<size_t>((i / 7) % grid.y.size())], grid.z[2];
  }
  const Eigen::VectorXd T = gt.temperatures(P, 0.4);
  double worst = 0;
  for (int i = 0; i < P.rows(); ++i) worst = std::max(worst, std::abs(T[i] - bench::linear_field(P.row(i).transpose(), 0.4)));
  EXPECT_LT(worst, 2e-4);
  std::filesystem::remove(file);
}

TEST(GroundTruthTable, MissingDatasetIsNamed) {
  const std::string file = temp("fs_bad.h5");
  const hid_t f = H5Fcreate(file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  H5Fclose(f);
  try {
    TableGroundTruth gt(file);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nodes"), std::string::npos) << e.what();
  }
  EXPECT_THROW(TableGroundTruth(temp("does_not_exist.h5")), InputError);
  std::filesystem::remove(file);
}

// `fieldsense simulate` on a small part: stopped with --until and resumed,
// the table equals an uninterrupted run's frame for frame.
TEST(SimulateCommand, ResumeEqualsAnUninterruptedRun) {
  const std::vector<std::string> small = {"--set", "part.layers=1",           "--set", "part.outer_length=0.03",
                                          "--set", "part.outer_width=0.02",   "--set", "part.beads_per_layer=1",
                                          "--set", "part.substrate_length=0.05", "--set", "part.substrate_width=0.04",
                                          "-q"};
  const std::string full = temp("fs_full.h5"), part = temp("fs_part.h5");
  std::vector<std::string> a = {"simulate", "-o", full};
  a.insert(a.end(), small.begin(), small.end());
  const auto r1 = testing::run(a);
  ASSERT_EQ(r1.code, 0) << r1.err;
  EXPECT_NE(r1.out.find("complete"), std::string::npos) << r1.out;
  std::vector<std::string> b = {"simulate", "-o", part, "--until", "4.2"};
  b.insert(b.end(), small.begin(), small.end());
  const auto r2 = testing::run(b);
  ASSERT_EQ(r2.code, 0) << r2.err;
  EXPECT_NE(r2.out.find("stopped (resumable)"), std::string::npos) << r2.out;
  {
    const TableGroundTruth interrupted(part);  // a valid, readable table of the time simulated so far
    EXPECT_FALSE(interrupted.complete());
    EXPECT_NEAR(interrupted.end_time(), 4.2, 1e-9);
  }
  const auto r3 = testing::run({"simulate", "-o", part, "--resume", "-q"});
  ASSERT_EQ(r3.code, 0) << r3.err;
  {
  const TableGroundTruth x(full), y(part);
  ASSERT_TRUE(y.complete());
  ASSERT_EQ(x.times().size(), y.times().size());
  for (size_t f = 0; f < x.times().size(); ++f) {
    EXPECT_EQ(x.times()[f], y.times()[f]);
    const std::vector<float> u = x.frame(static_cast<long>(f)), v = y.frame(static_cast<long>(f));
    ASSERT_EQ(u.size(), v.size());
    size_t differ = 0;
    for (size_t i = 0; i < u.size(); ++i) differ += !(u[i] == v[i] || (std::isnan(u[i]) && std::isnan(v[i])));
    EXPECT_EQ(differ, 0u) << "frame " << f;
  }
  }
  // A complete table cannot be resumed; a bad key is named.
  const auto r4 = testing::run({"simulate", "-o", part, "--resume", "-q"});
  EXPECT_EQ(r4.code, 1);
  EXPECT_NE(r4.err.find("complete"), std::string::npos) << r4.err;
  const auto r5 = testing::run({"simulate", "-o", temp("fs_x.h5"), "--set", "process.voxel=-1"});
  EXPECT_EQ(r5.code, 1);
  EXPECT_NE(r5.err.find("process.voxel"), std::string::npos) << r5.err;
  std::filesystem::remove(full);
  std::filesystem::remove(part);
}

}  // namespace
}  // namespace fieldsense::runner::process

namespace fieldsense::runner::process {
namespace {

// `simulate --domain box`: the table holds what the library's box scenario
// computes for the same inputs (the CLI wires the domain, the source and
// the process section through); `--domain mesh` voxelizes the bunny and
// heats it; missing arguments are named.
TEST(SimulateCommand, BoxAndMeshDomains) {
  const std::string file = temp("fs_box.h5");
  const auto r = testing::run({"simulate", "--domain", "box", "--box-min", "0,0,0", "--box-max", "0.02,0.01,0.006", "--cell", "0.002",
                               "--duration", "1.2", "--power", "400", "--from", "0.004,0.005,0.006", "--to", "0.016,0.005,0.006",
                               "--speed", "0.01", "-q", "-o", file});
  ASSERT_EQ(r.code, 0) << r.err;
  const TableGroundTruth gt(file);
  EXPECT_TRUE(gt.complete());
  ProcessOptions o;  // the defaults: the embedded scenario's process section
  VoxelSimulator sim(box_scenario({0, 0, 0}, {0.02, 0.01, 0.006}, 0.002, 1.2, 400, {0.004, 0.005, 0.006}, {0.016, 0.005, 0.006}, 0.01), o);
  ProcessFrame last;
  sim.run([&](const ProcessFrame& f) { last = f; });
  ASSERT_EQ(gt.nodes().rows(), static_cast<Eigen::Index>(last.temperature.size()));
  EXPECT_EQ(gt.frame(static_cast<long>(gt.times().size()) - 1), last.temperature);
  EXPECT_GT(*std::max_element(last.temperature.begin(), last.temperature.end()), 400.0f);  // the source heated it

  const std::string mfile = temp("fs_bunny.h5");
  const auto m = testing::run({"simulate", "--domain", "mesh", "--mesh", std::string(fieldsense::build_paths::data_dir()) + "/bunny.obj",
                               "--mesh-scale", "0.002", "--cell", "0.001", "--duration", "0.6", "--power", "300", "--speed", "0.01",
                               "-q", "-o", mfile});
  ASSERT_EQ(m.code, 0) << m.err;
  const TableGroundTruth bunny(mfile);
  // Cells whose centre is inside: their volume is the mesh's (divergence
  // theorem) to within the surface layer's half cells.
  geometry::MeshReadOptions mo;
  mo.scale = 0.002;
  const geometry::TriangleMesh mesh = geometry::read_mesh(std::string(fieldsense::build_paths::data_dir()) + "/bunny.obj", mo).mesh;
  double volume = 0;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
    volume += a.dot(b.cross(c)) / 6;
  }
  EXPECT_NEAR(static_cast<double>(bunny.nodes().rows()) * 1e-9, volume, 0.08 * volume);
  const std::vector<float> end = bunny.frame(static_cast<long>(bunny.times().size()) - 1);
  EXPECT_GT(*std::max_element(end.begin(), end.end()), 320.0f);
  EXPECT_EQ(testing::run({"simulate", "--resume", "-o", file}).code, 1);  // box tables do not resume
  const auto bad = testing::run({"simulate", "--domain", "box", "--duration", "1", "-o", temp("fs_bad_box.h5")});
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.err.find("needs --box-min x,y,z and --box-max x,y,z"), std::string::npos) << bad.err;
  std::filesystem::remove(file);
  std::filesystem::remove(mfile);
}

}  // namespace
}  // namespace fieldsense::runner::process
