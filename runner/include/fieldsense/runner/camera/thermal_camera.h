// The IR camera behind a driver interface (docs/drivers.md) and the
// emulated Optris-like camera: every pixel's ray cast against the deposited
// geometry and Robot A's torch (Embree), temperature from the ground truth
// at the hit, NETD noise, a per-frame offset, saturation.
#pragma once

#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <random>
#include <vector>

#include "fieldsense/options.h"
#include "fieldsense/runner/process/ground_truth.h"
#include "fieldsense/sensing/camera.h"
#include "fieldsense/sensing/visibility.h"

namespace fieldsense::runner::camera {

/// One captured frame: temperatures in K, row-major (v, u), NaN where the
/// pixel sees nothing (or saturates low, see `saturated`).
struct ThermalFrame {
  int width = 0, height = 0;
  std::vector<float> kelvin;
  double time = 0;                 ///< s
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  double offset = 0;               ///< K, this frame's offset (emulation only; a real camera does not know it)
  long saturated = 0;              ///< pixels clipped at the range limits
  float at(int u, int v) const { return kelvin[static_cast<size_t>(v) * width + u]; }
};

class ThermalCamera {
 public:
  virtual ~ThermalCamera() = default;
  virtual const sensing::PinholeCamera& intrinsics() const = 0;
  /// Captures at time t from the camera's current pose.
  virtual ThermalFrame capture(double t) = 0;
};

struct IrCameraOptions {
  sensing::PinholeCamera intrinsics = sensing::PinholeCamera::ir_default();
  double frame_rate = 27;            ///< Hz: the fastest the camera frames (one frame per capture is rendered)
  /// s between the frames used along a move (0: a capture only after the
  /// move and settling); at least one frame period.
  double moving_capture_period = 0;
  double netd = 0.08;                ///< K, per-pixel Gaussian noise
  double offset_band = 2.0;          ///< K, per-frame offset uniform in ±band
  double range_min = 423, range_max = 2173;  ///< K, measurement range (saturation)
  double emissivity = 1.0;           ///< < 1: apparent temperature of a grey body (off by default)
  bool view_angle_effects = false;   ///< emissivity falling with incidence (cos θ law)
  /// m: with the scene given to assemble_measurement, a pixel reads a point
  /// only when its ray's first hit is within this depth of the point along
  /// the ray (else it sees another surface: over an edge, down a step);
  /// 0: every pixel around the projection reads it.
  double pixel_match_depth = 0.005;
  /// A control point under the surface is read at the surface its line of
  /// sight meets: the reading is off by the field's change over that depth.
  /// With the scene and a gradient given to assemble_measurement, a
  /// reading's variance adds (this × |∇T̂| × depth)²; 0: off. The default
  /// fits the walls' readings (docs/drivers.md).
  double depth_gradient_factor = 0.12;
  unsigned seed = 1;
  /// The config keys under camera, with their ranges.
  template <typename V, typename O>
  static void fields(V& v, O& o) {
    v.field("netd", o.netd, 0.0, 100.0);
    v.field("offset_band", o.offset_band, 0.0, 100.0);
    v.field("range_min", o.range_min, 1.0, 1e4);
    v.field("range_max", o.range_max, 1.0, 1e4);
    v.field("moving_capture_period", o.moving_capture_period, 0.0, 60.0);
    v.field("pixel_match_depth", o.pixel_match_depth, 0.0, 1.0);
    v.field("depth_gradient_factor", o.depth_gradient_factor, 0.0, 10.0);
  }
  /// The keys' ranges, then the intrinsics, range_min < range_max and the
  /// options that are not keys.
  void validate() const;
};

/// The scene at time t (deposited geometry + occluders) for the ray casts.
using SceneAt = std::function<std::shared_ptr<const sensing::RaycastScene>(double t)>;

class EmulatedIrCamera final : public ThermalCamera {
 public:
  EmulatedIrCamera(const IrCameraOptions& options, std::shared_ptr<const process::GroundTruth> truth, SceneAt scene,
                   std::function<Eigen::Isometry3d()> pose);
  const sensing::PinholeCamera& intrinsics() const override { return o_.intrinsics; }
  ThermalFrame capture(double t) override;
  /// The noise generator's state (std::mt19937_64's text form), so that a
  /// resumed run draws the same noise as an uninterrupted one.
  std::string noise_state() const;
  void set_noise_state(const std::string& state);  ///< InputError if it is not one

 private:
  IrCameraOptions o_;
  std::shared_ptr<const process::GroundTruth> truth_;
  SceneAt scene_;
  std::function<Eigen::Isometry3d()> pose_;
  std::mt19937_64 rng_;
};

/// Paper Algorithm 3, line 3: the measurement of each observed control point
/// from the frame — with `footprint_radius` 0 the frame interpolated at its
/// projection (Catmull–Rom over the 4 × 4 pixels around it when all are
/// readings, else bilinear over the 2 × 2, else the nearest pixel), or the
/// mean of the finite pixels within that many pixels of it. Points whose
/// nearest pixel (or whose whole footprint) is NaN are dropped, and so are
/// saturated pixels (at `range_min` or `range_max`: a bound, not a reading
/// of the temperature) and never interpolated over. With `scene` (the
/// geometry the frame was taken of) and `noise.pixel_match_depth` > 0, a
/// pixel whose ray first hits the scene farther than that along the ray
/// from the point sees another surface: it is neither interpolated over
/// nor read (a point whose nearest pixel sees another surface is dropped).
/// Variance: the visibility's model plus NETD² Σ w² (w the pixels'
/// weights) + band²/3 (the frame's offset as if it were independent noise)
/// + (noise.depth_gradient_factor × gradient[i] × depth)² with `scene` and
/// `gradient` (K/m per point of p_WP, e.g. the belief mean's): depth is the
/// distance along the line of sight between the point and the first
/// surface it meets.
struct Measurement {
  std::vector<int> indices;  ///< state indices
  Eigen::VectorXd z, variance;
  Eigen::VectorXd depth_variance;  ///< K², the part of `variance` from the depth term (0 without it)
  int saturated = 0;         ///< observed points dropped because their pixels saturated
};
Measurement assemble_measurement(const ThermalFrame& frame, const sensing::PinholeCamera& camera,
                                 const geometry::Vertices& p_WP, const sensing::Observation& observed,
                                 const IrCameraOptions& noise, int footprint_radius = 0,
                                 const sensing::RaycastScene* scene = nullptr, const Eigen::VectorXd* gradient = nullptr);
/// `more`'s readings after `into`'s (indices, values, variances; saturated counts add).
void append(Measurement& into, const Measurement& more);

}  // namespace fieldsense::runner::camera
