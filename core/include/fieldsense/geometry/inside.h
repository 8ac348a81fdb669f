// Inside/outside classification against a closed triangle mesh, and
// point-to-mesh distance. Ray parity along the three coordinate axes with a
// majority vote (robust to a ray grazing an edge or vertex).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "fieldsense/geometry/mesh.h"

namespace fieldsense::geometry {

/// Built once per mesh; queries are const and thread-safe. Refuses meshes
/// that are not closed (InputError naming `what`).
class InsideTester {
 public:
  explicit InsideTester(const TriangleMesh& mesh, const std::string& what = "mesh");
  ~InsideTester();
  InsideTester(InsideTester&&) noexcept;
  InsideTester& operator=(InsideTester&&) noexcept;

  /// True if p is strictly inside (points on the surface may go either way).
  bool inside(const Eigen::Vector3d& p) const;
  /// Batch classification (OpenMP parallel, deterministic).
  std::vector<char> inside(const Vertices& points) const;

 private:
  struct Axis;
  std::vector<std::unique_ptr<Axis>> axes_;
  int crossings(int axis, const Eigen::Vector3d& p) const;
};

/// Exact point-to-surface distance, local: the closest point lies on a
/// triangle whose corners are all within (distance to the nearest vertex +
/// the longest edge) of p, so only the triangles around those vertices are
/// tested. Built once per mesh; queries are const and thread-safe.
class SurfaceDistance {
 public:
  explicit SurfaceDistance(const TriangleMesh& mesh);
  ~SurfaceDistance();
  SurfaceDistance(SurfaceDistance&&) noexcept;
  SurfaceDistance& operator=(SurfaceDistance&&) noexcept;
  double distance(const Eigen::Vector3d& p) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Euclidean distance from p to the closest point of any triangle (brute
/// force over all faces: the reference for SurfaceDistance, and for a few
/// points).
double distance_to_mesh(const TriangleMesh& mesh, const Eigen::Vector3d& p);

/// Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision
/// Detection §5.1.5).
Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                          const Eigen::Vector3d& c);

}  // namespace fieldsense::geometry
