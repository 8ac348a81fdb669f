// Camera model and frames (docs/sensing.md). A camera frame C is *optical*
// (REP-103 `_optical`): z forward along the optical axis, x right, y down
// in the image. The paper's sensor frame S (Sehr et al. §III-B: the sensor
// at the origin looking along +x) is x forward, y left, z up; R_SC converts.
// Poses are named by frames: X_WC is the pose of C in the world W.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>

namespace fieldsense::sensing {

/// A pinhole camera with range limits. Pixel (u, v): u right, v down, the
/// centre of pixel (0, 0) at (0.5, 0.5).
struct PinholeCamera {
  int width = 382, height = 288;  ///< px
  double fx = 0, fy = 0;          ///< focal lengths, px
  double cx = 0, cy = 0;          ///< principal point, px
  double near = 0.1, far = 2.0;   ///< range limits along the ray, m

  /// fx = (width / 2) / tan(hfov / 2), likewise fy; principal point at the centre.
  static PinholeCamera from_fov(int width, int height, double hfov_deg, double vfov_deg, double near = 0.1,
                                double far = 2.0);
  /// The runner's IR camera: 382 × 288 px, 53° × 38°, 0.1–2.0 m.
  static PinholeCamera ir_default() { return from_fov(382, 288, 53.0, 38.0); }
  void validate() const;  ///< "camera.<key> = v: must be ..."

  /// Pixel coordinates of a point in C (z > 0), or nothing behind the camera.
  std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& p_CP) const;
  /// Inside the image and within [near, far] of the camera centre.
  bool in_frustum(const Eigen::Vector3d& p_CP) const;
  /// Unit ray in C through pixel (u, v).
  Eigen::Vector3d ray(double u, double v) const;
};

/// Rotation from the optical frame C to the paper's sensor frame S (same
/// origin): columns are C's axes in S. x_C = −y_S, y_C = −z_S, z_C = x_S.
Eigen::Matrix3d R_SC();

/// X_WC (optical) of a camera at p_WE looking at p_WT, image "up" as close
/// to `up_W` as possible. Throws InputError if eye = target or the view is
/// parallel to up.
Eigen::Isometry3d look_at(const Eigen::Vector3d& p_WE, const Eigen::Vector3d& p_WT,
                          const Eigen::Vector3d& up_W = Eigen::Vector3d::UnitZ());

/// The paper's sensor pose X_WS of an optical camera pose, and back.
Eigen::Isometry3d paper_from_optical(const Eigen::Isometry3d& X_WC);
Eigen::Isometry3d optical_from_paper(const Eigen::Isometry3d& X_WS);

}  // namespace fieldsense::sensing
