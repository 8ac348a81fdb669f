// References: the geometry library's own results (the CLI must report
// exactly them), the analytic ring-prism volume, and the exit-code contract.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "fieldsense/geometry/mesh_io.h"
#include "cli_runner.h"
#include "fieldsense/runner/cli.h"

namespace fieldsense::runner {
namespace {

using testing::run;
using Result = testing::CliResult;

const std::string kBunny = std::string(FIELDSENSE_SHARED_DATA_DIR) + "/bunny.obj";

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

TEST(InspectCommand, PartJsonMatchesTheAnalyticVolume) {
  const Result r = run({"inspect", "part", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const double analytic = (0.060 * 0.040 - 0.036 * 0.016) * 0.0015 * 12;
  EXPECT_NEAR(j["deposited_volume_m3"].get<double>(), analytic, 1e-9 * analytic);
  EXPECT_EQ(j["layers"], 12);
  EXPECT_EQ(j["points"].size(), 12u * 456u);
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
