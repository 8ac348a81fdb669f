// Which control points a camera pose observes (the rows of C_k, paper
// Eq. 6): the paper's rotation-and-slice rule (Algorithm 2) and a physical
// ray cast with Embree (docs/sensing.md).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SparseCore>
#include <memory>
#include <vector>

#include "fieldsense/geometry/mesh.h"
#include "fieldsense/options.h"
#include "fieldsense/sensing/camera.h"

namespace fieldsense::sensing {

/// Paper Algorithm 2: the points in the sensor frame S, Γ_rot = Rᵀ(Γ − x_s);
/// the slice |y| ≤ ḡ (y_max − y_min) around y = 0 (the extent taken over Γ
/// in the world frame, as the algorithm writes it); x̄ = mean x over the
/// slice; observed = every point with x < x̄. Faithful, including its
/// limits: no frustum, no occlusion, meant for smooth convex-ish objects.
/// `X_WS` is the paper's sensor pose (x forward); `gbar` ∈ (0, 0.5].
std::vector<int> paper_visibility(const geometry::Vertices& p_WP, const Eigen::Isometry3d& X_WS, double gbar = 0.1);

/// Measurement variance per observed point (K²):
///   V = σ² · (1 / cos θ if angle_scaling) · max(1, d / d_ref)²,
/// θ the incidence angle, d the distance to the camera.
///
/// That error is not white in time: the surface a pixel sees is not the
/// control point it stands for, and the same view of a slowly changing
/// field errs the same way frame after frame. With a correlation time τ > 0
/// the error is AR(1), ρ = exp(−Δt/τ) between two readings of a point Δt
/// apart, and a reading carries the information of an independent one of
/// variance V · (1 + ρ)/(1 − ρ) (`persistence`): two readings then hold
/// exactly the information the correlated pair has about a constant, and
/// N readings its limit N (1 − ρ)/(1 + ρ) / V.
struct NoiseModel {
  double sigma = 2.0;               ///< K at normal incidence within d_ref
  bool angle_scaling = true;
  double reference_distance = 0.5;  ///< m
  double correlation_time = 0;      ///< τ, s (0: readings independent)
  double variance(double cos_theta, double distance) const;
  /// (1 + ρ)/(1 − ρ), ρ = exp(−since/τ): the factor on the variance of a
  /// reading `since` seconds after the point's previous one (+inf: never
  /// read before, or τ = 0: 1).
  double persistence(double since) const;
  /// The config keys (sensing.sigma, sensing.correlation_time), with their ranges.
  template <typename V, typename O>
  static void fields(V& v, O& o) {
    v.field("sigma", o.sigma, 0.0, 100.0, true);
    v.field("correlation_time", o.correlation_time, 0.0, 1e6);
  }
};

struct RaycastOptions {
  double max_incidence_deg = 75;   ///< θ_max between the normal and the direction to the camera
  /// A point counts as seen when the first surface hit on the ray from the
  /// camera lies within this distance before it, m: control points sit just
  /// under the surface (an AM part's lattice points at mid-layer, up to
  /// half a layer deep).
  double surface_tolerance = 0.0015;
  NoiseModel noise;
  /// The config keys under sensing (the noise's is NoiseModel::fields), with their ranges.
  template <typename V, typename O>
  static void fields(V& v, O& o) {
    v.field("max_incidence_deg", o.max_incidence_deg, 0.0, 90.0, true);
    v.field("surface_tolerance", o.surface_tolerance, 0.0, 0.1);
  }
};

/// What one view observes.
struct Observation {
  std::vector<int> indices;   ///< point indices, ascending
  Eigen::VectorXd variance;   ///< K², one per index
};

/// The observation matrix C of z = C x for the points `indices` of a state
/// of n: row r picks state entry indices[r]. InputError on an index outside
/// [0, n).
Eigen::SparseMatrix<double> observation_matrix(const std::vector<int>& indices, int n);

/// An Embree scene of the current geometry plus occluders (e.g. Robot A's
/// torch). Built once per geometry change (RTC_SCENE_FLAG_ROBUST); const
/// queries are safe from many threads.
class RaycastScene {
 public:
  explicit RaycastScene(const geometry::TriangleMesh& geometry,
                        const std::vector<geometry::TriangleMesh>& occluders = {});
  ~RaycastScene();
  RaycastScene(RaycastScene&&) noexcept;
  RaycastScene& operator=(RaycastScene&&) noexcept;

  /// Distance along the unit direction `dir` from `origin` to the first hit
  /// within (t_near, t_far), or +inf.
  double first_hit(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double t_near, double t_far) const;
  /// First hits of many rays at once (parallel), +inf where none.
  std::vector<double> first_hits(const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3d>& dirs, double t_near,
                                 double t_far) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Points inside the frustum and range, facing the camera (normal within
/// θ_max of the direction to the camera; points with a zero normal are
/// interior and never seen) and not occluded. X_WC is optical.
Observation raycast_visibility(const RaycastScene& scene, const geometry::Vertices& p_WP,
                               const geometry::Vertices& normal_W, const Eigen::Isometry3d& X_WC,
                               const PinholeCamera& camera, const RaycastOptions& options = {});

/// Variances for the paper rule's points (no geometry: θ from the normals
/// where given).
Observation with_variances(const std::vector<int>& indices, const geometry::Vertices& p_WP,
                           const geometry::Vertices& normal_W, const Eigen::Vector3d& p_WCamera, const NoiseModel& noise);

/// Several observations as one: the union of their points, a point seen in
/// more than one with its measurements' information added (variance
/// 1 / Σ 1/v), as if its independent readings were averaged.
Observation combine(const std::vector<Observation>& parts);

/// The same for readings taken in time order, part k at `times[k]` (s,
/// ascending), with persistent errors: each reading's variance times
/// `noise.persistence` of the time since the point's previous reading —
/// in an earlier part, or `measured_at[i]` (s, −inf: never; empty: never for
/// every point) for the first.
Observation combine(const std::vector<Observation>& parts, const std::vector<double>& times,
                    const std::vector<double>& measured_at, const NoiseModel& noise);

}  // namespace fieldsense::sensing
