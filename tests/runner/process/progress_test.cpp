// The ground truth's work measure against hand-computed integrals.
#include "fieldsense/runner/process/progress.h"
#include "fieldsense/runner/process/voxel_simulator.h"

#include <gtest/gtest.h>

namespace fieldsense::runner::process {
namespace {

TEST(SimulationWork, NodeSecondsAreTheMaterialPresentOverTime) {
  // Two nodes from the start, one born at 2 s, one at 6 s; until 10 s:
  // 2·10 + 8 + 4 = 32 node-s.
  const SimulationWork w({0.0, -1.0, 2.0, 6.0});
  EXPECT_DOUBLE_EQ(w.node_seconds(0, 10), 32.0);
  EXPECT_DOUBLE_EQ(w.node_seconds(0, 2), 4.0);
  EXPECT_DOUBLE_EQ(w.node_seconds(2, 6), 12.0);  // 3 nodes × 4 s
  EXPECT_DOUBLE_EQ(w.fraction(0, 6, 10), 16.0 / 32.0);
  EXPECT_DOUBLE_EQ(w.fraction(2, 6, 10), 12.0 / 28.0);
  EXPECT_DOUBLE_EQ(w.fraction(0, 0, 0), 1.0);  // no work
  // Half the simulated time is far less than half the work: the time left
  // comes from the work (13 of 32 node-s by 5 s: 60 s · 19/13 ≈ 88 s).
  const std::string p = w.progress(0, 5, 10, 60.0);
  EXPECT_NE(p.find("5.0 / 10.0 s simulated (41 % of the work), wall 60 s, about 88 s left"), std::string::npos) << p;
  // The up-front range: 32 node-s at the built parts' 2,300–7,000 per s.
  EXPECT_NE(w.estimate(0, 10).find("32 node-s of work: 0 s to 0 s"), std::string::npos) << w.estimate(0, 10);
  EXPECT_EQ(format_duration(90), "90 s");
  EXPECT_EQ(format_duration(600), "10.0 min");
  EXPECT_EQ(format_duration(3.0 * 3600), "3.0 h");
}

}  // namespace
}  // namespace fieldsense::runner::process

namespace fieldsense::runner::process {
namespace {

// The energy balance is relative to the largest of input, loss and
// storage: a run without a source (input 0) reports a finite number.
TEST(ProcessSummary, EnergyBalanceIsRelativeToTheLargestTerm) {
  ProcessSummary s;
  EXPECT_EQ(s.balance_error(), 0.0);  // nothing happened
  s.energy_in = 0, s.energy_lost = 50, s.energy_stored = -49;  // a hot block cooling, no source
  EXPECT_DOUBLE_EQ(s.balance_error(), (0 - 50 + 49) / 50.0);
  s.energy_in = 100, s.energy_lost = 10, s.energy_stored = 89;
  EXPECT_DOUBLE_EQ(s.balance_error(), 1.0 / 100.0);
}

}  // namespace
}  // namespace fieldsense::runner::process
