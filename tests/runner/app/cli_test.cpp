// Reference: the exit-code contract in fieldsense/runner/cli.h.
#include "cli_runner.h"
#include "fieldsense/runner/cli.h"

#include <gtest/gtest.h>

#include <sstream>

namespace fieldsense::runner {
namespace {

using testing::run;
using Result = testing::CliResult;

TEST(Cli, VersionNamesBlasAndThreads) {
  const Result r = run({"--version"});
  EXPECT_EQ(r.code, kExitOk);
  EXPECT_NE(r.out.find("fieldsense " FIELDSENSE_EXPECTED_VERSION), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("BLAS: OpenBLAS"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("OpenMP:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("commit "), std::string::npos) << r.out;
}

TEST(Cli, HelpExitsZero) {
  const Result r = run({"--help"});
  EXPECT_EQ(r.code, kExitOk);
  EXPECT_NE(r.out.find("--version"), std::string::npos);
}

TEST(Cli, UnknownSubcommandIsUsageError) {
  const Result r = run({"frobnicate"});
  EXPECT_EQ(r.code, kExitUsage);
  EXPECT_NE(r.err.find("frobnicate"), std::string::npos) << r.err;
}

TEST(Cli, UnknownOptionIsUsageError) {
  const Result r = run({"--frobnicate"});
  EXPECT_EQ(r.code, kExitUsage);
  EXPECT_NE(r.err.find("--frobnicate"), std::string::npos) << r.err;
}

TEST(Cli, RunResumeNamesWhatIsWrong) {
  // Not a run directory.
  Result r = run({"run", "--resume", "/nonexistent/fieldsense-run"});
  EXPECT_EQ(r.code, kExitError);
  EXPECT_NE(r.err.find("/nonexistent/fieldsense-run"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("config.yaml"), std::string::npos) << r.err;
  // The run's own config is used: a CONFIG or --set beside --resume is refused.
  r = run({"run", "--resume", "/tmp", "--set", "run.seed=2"});
  EXPECT_EQ(r.code, kExitError);
  EXPECT_NE(r.err.find("not allowed"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace fieldsense::runner
