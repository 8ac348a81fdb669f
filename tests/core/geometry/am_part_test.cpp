// References: the analytic ring-prism volume (outer − pocket footprint ×
// height, plus the ribs' bead × pocket width), the default part's layout
// (3 beads × 12 layers, a 36 × 16 mm pocket), lattice counts and
// hand-picked lattice points with known flags, and an exact write/read
// round trip of the scan path.
#include "fieldsense/geometry/am_part.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "fieldsense/error.h"
#include "fieldsense/geometry/inside.h"

namespace fieldsense::geometry {
namespace {

const AmPart& part() {
  static const AmPart p = make_am_part(AmPartOptions{});
  return p;
}

int find_point(const AmPart& p, double x_mm, double y_mm, int layer) {
  for (int i = 0; i < p.points.size(); ++i)
    if (p.layer[static_cast<size_t>(i)] == layer && std::abs(p.points.p_WP(i, 0) - x_mm * 1e-3) < 1e-9 &&
        std::abs(p.points.p_WP(i, 1) - y_mm * 1e-3) < 1e-9)
      return i;
  return -1;
}

TEST(AmPart, DefaultLayoutAndPathCounts) {
  const AmPart& p = part();
  EXPECT_NEAR(p.options.pocket_length(), 0.036, 1e-15);
  EXPECT_NEAR(p.options.pocket_width(), 0.016, 1e-15);
  EXPECT_EQ(p.path.num_layers(), 12);
  std::map<int, std::set<int>> beads;
  int depositing = 0;
  for (const auto& s : p.path.segments)
    if (s.depositing()) {
      beads[s.layer].insert(s.bead);
      ++depositing;
    }
  EXPECT_EQ(depositing, 12 * 3 * 4);
  for (const auto& [l, b] : beads) EXPECT_EQ(b.size(), 3u) << "layer " << l;
  // Path length of the centre lines: 2·(56+36) + 2·(48+28) + 2·(40+20) mm per layer.
  const double per_layer = 2e-3 * ((56 + 36) + (48 + 28) + (40 + 20));
  double deposited_time = 0;
  for (const auto& s : p.path.segments)
    if (s.depositing()) deposited_time += s.t_end - s.t_start;
  EXPECT_NEAR(deposited_time, 12 * per_layer / 0.010, 1e-9);
  // 456 lattice points per layer (30 × 20 grid minus an 18 × 8 pocket).
  EXPECT_EQ(p.points.size(), 12 * 456);
  for (int l = 0; l < 12; ++l) EXPECT_EQ(std::count(p.layer.begin(), p.layer.end(), l), 456);
}

TEST(AmPart, DepositedVolumeEqualsRingPrism) {
  const AmPart& p = part();
  const double analytic = (0.060 * 0.040 - 0.036 * 0.016) * 0.0015 * 12;
  EXPECT_NEAR(p.final_volume(), analytic, 1e-9 * analytic);
  EXPECT_NEAR(p.deposited_volume(p.path.end_time()), analytic, 1e-9 * analytic);
  const TriangleMesh m = p.deposited_mesh(p.path.end_time(), false);
  EXPECT_TRUE(analyze_topology(m).closed());
  EXPECT_NEAR(signed_volume(m), analytic, 1e-9 * analytic);
  // Mid-bead: volume = deposited length × bead width × layer height.
  const PathSegment& s = p.path.segments[5];
  ASSERT_TRUE(s.depositing());
  const double t = 0.5 * (s.t_start + s.t_end);
  double length = 0;
  for (const auto& q : p.path.segments)
    if (q.depositing() && q.t_start < t) length += (std::min(t, q.t_end) - q.t_start) * 0.010;
  EXPECT_NEAR(p.deposited_volume(t), length * 0.004 * 0.0015, 1e-9 * length * 0.004 * 0.0015);
  const TriangleMesh mt = p.deposited_mesh(t, true);
  EXPECT_TRUE(analyze_topology(mt).closed());
  EXPECT_NEAR(signed_volume(mt), p.deposited_volume(t) + 0.1 * 0.08 * 0.01, 1e-12);
}

TEST(AmPart, EveryPointIsDepositedInsideTheFinalSolid) {
  const AmPart& p = part();
  const TriangleMesh m = p.deposited_mesh(p.path.end_time(), false);
  const std::vector<char> in = InsideTester(m).inside(p.points.p_WP);
  for (int i = 0; i < p.points.size(); ++i) {
    EXPECT_TRUE(in[static_cast<size_t>(i)]) << i;
    // Just before its deposition time the point is outside the deposit;
    // just after, inside.
    const double td = p.deposition_time[static_cast<size_t>(i)];
    if (i % 97 == 0) {
      const TriangleMesh before = p.deposited_mesh(td - 1e-6, false), after = p.deposited_mesh(td + 0.05, false);
      if (before.num_faces() > 0) {
        EXPECT_FALSE(InsideTester(before).inside(Eigen::Vector3d(p.points.p_WP.row(i)))) << i;
      }
      EXPECT_TRUE(InsideTester(after).inside(Eigen::Vector3d(p.points.p_WP.row(i)))) << i;
    }
  }
}

TEST(AmPart, ExteriorFlagsOnHandPickedPoints) {
  const AmPart& p = part();
  const int outer = find_point(p, -29, 5, 3);   // outer wall (x = −30 mm side)
  const int pocket = find_point(p, -19, 5, 3);  // pocket wall (x = −18 mm side)
  const int middle = find_point(p, -23, 5, 3);  // inside the wall: 7 mm from the outer face, 5 mm from the pocket
  ASSERT_GE(outer, 0);
  ASSERT_GE(pocket, 0);
  ASSERT_GE(middle, 0);
  EXPECT_EQ(p.bead[static_cast<size_t>(outer)], 0);
  EXPECT_EQ(p.bead[static_cast<size_t>(pocket)], 2);
  EXPECT_EQ(p.bead[static_cast<size_t>(middle)], 1);
  EXPECT_TRUE(p.wall[static_cast<size_t>(outer)]);
  EXPECT_TRUE(p.wall[static_cast<size_t>(pocket)]);
  EXPECT_FALSE(p.wall[static_cast<size_t>(middle)]);
  EXPECT_DOUBLE_EQ(p.points.normal(outer, 0), -1.0);
  EXPECT_DOUBLE_EQ(p.points.normal(pocket, 0), 1.0);
  const int above = p.above[static_cast<size_t>(middle)];
  ASSERT_GE(above, 0);
  EXPECT_EQ(p.layer[static_cast<size_t>(above)], 4);
  const double t_above = p.deposition_time[static_cast<size_t>(above)];
  EXPECT_TRUE(p.exterior(middle, t_above - 1e-6));  // top of the newest layer
  EXPECT_FALSE(p.exterior(middle, t_above + 1e-6));  // covered
  EXPECT_TRUE(p.exterior(outer, p.path.end_time()));  // walls stay exposed
  EXPECT_FALSE(p.exterior(outer, p.deposition_time[static_cast<size_t>(outer)] - 1e-6));  // not laid yet
  // The last layer's points are on top at the end.
  const int top = find_point(p, -23, 5, 11);
  EXPECT_TRUE(p.exterior(top, p.path.end_time()));
  EXPECT_EQ(p.above[static_cast<size_t>(top)], -1);
}

TEST(AmPart, ScanPathWrittenAndReadBackIsIdentical) {
  const AmPart& p = part();
  const std::string f = (std::filesystem::temp_directory_path() / "fs_scan_path.txt").string();
  write_scan_path(f, p.rows, "default part");
  const std::vector<ScanRow> rows = read_scan_path(f);
  EXPECT_EQ(rows, p.rows);
  const ToolPath back = tool_path_from_rows(rows);
  EXPECT_EQ(back.segments, p.path.segments);
  std::ofstream(f) << "Mode X Y Z Power tParam\n1 0 0 0 0 0\n0 1 0 0 1500\n";
  try {
    read_scan_path(f);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("line 3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("expected 6 columns"), std::string::npos) << e.what();
  }
  std::filesystem::remove(f);
}

TEST(AmPart, InvalidOptionsNameTheKey) {
  AmPartOptions o;
  o.bead_width = -1;
  try {
    make_am_part(o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("part.bead_width = -1"), std::string::npos) << e.what();
  }
  o = AmPartOptions{};
  o.beads_per_layer = 6;  // 2·6·4 mm = 48 mm > 40 mm
  EXPECT_THROW(make_am_part(o), InputError);
  o = AmPartOptions{};
  o.control_point_spacing = 0.005;
  EXPECT_THROW(make_am_part(o), InputError);
  o = AmPartOptions{};
  o.ribs = 9;  // 9 · 4 mm = 36 mm: no gap left in the 36 mm pocket
  try {
    make_am_part(o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("part.ribs = 9"), std::string::npos) << e.what();
  }
}

// A 40 × 30 mm single-bead ring with one rib across its 32 × 22 mm pocket:
// the rib is the bead at x ∈ [−2, 2] mm, y ∈ [−11, 11] mm, laid after the loop.
TEST(AmPart, ARibCrossesThePocketAndMeetsTheLoop) {
  AmPartOptions o;
  o.outer_length = 0.040;
  o.outer_width = 0.030;
  o.beads_per_layer = 1;
  o.ribs = 1;
  o.layers = 3;
  o.substrate_length = 0.070;
  o.substrate_width = 0.060;
  const AmPart p = make_am_part(o);
  EXPECT_NEAR(o.rib_x(0), 0.0, 1e-15);
  EXPECT_NEAR(o.rib_gap(), 0.014, 1e-15);
  const double analytic = (40 * 30 - 32 * 22 + 4 * 22) * 1e-6 * 0.0015 * 3;
  EXPECT_NEAR(p.final_volume(), analytic, 1e-9 * analytic);
  EXPECT_NEAR(p.deposited_volume(p.path.end_time()), analytic, 1e-9 * analytic);
  const TriangleMesh m = p.deposited_mesh(p.path.end_time(), false);
  EXPECT_TRUE(analyze_topology(m).closed());
  EXPECT_NEAR(signed_volume(m), analytic, 1e-9 * analytic);
  // Per layer: the loop's four sides then the rib, 22 mm long, as bead 1.
  int rib_segments = 0;
  for (const auto& s : p.path.segments)
    if (s.depositing() && s.bead == 1) {
      ++rib_segments;
      EXPECT_NEAR(s.p_start.x(), 0.0, 1e-15);
      EXPECT_NEAR((s.p_end - s.p_start).norm(), 0.022, 1e-12);  // the pocket's width
    }
  EXPECT_EQ(rib_segments, 3);
  // Lattice 20 × 15 per layer: 124 ring points (the 16 × 11 pocket cut out)
  // and 2 × 11 rib points.
  EXPECT_EQ(p.points.size(), 3 * (124 + 22));
  const int right = find_point(p, 1, 0, 1), left = find_point(p, -1, 0, 1), end = find_point(p, 1, 10, 1);
  ASSERT_GE(right, 0);
  ASSERT_GE(left, 0);
  ASSERT_GE(end, 0);
  EXPECT_EQ(p.bead[static_cast<size_t>(right)], 1);
  EXPECT_TRUE(p.wall[static_cast<size_t>(right)]);
  EXPECT_DOUBLE_EQ(p.points.normal(right, 0), 1.0);
  EXPECT_DOUBLE_EQ(p.points.normal(left, 0), -1.0);
  EXPECT_EQ(find_point(p, 3, 0, 1), -1);  // the pocket's free space
  // The rib's end touches the loop (its +y neighbour is loop point (1, 12)).
  EXPECT_EQ(p.bead[static_cast<size_t>(find_point(p, 1, 12, 1))], 0);
  // Laid after the loop, in order along the rib.
  const double loop_done = p.deposition_time[static_cast<size_t>(find_point(p, -19, 0, 1))];
  EXPECT_GT(p.deposition_time[static_cast<size_t>(right)], loop_done);
  EXPECT_GT(p.deposition_time[static_cast<size_t>(end)], p.deposition_time[static_cast<size_t>(right)]);
  // Every point lies in the final solid.
  const std::vector<char> in = InsideTester(m).inside(p.points.p_WP);
  EXPECT_EQ(std::count(in.begin(), in.end(), 1), p.points.size());
}

}  // namespace
}  // namespace fieldsense::geometry
