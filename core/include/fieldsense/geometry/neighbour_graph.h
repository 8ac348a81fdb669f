// The neighbourhood graph over control points, with the geometric weights a
// finite-volume heat operator needs (docs/geometry.md): per point a measure
// (area of its surface region or volume of its cell), per edge a length and
// a conductance factor such that the heat flow is G_ij = k · factor_ij
// (volumetric) or k · thickness · factor_ij (surface sheets).
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <array>
#include <vector>

#include "fieldsense/geometry/control_points.h"
#include "fieldsense/geometry/mesh.h"

namespace fieldsense::geometry {

struct GraphEdge {
  int i = 0, j = 0;        ///< i < j
  double length = 0;       ///< |p_i − p_j|, m
  double factor = 0;       ///< shared face area / length (m), or shared boundary length / length (1)
};

struct NeighbourGraph {
  enum class Kind { kSurface, kVolume };
  Kind kind = Kind::kVolume;
  std::vector<GraphEdge> edges;  ///< sorted by (i, j), each pair once
  Eigen::VectorXd measure;       ///< area (m², surface) or volume (m³, volume) per point
  int num_points() const { return static_cast<int>(measure.size()); }
};

/// Surface graph over the surface control points of `points` (each on a
/// mesh vertex): regions grow from the points along mesh edges, each vertex
/// going to the closest point (Euclidean) whose region reaches it — Voronoi
/// cells on the surface that stay connected through the mesh, so neighbours
/// never connect through thin gaps. Two points are neighbours when their
/// regions share a boundary. measure = region area (barycentric vertex
/// areas); factor = (integrated boundary normal · unit direction) / distance,
/// the two-point flux approximation (docs/geometry.md).
/// Points that are not surface points get no edges and measure 0.
NeighbourGraph surface_graph(const TriangleMesh& mesh, const ControlPointSet& points);

/// Volumetric graph of points on a rectilinear lattice: integer lattice
/// coordinates per point and the lattice spacing per axis. Neighbours are
/// the 6 axis neighbours; factor = (face area)/(spacing along the axis),
/// measure = cell volume. Throws InputError on duplicate lattice coordinates.
NeighbourGraph lattice_graph(const std::vector<std::array<int, 3>>& ijk, const Eigen::Vector3d& spacing);

/// Sparse symmetric graph Laplacian L with L_ij = −w_ij, L_ii = Σ_j w_ij,
/// w_ij = factor_ij (constants are in its null space).
Eigen::SparseMatrix<double> graph_laplacian(const NeighbourGraph& g);

}  // namespace fieldsense::geometry
