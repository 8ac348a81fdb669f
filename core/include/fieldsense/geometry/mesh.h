// Triangle meshes: the surface of the object whose temperature we estimate.
// Vertices in metres (world frame W); faces are counter-clockwise seen from outside.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace fieldsense::geometry {

using Vertices = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using Faces = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct TriangleMesh {
  Vertices V;  ///< p_WV of every vertex, m
  Faces F;     ///< vertex indices, counter-clockwise seen from outside

  int num_vertices() const { return static_cast<int>(V.rows()); }
  int num_faces() const { return static_cast<int>(F.rows()); }
};

/// Edge-based topology facts of a mesh.
struct MeshTopology {
  int64_t boundary_edges = 0;       ///< edges with exactly one incident face
  int64_t non_manifold_edges = 0;   ///< edges with more than two incident faces
  int64_t inconsistent_edges = 0;   ///< edges traversed twice in the same direction
  int64_t isolated_vertices = 0;    ///< vertices referenced by no face
  /// Watertight, two-manifold and consistently oriented: what inside tests,
  /// volumes and interior points need.
  bool closed() const { return boundary_edges == 0 && non_manifold_edges == 0 && inconsistent_edges == 0; }
};

MeshTopology analyze_topology(const TriangleMesh& mesh);

/// Throws InputError naming `what` (e.g. the file) unless the mesh is closed.
void require_closed(const TriangleMesh& mesh, const std::string& what, const std::string& operation);

Eigen::AlignedBox3d bounding_box(const TriangleMesh& mesh);
/// Face areas (m²).
Eigen::VectorXd face_areas(const TriangleMesh& mesh);
/// Barycentric vertex areas: one third of the area of each incident face (m²).
Eigen::VectorXd vertex_areas(const TriangleMesh& mesh);
/// Area-weighted unit vertex normals (zero for isolated vertices).
Vertices vertex_normals(const TriangleMesh& mesh);
/// Enclosed volume by the divergence theorem (m³); meaningful for closed meshes.
double signed_volume(const TriangleMesh& mesh);
/// Total surface area (m²).
double surface_area(const TriangleMesh& mesh);

/// Drops faces of zero area (repeated vertex or collinear, relative
/// tolerance `rel_tol` on the squared area against the squared longest
/// edge). Returns how many were dropped.
int64_t drop_degenerate_faces(TriangleMesh& mesh, double rel_tol = 1e-14);

}  // namespace fieldsense::geometry
