// Control points: the reduced point set whose temperatures form the state.
// The paper's selection (Sehr et al. §III-A: a uniform bounding-box grid,
// each sample mapped to its nearest mesh vertex) plus interior lattices,
// manual points and a quality report.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "fieldsense/geometry/mesh.h"

namespace fieldsense::geometry {

enum class PointKind { kSurface, kInterior };
const char* to_string(PointKind k);

struct ControlPointSet {
  Vertices p_WP;                   ///< positions, m
  std::vector<int> vertex_id;      ///< mesh vertex of a surface point, -1 otherwise
  Vertices normal;                 ///< area-weighted unit normal (zero for interior points)
  std::vector<PointKind> kind;
  std::vector<std::string> label;  ///< free label (manual points), empty otherwise

  int size() const { return static_cast<int>(p_WP.rows()); }
  /// Appends another set's points after this one's.
  void append(const ControlPointSet& other);
};

struct BoundingBoxSelectionOptions {
  /// Desired number of control points (> 0), or 0 to use `spacing`.
  int target_count = 0;
  /// Grid spacing of the bounding-box samples (m, > 0), used when
  /// target_count is 0.
  double spacing = 0;
  /// Relative tolerance on the count when target_count is given.
  double count_tolerance = 0.10;
  /// Merge radius as a fraction of the grid spacing: a mapped vertex closer
  /// than this to an already selected one is a duplicate. 0 reproduces the
  /// paper exactly (only identical vertices merge); the default evens out
  /// the spacing where grid samples crowd onto neighbouring vertices
  /// (docs/geometry.md has the measurements).
  double merge_fraction = 0.8;
  /// At most this many grid evaluations while searching the spacing.
  int max_iterations = 40;
  void validate() const;
};

struct BoundingBoxSelectionSummary {
  int target_count_given = 0;
  double spacing_used = 0;   ///< grid spacing of the last evaluation, m
  int grid_samples = 0;      ///< bounding-box samples of that grid
  int iterations = 0;        ///< grid evaluations made
  int count = 0;             ///< control points selected
};

/// Sehr et al. §III-A: samples a uniform grid over the mesh's axis-aligned
/// bounding box, maps each sample to its nearest mesh vertex (k-d tree),
/// and keeps each vertex once, in increasing vertex order (deterministic).
/// With a target count, the grid spacing is searched (never truncated) until
/// the count lies within ±count_tolerance; throws InputError if it cannot.
ControlPointSet select_bounding_box(const TriangleMesh& mesh, const BoundingBoxSelectionOptions& options,
                                    BoundingBoxSelectionSummary* summary = nullptr);

/// A cubic lattice of spacing `spacing` clipped to the inside of a closed
/// mesh, dropping points closer than `min_surface_distance` to the surface
/// (default: half the spacing, so they do not duplicate surface points).
/// Refuses open meshes.
ControlPointSet interior_lattice(const TriangleMesh& mesh, double spacing, double min_surface_distance = -1);

/// Manually given points from a CSV file "x,y,z[,label]" in metres (a first
/// line that is not numeric is a header). A point within `tolerance` of the
/// surface becomes a surface point (on the nearest vertex's normal), one
/// inside a closed mesh an interior point; anything else is rejected with
/// the file, line and distance.
ControlPointSet read_manual_points(const std::string& csv_path, const TriangleMesh& mesh, double tolerance);

struct ControlPointQuality {
  int count = 0;
  double spacing_min = 0, spacing_median = 0, spacing_max = 0;  ///< nearest-neighbour distance, m
  double coverage = 0;  ///< largest distance from a mesh vertex to its nearest control point, m
};

/// Spacing statistics over all points; coverage over the mesh vertices and
/// the surface points.
ControlPointQuality quality(const ControlPointSet& points, const TriangleMesh& mesh);

}  // namespace fieldsense::geometry
