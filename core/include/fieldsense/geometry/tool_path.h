// The torch's tool path as timed segments, and the plain-text scan-path
// format AM simulators read ("segment" convention, docs/geometry.md):
// header lines, then rows `mode x y z power parameter`; mode 0 = line to
// (x, y, z) at speed = parameter, mode 1 = spot at (x, y, z) for a dwell of
// parameter seconds.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace fieldsense::geometry {

struct ScanRow {
  int mode = 0;                                ///< 0 line, 1 spot
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  ///< target point, m
  double power = 0;                            ///< W (0: travel or pause)
  double parameter = 0;                        ///< speed (m/s) for mode 0, dwell (s) for mode 1
  bool operator==(const ScanRow&) const = default;
};

struct PathSegment {
  Eigen::Vector3d p_start = Eigen::Vector3d::Zero(), p_end = Eigen::Vector3d::Zero();  ///< m
  double t_start = 0, t_end = 0;  ///< s
  double power = 0;               ///< W
  int layer = -1;                 ///< layer index of a depositing segment, -1 otherwise
  int bead = -1;                  ///< bead index within its layer, -1 otherwise
  bool depositing() const { return power > 0; }
  bool operator==(const PathSegment&) const = default;
};

struct ToolPath {
  std::vector<PathSegment> segments;
  double end_time() const { return segments.empty() ? 0.0 : segments.back().t_end; }
  /// Index of the segment active at time t (the last one for t ≥ end).
  int segment_at(double t) const;
  /// Torch position at time t (clamped to the path's ends).
  Eigen::Vector3d position(double t) const;
  int num_layers() const;
};

/// Timed segments from scan rows: the first row must be a spot (it places
/// the torch); times accumulate from 0. A depositing row's layer is the
/// rank of its z among the depositing z levels, its bead the count of
/// depositing runs before it in that layer. Throws InputError on a bad row.
ToolPath tool_path_from_rows(const std::vector<ScanRow>& rows);

struct TriangleMesh;
/// A spot moving over the top of a mesh part: along x through the middle
/// of its bounding box (y of the centre), from 2h inside its x range to 2h
/// before its end, one path point every `h` on the surface seen from
/// straight above; off to the first point, at `power` W and `speed` m/s
/// over the rest, then resting off until `duration` s (the path ends at
/// max(duration, its travel time)). What the ground truth of a mesh part
/// heats and its model follows. Throws InputError naming the value when h,
/// duration or speed is not > 0, or when fewer than two points hit the surface.
ToolPath mesh_spot_path(const TriangleMesh& mesh, double h, double duration, double power, double speed);

/// Writes rows with round-trip precision (%.17g) after `#` comment lines.
void write_scan_path(const std::string& file, const std::vector<ScanRow>& rows, const std::string& comment = "");
/// Reads a scan-path file; errors name the file and line.
std::vector<ScanRow> read_scan_path(const std::string& file);

}  // namespace fieldsense::geometry
