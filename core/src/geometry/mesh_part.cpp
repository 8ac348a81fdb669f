#include "fieldsense/geometry/mesh_part.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "fieldsense/error.h"
#include "fieldsense/geometry/point_index.h"

namespace fieldsense::geometry {

void MeshPartOptions::validate() const {
  if (!(std::isfinite(spacing) && spacing > 0))
    throw InputError("part.spacing = " + std::to_string(spacing) + ": must be finite and > 0 (m)");
  if (!(merge_fraction >= 0 && merge_fraction < 1))
    throw InputError("part.merge_fraction = " + std::to_string(merge_fraction) + ": must be in [0, 1)");
  if (surface_links < 1 || surface_links > 26)
    throw InputError("part.surface_links = " + std::to_string(surface_links) + ": must be in 1…26");
}

MeshPart make_mesh_part(const TriangleMesh& mesh, const MeshPartOptions& options) {
  options.validate();
  require_closed(mesh, "mesh part", "building control points");
  const double s = options.spacing;
  MeshPart part;
  part.mesh = mesh;
  part.spacing = s;
  BoundingBoxSelectionOptions so;
  so.spacing = s;
  so.merge_fraction = options.merge_fraction;
  part.points = select_bounding_box(mesh, so);
  part.num_surface = part.points.size();
  const ControlPointSet interior = interior_lattice(mesh, s);
  if (interior.size() == 0)
    throw InputError("part.spacing = " + std::to_string(s) +
                     " m: no interior lattice point lies half a cell inside the mesh; use a smaller spacing");
  part.points.append(interior);
  const int ns = part.num_surface, n = part.size();

  // Surface skin: regions and their neighbours on the surface.
  const NeighbourGraph surf = surface_graph(mesh, part.points);
  part.volume = Eigen::VectorXd::Zero(n);
  part.area = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < ns; ++i) {
    part.area[i] = surf.measure[i];
    part.volume[i] = surf.measure[i] * 0.5 * s;
  }
  std::map<std::pair<int, int>, double> factor;
  for (const GraphEdge& e : surf.edges) factor[{e.i, e.j}] += 0.5 * s * e.factor;

  // Interior lattice: 6 axis neighbours.
  std::vector<std::array<int, 3>> ijk(static_cast<size_t>(n - ns));
  const Eigen::Vector3d p0 = interior.p_WP.row(0).transpose();
  for (int k = 0; k < n - ns; ++k) {
    const Eigen::Vector3d d = (interior.p_WP.row(k).transpose() - p0) / s;
    ijk[static_cast<size_t>(k)] = {static_cast<int>(std::lround(d.x())), static_cast<int>(std::lround(d.y())),
                                   static_cast<int>(std::lround(d.z()))};
  }
  const NeighbourGraph lat = lattice_graph(ijk, Eigen::Vector3d::Constant(s));
  for (int k = 0; k < n - ns; ++k) part.volume[ns + k] = lat.measure[k];
  for (const GraphEdge& e : lat.edges) factor[{ns + e.i, ns + e.j}] += e.factor;

  // Skin to interior: the region's area, split over the nearest interior
  // points by inverse distance, over the distance to each.
  const PointIndex index(interior.p_WP);
  const int m = std::min(options.surface_links, n - ns);
  for (int i = 0; i < ns; ++i) {
    std::vector<double> d2;
    const std::vector<int> nb = index.knn(part.points.p_WP.row(i).transpose(), m, &d2);
    double wsum = 0;
    for (size_t a = 0; a < nb.size(); ++a) wsum += 1.0 / std::sqrt(std::max(d2[a], 1e-18));
    for (size_t a = 0; a < nb.size(); ++a) {
      const double d = std::sqrt(std::max(d2[a], 1e-18));
      factor[{i, ns + nb[a]}] += part.area[i] * (1.0 / d) / wsum / d;
    }
  }
  part.links.reserve(factor.size());
  for (const auto& [ij, f] : factor) {
    if (!(f > 0)) continue;
    const double len = (part.points.p_WP.row(ij.first) - part.points.p_WP.row(ij.second)).norm();
    part.links.push_back({ij.first, ij.second, len, f});
  }
  return part;
}

}  // namespace fieldsense::geometry
