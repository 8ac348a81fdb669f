// The run's consistency from its tables: NIS/dof and the readings within
// the gate, summed by hand here from a views.csv written for the test, and
// the warning they give (outliers, or an untrustworthy uncertainty).
#include "fieldsense/runner/experiment/run_statistics.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace fieldsense::runner {
namespace {

namespace fs = std::filesystem;

// Captures at t = 1, 2, 3 (the first before `after` = 1.5): NIS, its dof,
// the gated sum and the readings kept.
RunConsistency consistency_of(const std::string& rows, const std::string& metrics = "time_s,nees,nees_dof\n") {
  const fs::path dir = fs::temp_directory_path() / ("fieldsense_stats_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "views.csv") << "capture,time_s,nis,nis_dof,nis_gated,nis_gated_dof\n" << rows;
  std::ofstream(dir / "metrics.csv") << metrics;
  const RunConsistency c = run_consistency(dir.string(), 1.5);
  fs::remove_all(dir);
  return c;
}

TEST(RunStatistics, GatedSquaresAreSummedOverTheReadingsKept) {
  const RunConsistency c = consistency_of("1,1,999,10,999,10\n2,2,900,100,97,96\n3,3,1100,100,99,98\n");
  EXPECT_EQ(c.nis_captures, 2);
  EXPECT_DOUBLE_EQ(c.nis_per_dof, 2000.0 / 200);
  EXPECT_DOUBLE_EQ(c.nis_gated_per_dof, 196.0 / 194);
  EXPECT_DOUBLE_EQ(c.beyond_gate, 1 - 194.0 / 200);
  // NIS off through the 3 % beyond the gate, within it consistent: named as outliers.
  const std::string w = consistency_warning(c);
  EXPECT_NE(w.find("the innovations hold outliers: NIS/dof 10.00 over 2 captures"), std::string::npos) << w;
  EXPECT_NE(w.find("3.0 % of the readings beyond the gate"), std::string::npos) << w;
  EXPECT_NE(w.find("average 1.01"), std::string::npos) << w;
  EXPECT_EQ(w.find("not to be trusted"), std::string::npos) << w;
}

TEST(RunStatistics, OffWithinTheGateTooIsOverconfidence) {
  const RunConsistency c = consistency_of("2,2,900,100,300,96\n3,3,1100,100,290,98\n");
  EXPECT_DOUBLE_EQ(c.nis_gated_per_dof, 590.0 / 194);
  const std::string w = consistency_warning(c);
  EXPECT_NE(w.find("the belief is overconfident: its innovations' NIS/dof is 10.00"), std::string::npos) << w;
  // Within the gate fine, but the truth says otherwise: the NEES decides.
  const RunConsistency d = consistency_of("2,2,900,100,97,96\n3,3,1100,100,99,98\n", "time_s,nees,nees_dof\n2,500,100\n3,520,100\n");
  EXPECT_DOUBLE_EQ(d.nees_per_dof, 5.1);
  EXPECT_NE(consistency_warning(d).find("the belief is overconfident"), std::string::npos) << consistency_warning(d);
  // Older tables without the gated columns: as before.
  const fs::path dir = fs::temp_directory_path() / ("fieldsense_stats_old_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "views.csv") << "capture,time_s,nis,nis_dof\n2,2,900,100\n";
  std::ofstream(dir / "metrics.csv") << "time_s,nees,nees_dof\n";
  const RunConsistency old = run_consistency(dir.string(), 1.5);
  fs::remove_all(dir);
  EXPECT_TRUE(std::isnan(old.nis_gated_per_dof));
  EXPECT_TRUE(std::isnan(old.beyond_gate));
  EXPECT_NE(consistency_warning(old).find("not to be trusted"), std::string::npos);
}

}  // namespace
}  // namespace fieldsense::runner
