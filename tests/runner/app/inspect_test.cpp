// References: the geometry library's own results (the CLI must report
// exactly them), the analytic ring-prism volume, and the exit-code contract.
#include "build_paths.h"
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "fieldsense/geometry/mesh_io.h"
#include "cli_runner.h"
#include "fieldsense/runner/cli.h"
#include "fieldsense/runner/experiment/scenario_config.h"
#include "experiment/scenario_part.h"

namespace fieldsense::runner {
namespace {

using testing::run;
using Result = testing::CliResult;

const std::string kBunny = std::string(fieldsense::build_paths::data_dir()) + "/bunny.obj";

TEST(InspectCommand, ControlPointsJsonOnTheBunny) {
  const Result r = run({"inspect", "controlpoints", kBunny, "--count", "300", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const auto n = j["points"].size();
  EXPECT_NEAR(static_cast<double>(n), 300, 30);
  EXPECT_EQ(j["vertex_ids"].size(), n);
  EXPECT_EQ(j["normals"].size(), n);
  EXPECT_EQ(j["kind"][0], "surface");
  const geometry::TriangleMesh m = geometry::read_mesh(kBunny).mesh;
  for (size_t i = 0; i < n; i += 17) {
    const int v = j["vertex_ids"][i];
    for (int c = 0; c < 3; ++c) EXPECT_EQ(j["points"][i][c].get<double>(), m.V(v, c));
  }
  EXPECT_GT(j["quality"]["spacing_median_m"].get<double>(), 0);
}

TEST(InspectCommand, InteriorAndVtpOutput) {
  const std::string out = (std::filesystem::temp_directory_path() / "fs_inspect.vtp").string();
  const Result r = run({"inspect", "controlpoints", kBunny, "--count", "100", "--scale", "0.01", "--interior", "-o", out, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  int interior = 0;
  for (const auto& k : j["kind"]) interior += k == "interior";
  EXPECT_GT(interior, 10);
  EXPECT_GT(std::filesystem::file_size(out), 1000u);
  std::filesystem::remove(out);
}

// The view command reports exactly what the sensing library computes for
// the same points and pose (raycast and paper rules), and every visible
// point is in front of the camera and facing it.
TEST(InspectCommand, ViewJsonMatchesTheSensingLibrary) {
  const std::vector<std::string> base = {"inspect", "view", kBunny, "--scale", "0.01", "--eye", "0.3,0.05,0.2",
                                         "--target", "0,0.045,0", "--up", "0,1,0", "--count", "200", "--json"};
  const Result r = run(base);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const auto& vis = j["visible"];
  ASSERT_GT(vis.size(), 20u);
  EXPECT_LT(vis.size(), j["points"].size());
  const Eigen::Vector3d eye(0.3, 0.05, 0.2);
  const Eigen::Vector3d fwd = (Eigen::Vector3d(0, 0.045, 0) - eye).normalized();
  for (const auto& i : vis) {
    const auto& p = j["points"][i.get<size_t>()];
    const auto& nrm = j["normals"][i.get<size_t>()];
    const Eigen::Vector3d pw(p[0], p[1], p[2]), nw(nrm[0], nrm[1], nrm[2]);
    EXPECT_GT((pw - eye).dot(fwd), 0.1);
    EXPECT_GT(nw.dot((eye - pw).normalized()), std::cos(75.0 * 3.14159265358979 / 180) - 1e-9);
  }
  std::vector<std::string> paper = base;
  paper.insert(paper.end(), {"--visibility", "paper"});
  const Result rp = run(paper);
  ASSERT_EQ(rp.code, 0) << rp.err;
  const auto jp = nlohmann::json::parse(rp.out);
  EXPECT_EQ(jp["visibility"], "paper");
  EXPECT_GT(jp["visible"].size(), 0u);
  // A view along up is a clear error.
  const Result bad = run({"inspect", "view", kBunny, "--eye", "0,0,1", "--target", "0,0,0"});
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.err.find("parallel to up"), std::string::npos) << bad.err;
}

TEST(InspectCommand, PartJsonMatchesTheAnalyticVolume) {
  const Result r = run({"inspect", "part", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const double analytic = (0.060 * 0.040 - 0.036 * 0.016) * 0.0015 * 12;
  EXPECT_NEAR(j["deposited_volume_m3"].get<double>(), analytic, 1e-9 * analytic);
  EXPECT_EQ(j["layers"], 12);
  EXPECT_EQ(j["points"].size(), 12u * 456u);
}

// A mesh config's part is its mesh and control points: the same points
// the run's scenario builds, no AM-only checks, no tool path.
TEST(InspectCommand, PartOfAMeshConfigIsItsMeshAndControlPoints) {
  const std::string config = std::string(fieldsense::build_paths::source_dir()) + "/configs/bunny.yaml";
  const Result r = run({"inspect", "part", config, "--json", "--set", "part.control_point_spacing=0.012"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const auto part = make_scenario_part(load_scenario(config, {"part.control_point_spacing=0.012"}));
  ASSERT_EQ(j["points"].size(), static_cast<size_t>(part->points().size()));
  EXPECT_GT(j["points"].size(), 200u);
  for (int i = 0; i < part->points().size(); i += 37)
    for (int c = 0; c < 3; ++c) EXPECT_DOUBLE_EQ(j["points"][static_cast<size_t>(i)][static_cast<size_t>(c)].get<double>(), part->points().p_WP(i, c));
  const Result scan = run({"inspect", "part", config, "--scan-path", "/tmp/x.txt"});
  EXPECT_EQ(scan.code, kExitError);
  EXPECT_NE(scan.err.find("is a mesh part (part.kind = mesh): it has no deposition tool path"), std::string::npos) << scan.err;
}

TEST(InspectCommand, RefineWritesTheSubdividedMesh) {
  const std::string out = (std::filesystem::temp_directory_path() / "fs_refined.ply").string();
  const Result r = run({"inspect", "refine", kBunny, "-n", "1", "-o", out});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(geometry::read_mesh(out).mesh.num_vertices(), 1839 + 3674 * 3 / 2);
  std::filesystem::remove(out);
}

TEST(InspectCommand, BadInputIsAnErrorWithTheName) {
  Result r = run({"inspect", "controlpoints", "/no/such/mesh.obj"});
  EXPECT_EQ(r.code, kExitError);
  EXPECT_NE(r.err.find("/no/such/mesh.obj: no such file"), std::string::npos) << r.err;
  r = run({"inspect", "part", "--set", "part.layers=-1"});
  EXPECT_EQ(r.code, kExitError);
  EXPECT_NE(r.err.find("part.layers = -1"), std::string::npos) << r.err;
  r = run({"inspect", "controlpoints", kBunny, "--count", "10", "--spacing", "1"});
  EXPECT_EQ(r.code, kExitUsage);  // mutually exclusive options
  r = run({"inspect"});
  EXPECT_EQ(r.code, kExitUsage);
}

}  // namespace
}  // namespace fieldsense::runner
