// The reference AM part of Sehr et al. §IV: a rectangular part with a
// concentric rectangular pocket, built by concentric beads per layer on a
// substrate plate, optionally with straight ribs across the pocket. Its tool path, deposited geometry at any time, and its
// volumetric control points with deposition times and exterior flags.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "fieldsense/geometry/control_points.h"
#include "fieldsense/geometry/mesh.h"
#include "fieldsense/geometry/neighbour_graph.h"
#include "fieldsense/geometry/tool_path.h"
#include "fieldsense/options.h"

namespace fieldsense::geometry {

/// All lengths in m, times in s. The part's footprint is centred on the
/// world origin with the substrate's top face at z = 0.
struct AmPartOptions {
  double outer_length = 0.060;     ///< footprint along x, m
  double outer_width = 0.040;      ///< footprint along y, m
  double bead_width = 0.004;       ///< m
  int beads_per_layer = 3;         ///< concentric loops, outermost first
  int ribs = 0;                    ///< straight beads across the pocket along y, evenly spaced in x, laid after the loops
  double layer_height = 0.0015;    ///< m
  int layers = 12;
  double torch_speed = 0.010;      ///< m/s, depositing and travel moves alike
  double dwell_between_layers = 0.0;  ///< s, torch pause before each new layer
  double power = 1500.0;           ///< W written in the scan path's power column
  double substrate_length = 0.100;    ///< m
  double substrate_width = 0.080;     ///< m
  double substrate_thickness = 0.010; ///< m
  double control_point_spacing = 0.002;  ///< in-plane lattice spacing, m (≤ bead_width); one level per layer
  /// The config keys under part, with their ranges.
  template <typename V, typename O>
  static void fields(V& v, O& o) {
    v.field("outer_length", o.outer_length, 0.0, kInf, true);
    v.field("outer_width", o.outer_width, 0.0, kInf, true);
    v.field("bead_width", o.bead_width, 0.0, kInf, true);
    v.field("beads_per_layer", o.beads_per_layer, 1, 100);
    v.field("ribs", o.ribs, 0, 100);
    v.field("layer_height", o.layer_height, 0.0, kInf, true);
    v.field("layers", o.layers, 1, 10000);
    v.field("torch_speed", o.torch_speed, 0.0, kInf, true);
    v.field("dwell_between_layers", o.dwell_between_layers, 0.0, kInf);
    v.field("power", o.power, 0.0, 1e6, true);  // W; beyond a MW the simulator's steps collapse
    v.field("substrate_length", o.substrate_length, 0.0, kInf, true);
    v.field("substrate_width", o.substrate_width, 0.0, kInf, true);
    v.field("substrate_thickness", o.substrate_thickness, 0.0, kInf, true);
    v.field("control_point_spacing", o.control_point_spacing, 0.0, kInf, true);
  }
  /// The keys' ranges ("part.<key> = value: must be ..."), then the
  /// cross-field rules (a pocket left, room for the ribs, the lattice's
  /// size, the plate under it).
  void validate() const;
  double pocket_length() const { return outer_length - 2 * beads_per_layer * bead_width; }
  double pocket_width() const { return outer_width - 2 * beads_per_layer * bead_width; }
  /// The pocket's free width between two ribs (or a rib and the pocket wall) along x.
  double rib_gap() const { return (pocket_length() - ribs * bead_width) / (ribs + 1); }
  /// Centre line of rib k (0 ≤ k < ribs) at x, m.
  double rib_x(int k) const;
  /// The bead whose cross-section holds (x, y): a loop 0 … beads−1 by its
  /// inset, rib k as beads + k, −1 in the pocket's free space or outside.
  int bead_at(double x, double y) const;
};

struct AmPart {
  AmPartOptions options;
  std::vector<ScanRow> rows;  ///< the scan path as written to file
  ToolPath path;              ///< tool_path_from_rows(rows)

  /// Volumetric control points: a rectilinear lattice (spacing ≈
  /// control_point_spacing in x and y, one level per layer at mid-height)
  /// clipped to the ring. p_WP, kind = kInterior, normal = outward lateral
  /// normal for wall points, +z otherwise.
  ControlPointSet points;
  std::vector<std::array<int, 3>> ijk;   ///< lattice coordinates (i, j, layer)
  Eigen::Vector3d lattice_spacing;       ///< m
  std::vector<int> layer, bead;          ///< per point
  std::vector<double> deposition_time;   ///< when the torch's deposit first covers the point, s
  std::vector<char> wall;                ///< on the outer or the pocket wall (laterally exposed)
  std::vector<int> above;                ///< index of the point directly above, -1 if none

  /// When the torch's deposit first covers the point p_WP (m): its layer
  /// from z, its bead from the inset; +inf outside the part.
  double deposition_time_at(const Eigen::Vector3d& p_WP) const;
  /// Deposited at time t (deposition_time ≤ t).
  bool deposited(int p, double t) const { return deposition_time[static_cast<size_t>(p)] <= t; }
  /// On an exposed face at time t: outer or pocket wall, or the top of the
  /// material (nothing deposited directly above yet); false before the point is deposited.
  bool exterior(int p, double t) const;

  /// Deposited material at time t as axis-aligned boxes (min, max): whole
  /// segments behind the torch plus the current segment's part.
  std::vector<Eigen::AlignedBox3d> deposited_boxes(double t) const;
  double deposited_volume(double t) const;
  /// Closed surface mesh of the deposited material at time t (union of the
  /// boxes), optionally with the substrate plate; faces outward.
  TriangleMesh deposited_mesh(double t, bool include_substrate = true) const;
  /// Volume of the finished part (ring prism plus ribs), analytic.
  double final_volume() const;
  /// Lattice neighbourhood graph over all points.
  NeighbourGraph graph() const { return lattice_graph(ijk, lattice_spacing); }
};

AmPart make_am_part(const AmPartOptions& options);

/// Closed surface of a union of axis-aligned boxes, extracted on the
/// rectilinear grid of all box faces (shared faces vanish, outward normals).
TriangleMesh union_of_boxes_mesh(const std::vector<Eigen::AlignedBox3d>& boxes);

}  // namespace fieldsense::geometry
