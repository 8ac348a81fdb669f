// A part given as a closed surface mesh (e.g. the Stanford bunny), with the
// control points and the finite-volume weights the estimator's heat model
// needs (docs/geometry.md, "Mesh parts"):
//   * surface points: the paper's bounding-box selection (§III-A) on the
//     mesh's vertices, each the centre of a skin of its surface region's
//     area and half a lattice cell thick;
//   * interior points: a cubic lattice inside the mesh, at least half a cell
//     from the surface (so the skin and the cells do not overlap);
//   * links: lattice points to their 6 axis neighbours (face s², distance s),
//     surface points to their surface-graph neighbours through the skin
//     (thickness s/2), and each surface point to its nearest interior points
//     through its region's area, split by inverse distance.
// Conductance of a link: G = k · factor (factor in m).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "fieldsense/geometry/control_points.h"
#include "fieldsense/geometry/mesh.h"
#include "fieldsense/geometry/neighbour_graph.h"

namespace fieldsense::geometry {

struct MeshPartOptions {
  double spacing = 0.005;       ///< m: the interior lattice's spacing and the surface selection's grid
  double merge_fraction = 0.8;  ///< the bounding-box selection's merge radius, in spacings (control_points.h)
  int surface_links = 4;        ///< interior points each surface point couples to (nearest)
  void validate() const;        ///< "part.spacing = 0: must be > 0"
};

struct MeshPart {
  TriangleMesh mesh;
  ControlPointSet points;  ///< surface points first (kSurface, on mesh vertices), then interior (kInterior)
  int num_surface = 0;
  double spacing = 0;            ///< m
  Eigen::VectorXd volume;        ///< m³ per point (skin: area · s/2; lattice: s³)
  Eigen::VectorXd area;          ///< m² exposed to the surroundings (surface points; 0 inside)
  std::vector<GraphEdge> links;  ///< i < j, each pair once; G = k · factor
  int size() const { return points.size(); }
};

/// Builds the control points and links of a closed mesh; throws InputError
/// for open meshes or a spacing that leaves no interior point.
MeshPart make_mesh_part(const TriangleMesh& mesh, const MeshPartOptions& options);

}  // namespace fieldsense::geometry
