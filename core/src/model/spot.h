// A moving heat source's two footprints, shared by the heat models: the
// input it deposits (Gaussian weights over the nearby points, scaled to its
// power) and the process noise it adds near itself. Internal to
// core/src/model.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <optional>
#include <utility>
#include <vector>

#include "fieldsense/geometry/mesh.h"

namespace fieldsense::model::detail {

/// The points i < count with include(i) within 2.5 radii of `center`,
/// weighted exp(−d²/r²) and scaled so that the weights sum to `power`
/// (empty when there is none).
template <typename Include>
std::vector<std::pair<int, double>> gaussian_spot(const geometry::Vertices& p, int count, Include include,
                                                  const Eigen::Vector3d& center, double radius, double power) {
  std::vector<std::pair<int, double>> q;
  const double r2 = radius * radius;
  double total = 0;
  for (int i = 0; i < count; ++i) {
    if (!include(i)) continue;
    const double d2 = (p.row(i).transpose() - center).squaredNorm();
    if (d2 > 6.25 * r2) continue;
    const double w = std::exp(-d2 / r2);
    q.emplace_back(i, w);
    total += w;
  }
  if (!(total > 0)) return {};
  const double scale = power / total;
  for (auto& e : q) e.second *= scale;
  return q;
}

/// The process noise's components over a step of dt for the points `ids`
/// (m × 2): the white part white·dt, and local·dt·exp(−d²/r²) around
/// `center` (zero without one).
inline Eigen::MatrixXd noise_components(const geometry::Vertices& p, const std::vector<int>& ids, double white, double local,
                                        double radius, const std::optional<Eigen::Vector3d>& center, double dt) {
  const auto m = static_cast<Eigen::Index>(ids.size());
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(m, 2);
  W.col(0).setConstant(white * dt);
  if (local > 0 && center) {
    const double r2 = radius * radius;
    for (Eigen::Index k = 0; k < m; ++k) {
      const double d2 = (p.row(ids[static_cast<size_t>(k)]).transpose() - *center).squaredNorm();
      W(k, 1) = local * dt * std::exp(-d2 / r2);
    }
  }
  return W;
}

}  // namespace fieldsense::model::detail
