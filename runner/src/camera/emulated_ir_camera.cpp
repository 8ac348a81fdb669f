#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

#include "fieldsense/error.h"
#include "fieldsense/runner/camera/thermal_camera.h"

namespace fieldsense::runner::camera {

void IrCameraOptions::validate() const {
  intrinsics.validate();
  if (!(frame_rate > 0)) throw InputError("camera.frame_rate = " + std::to_string(frame_rate) + ": must be > 0 Hz");
  check_fields("camera", *this);
  if (!(range_max > range_min))
    throw InputError("camera.range_max = " + std::to_string(range_max) + ": must be > range_min (" + std::to_string(range_min) + " K) > 0");
  if (moving_capture_period > 0 && moving_capture_period * frame_rate < 1 - 1e-9)
    throw InputError("camera.moving_capture_period = " + std::to_string(moving_capture_period) + ": must be 0 or at least one frame period (" +
                     std::to_string(1 / frame_rate) + " s at " + std::to_string(frame_rate) + " Hz)");
  if (!(emissivity > 0 && emissivity <= 1)) throw InputError("camera.emissivity = " + std::to_string(emissivity) + ": must be in (0, 1]");
}

EmulatedIrCamera::EmulatedIrCamera(const IrCameraOptions& o, std::shared_ptr<const process::GroundTruth> truth, SceneAt scene,
                                   std::function<Eigen::Isometry3d()> pose)
    : o_(o), truth_(std::move(truth)), scene_(std::move(scene)), pose_(std::move(pose)), rng_(o.seed) {
  o_.validate();
}

ThermalFrame EmulatedIrCamera::capture(double t) {
  const sensing::PinholeCamera& c = o_.intrinsics;
  ThermalFrame f;
  f.width = c.width, f.height = c.height, f.time = t, f.X_WC = pose_();
  const std::shared_ptr<const sensing::RaycastScene> scene = scene_(t);
  const long n = static_cast<long>(c.width) * c.height;
  std::vector<Eigen::Vector3d> dirs(static_cast<size_t>(n));
  for (int v = 0; v < c.height; ++v)
    for (int u = 0; u < c.width; ++u) dirs[static_cast<size_t>(v) * c.width + u] = f.X_WC.linear() * c.ray(u + 0.5, v + 0.5);
  const Eigen::Vector3d eye = f.X_WC.translation();
  const std::vector<double> hit = scene->first_hits(eye, dirs, c.near, c.far);
  // Temperatures at the hits, a hair inside the surface.
  std::vector<long> hit_pixels;
  for (long i = 0; i < n; ++i)
    if (std::isfinite(hit[static_cast<size_t>(i)])) hit_pixels.push_back(i);
  Eigen::Matrix<double, Eigen::Dynamic, 3> P(static_cast<Eigen::Index>(hit_pixels.size()), 3);
  for (size_t k = 0; k < hit_pixels.size(); ++k) {
    const auto i = static_cast<size_t>(hit_pixels[k]);
    P.row(static_cast<Eigen::Index>(k)) = (eye + (hit[i] + 1e-5) * dirs[i]).transpose();
  }
  const Eigen::VectorXd T = hit_pixels.empty() ? Eigen::VectorXd() : truth_->temperatures(P, t);
  std::uniform_real_distribution<double> offset(-o_.offset_band, o_.offset_band);
  std::normal_distribution<double> netd(0.0, 1.0);
  f.offset = o_.offset_band > 0 ? offset(rng_) : 0.0;
  f.kelvin.assign(static_cast<size_t>(n), std::numeric_limits<float>::quiet_NaN());
  for (size_t k = 0; k < hit_pixels.size(); ++k) {
    double temp = T[static_cast<Eigen::Index>(k)];
    if (!std::isfinite(temp)) continue;
    if (o_.emissivity < 1 || o_.view_angle_effects) {
      // Grey body seen by a camera set to ε = 1: T_app⁴ = ε T⁴ + (1 − ε) T_amb⁴ (reflected ambient, 300 K).
      double eps = o_.emissivity;
      if (o_.view_angle_effects) eps *= std::abs(dirs[static_cast<size_t>(hit_pixels[k])].dot(f.X_WC.linear().col(2)));
      temp = std::pow(eps * std::pow(temp, 4) + (1 - eps) * std::pow(300.0, 4), 0.25);
    }
    temp += f.offset + o_.netd * netd(rng_);
    if (temp < o_.range_min || temp > o_.range_max) {
      ++f.saturated;
      temp = std::clamp(temp, o_.range_min, o_.range_max);
    }
    f.kelvin[static_cast<size_t>(hit_pixels[k])] = static_cast<float>(temp);
  }
  return f;
}

namespace {

// Catmull–Rom weights at t ∈ [0, 1) for the samples at −1, 0, 1, 2.
std::array<double, 4> catmull_rom(double t) {
  const double t2 = t * t, t3 = t2 * t;
  return {0.5 * (-t + 2 * t2 - t3), 0.5 * (2 - 5 * t2 + 3 * t3), 0.5 * (t + 4 * t2 - 3 * t3), 0.5 * (t3 - t2)};
}

// The frame at the projection `px` (pixel u spans [u, u + 1), its centre
// u + ½): Catmull–Rom over the 4 × 4 pixel centres around it when all 16
// are readings (exact for a quadratic field), else bilinear over the 2 × 2
// (exact for a linear one), else `value` stays the nearest pixel's. The
// point is rarely at its pixel's centre, and over a steep gradient that
// offset is the larger error (on the bunny, nearest pixel 12.6 K RMS
// against the truth at the points, bicubic 5.5 K). `noise` becomes the
// per-pixel variance times the weights' Σ w².
template <typename Usable>
void interpolate(const ThermalFrame& frame, const Eigen::Vector2d& px, const Usable& usable, double pixel_variance, double& value,
                 double& noise) {
  const double a = px.x() - 0.5, b = px.y() - 0.5;
  const int u0 = static_cast<int>(std::floor(a)), v0 = static_cast<int>(std::floor(b));
  const double tx = a - u0, ty = b - v0;
  bool all16 = true;
  for (int dv = -1; dv <= 2 && all16; ++dv)
    for (int du = -1; du <= 2 && all16; ++du) all16 = usable(u0 + du, v0 + dv);
  if (all16) {
    const std::array<double, 4> wu = catmull_rom(tx), wv = catmull_rom(ty);
    double sum = 0, su = 0, sv = 0;
    for (int q = 0; q < 4; ++q) su += wu[q] * wu[q], sv += wv[q] * wv[q];
    for (int dv = 0; dv < 4; ++dv)
      for (int du = 0; du < 4; ++du) sum += wu[du] * wv[dv] * frame.at(u0 + du - 1, v0 + dv - 1);
    value = sum, noise = pixel_variance * su * sv;
  } else if (usable(u0, v0) && usable(u0 + 1, v0) && usable(u0, v0 + 1) && usable(u0 + 1, v0 + 1)) {
    value = (1 - ty) * ((1 - tx) * frame.at(u0, v0) + tx * frame.at(u0 + 1, v0)) +
            ty * ((1 - tx) * frame.at(u0, v0 + 1) + tx * frame.at(u0 + 1, v0 + 1));
    noise = pixel_variance * ((1 - tx) * (1 - tx) + tx * tx) * ((1 - ty) * (1 - ty) + ty * ty);
  }
}

}  // namespace

void append(Measurement& into, const Measurement& more) {
  const Eigen::Index a = into.z.size(), b = more.z.size();
  into.indices.insert(into.indices.end(), more.indices.begin(), more.indices.end());
  into.z.conservativeResize(a + b);
  into.z.tail(b) = more.z;
  into.variance.conservativeResize(a + b);
  into.variance.tail(b) = more.variance;
  into.depth_variance.conservativeResize(a + b);
  into.depth_variance.tail(b) = more.depth_variance;
  into.saturated += more.saturated;
}

Measurement assemble_measurement(const ThermalFrame& frame, const sensing::PinholeCamera& camera, const geometry::Vertices& p_WP,
                                 const sensing::Observation& observed, const IrCameraOptions& noise, int radius,
                                 const sensing::RaycastScene* scene, const Eigen::VectorXd* gradient) {
  if (gradient && gradient->size() != p_WP.rows())
    throw InputError("assemble_measurement: " + std::to_string(gradient->size()) + " gradients for " + std::to_string(p_WP.rows()) + " points");
  Measurement m;
  const Eigen::Isometry3d X_CW = frame.X_WC.inverse();
  const Eigen::Vector3d eye = frame.X_WC.translation();
  const double netd2 = noise.netd * noise.netd, band2 = noise.offset_band * noise.offset_band / 3.0;
  const auto lo = static_cast<float>(noise.range_min), hi = static_cast<float>(noise.range_max);
  const bool match = scene != nullptr && noise.pixel_match_depth > 0;
  // The range of each pixel's first hit, cast when first asked (−1: not yet).
  std::vector<double> range(match ? static_cast<size_t>(frame.width) * frame.height : 0, -1.0);
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  // the point being read, in W
  const auto sees_point = [&](int u, int v) {
    if (!match) return true;
    const Eigen::Vector3d d = frame.X_WC.linear() * camera.ray(u + 0.5, v + 0.5);
    double& r = range[static_cast<size_t>(v) * frame.width + u];
    if (r < 0) r = scene->first_hit(eye, d, camera.near, camera.far);
    return std::abs(r - d.dot(point - eye)) <= noise.pixel_match_depth;
  };
  const auto usable = [&](int u, int v) {
    if (u < 0 || v < 0 || u >= frame.width || v >= frame.height) return false;
    const float val = frame.at(u, v);
    return std::isfinite(val) && val > lo && val < hi && sees_point(u, v);
  };
  std::vector<double> z, var, depth_var;
  for (size_t k = 0; k < observed.indices.size(); ++k) {
    const int i = observed.indices[k];
    point = p_WP.row(i).transpose();
    const auto px = camera.project(X_CW * point);
    if (!px) continue;
    const int u0 = static_cast<int>(std::floor(px->x())), v0 = static_cast<int>(std::floor(px->y()));
    // The nearest pixel sees another surface: the point is not read at all.
    if (u0 >= 0 && v0 >= 0 && u0 < frame.width && v0 < frame.height && std::isfinite(frame.at(u0, v0)) && !sees_point(u0, v0)) continue;
    double sum = 0;
    int count = 0, saturated = 0;
    for (int dv = -radius; dv <= radius; ++dv)
      for (int du = -radius; du <= radius; ++du) {
        const int u = u0 + du, v = v0 + dv;
        if (u < 0 || v < 0 || u >= frame.width || v >= frame.height || du * du + dv * dv > radius * radius) continue;
        const float val = frame.at(u, v);
        if (!std::isfinite(val) || !sees_point(u, v)) continue;
        if (val <= lo || val >= hi) ++saturated;
        else sum += val, ++count;
      }
    if (count == 0) {
      if (saturated > 0) ++m.saturated;
      continue;
    }
    double value = sum / count, pixel_noise = netd2 / count;
    if (radius == 0) interpolate(frame, *px, usable, netd2, value, pixel_noise);
    double depth_term = 0;
    if (scene && gradient && noise.depth_gradient_factor > 0) {
      const Eigen::Vector3d to_point = point - eye;
      const double d = to_point.norm();
      // The surface before the point (within the visibility's tolerance)
      // or, for a point just above it, behind.
      const double hit = scene->first_hit(eye, to_point / d, 0.0, d + noise.pixel_match_depth);
      if (std::isfinite(hit)) depth_term = std::pow(noise.depth_gradient_factor * (*gradient)[i] * std::abs(d - hit), 2);
    }
    m.indices.push_back(i);
    z.push_back(value);
    var.push_back(observed.variance[static_cast<Eigen::Index>(k)] + pixel_noise + band2 + depth_term);
    depth_var.push_back(depth_term);
  }
  m.z = Eigen::Map<Eigen::VectorXd>(z.data(), static_cast<Eigen::Index>(z.size()));
  m.variance = Eigen::Map<Eigen::VectorXd>(var.data(), static_cast<Eigen::Index>(var.size()));
  m.depth_variance = Eigen::Map<Eigen::VectorXd>(depth_var.data(), static_cast<Eigen::Index>(depth_var.size()));
  return m;
}

std::string EmulatedIrCamera::noise_state() const {
  std::ostringstream o;
  o << rng_;
  return o.str();
}

void EmulatedIrCamera::set_noise_state(const std::string& state) {
  std::istringstream in(state);
  std::mt19937_64 r;
  in >> r;
  if (in.fail()) throw InputError("camera noise state: not a std::mt19937_64 state");
  rng_ = r;
}

}  // namespace fieldsense::runner::camera
