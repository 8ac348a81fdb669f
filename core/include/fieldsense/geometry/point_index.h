// Nearest-neighbour queries over a fixed point set (a k-d tree, nanoflann).
// Used to map bounding-box samples to mesh vertices (Sehr et al. §III-A).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "fieldsense/geometry/mesh.h"

namespace fieldsense::geometry {

/// Immutable k-d tree over a copy of the points; queries are const and
/// safe from several threads at once.
class PointIndex {
 public:
  explicit PointIndex(Vertices points);
  ~PointIndex();
  PointIndex(PointIndex&&) noexcept;
  PointIndex& operator=(PointIndex&&) noexcept;

  /// Index of the nearest point and its squared distance (deterministic for a given point set).
  int nearest(const Eigen::Vector3d& p, double* dist2 = nullptr) const;
  /// Nearest point among those with squared distance < bound2, or -1 if
  /// there is none. A tight bound (e.g. from a neighbouring query) prunes
  /// most of the tree: the grid sweeps of control-point selection use it.
  int nearest_within(const Eigen::Vector3d& p, double bound2, double* dist2 = nullptr) const;
  /// The k nearest, closest first.
  std::vector<int> knn(const Eigen::Vector3d& p, int k, std::vector<double>* dist2 = nullptr) const;
  /// All points within `radius`, closest first.
  std::vector<int> within(const Eigen::Vector3d& p, double radius) const;

  const Vertices& points() const;
  int size() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The magnitude of a field's gradient at the points `at` of p, from its
/// values f there: the least-squares plane through each point's `k`
/// nearest among the points `among` (indices into p; the point itself may
/// be one of them), in f's unit per metre. 0 where the neighbours span no
/// direction. InputError on f's size or an index outside p.
Eigen::VectorXd gradient_norms(const Vertices& p, const Eigen::VectorXd& f, const std::vector<int>& among, const std::vector<int>& at,
                               int k = 9);

}  // namespace fieldsense::geometry
