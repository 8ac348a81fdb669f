#include "fieldsense/sensing/visibility.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <map>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "fieldsense/error.h"

namespace fieldsense::sensing {

Eigen::SparseMatrix<double> observation_matrix(const std::vector<int>& indices, int n) {
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(indices.size());
  for (size_t r = 0; r < indices.size(); ++r) {
    if (indices[r] < 0 || indices[r] >= n)
      throw InputError("observation_matrix: index " + std::to_string(indices[r]) + " (row " + std::to_string(r) +
                       ") is outside the state of " + std::to_string(n));
    t.emplace_back(static_cast<int>(r), indices[r], 1.0);
  }
  Eigen::SparseMatrix<double> C(static_cast<Eigen::Index>(indices.size()), n);
  C.setFromTriplets(t.begin(), t.end());
  return C;
}

std::vector<int> paper_visibility(const geometry::Vertices& p_WP, const Eigen::Isometry3d& X_WS, double gbar) {
  if (!(gbar > 0 && gbar <= 0.5)) throw InputError("sensing.gbar = " + std::to_string(gbar) + ": must be in (0, 0.5]");
  const int n = static_cast<int>(p_WP.rows());
  if (n == 0) return {};
  const Eigen::Matrix3d Rt = X_WS.linear().transpose();
  Eigen::Matrix<double, Eigen::Dynamic, 3> G(n, 3);
  for (int i = 0; i < n; ++i) G.row(i) = (Rt * (p_WP.row(i).transpose() - X_WS.translation())).transpose();
  // As the algorithm is written: the extent y_max − y_min is taken in the
  // default (world) frame Γ, the slice around y = 0 in the sensor frame.
  const double ymin = p_WP.col(1).minCoeff(), ymax = p_WP.col(1).maxCoeff();
  const double half = gbar * (ymax - ymin);
  double sum = 0;
  int count = 0;
  for (int i = 0; i < n; ++i)
    if (std::abs(G(i, 1)) <= half) sum += G(i, 0), ++count;
  if (count == 0) return {};
  const double xbar = sum / count;
  std::vector<int> seen;
  for (int i = 0; i < n; ++i)
    if (G(i, 0) - xbar < 0) seen.push_back(i);
  return seen;
}

double NoiseModel::persistence(double since) const {
  if (!(correlation_time > 0) || !(since < std::numeric_limits<double>::infinity())) return 1;
  const double rho = std::exp(-std::max(since, 0.0) / correlation_time);
  return rho >= 1 ? std::numeric_limits<double>::infinity() : (1 + rho) / (1 - rho);
}

double NoiseModel::variance(double cos_theta, double distance) const {
  double v = sigma * sigma;
  if (angle_scaling) v /= std::max(cos_theta, 1e-3);
  if (reference_distance > 0 && distance > reference_distance) v *= (distance / reference_distance) * (distance / reference_distance);
  return v;
}

struct RaycastScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

namespace {

void add_mesh(RTCDevice device, RTCScene scene, const geometry::TriangleMesh& m, const std::string& what) {
  if (m.num_faces() == 0) return;
  for (int f = 0; f < m.num_faces(); ++f)
    for (int c = 0; c < 3; ++c)
      if (m.F(f, c) < 0 || m.F(f, c) >= m.num_vertices())
        throw InputError(what + ": face " + std::to_string(f) + " references vertex " + std::to_string(m.F(f, c)) +
                         " of " + std::to_string(m.num_vertices()));
  RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                        static_cast<size_t>(m.num_vertices())));
  auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                             3 * sizeof(unsigned), static_cast<size_t>(m.num_faces())));
  for (int i = 0; i < m.num_vertices(); ++i)
    for (int c = 0; c < 3; ++c) v[3 * i + c] = static_cast<float>(m.V(i, c));
  for (int f = 0; f < m.num_faces(); ++f)
    for (int c = 0; c < 3; ++c) idx[3 * f + c] = static_cast<unsigned>(m.F(f, c));
  rtcCommitGeometry(g);
  rtcAttachGeometry(scene, g);
  rtcReleaseGeometry(g);
}

}  // namespace

RaycastScene::RaycastScene(const geometry::TriangleMesh& geometry, const std::vector<geometry::TriangleMesh>& occluders)
    : impl_(std::make_unique<Impl>()) {
  impl_->device = rtcNewDevice("threads=1");  // the BVH build is small next to the queries; queries run on our threads
  if (!impl_->device) throw InternalError("Embree: rtcNewDevice failed");
  impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);
  add_mesh(impl_->device, impl_->scene, geometry, "raycast geometry");
  for (size_t k = 0; k < occluders.size(); ++k) add_mesh(impl_->device, impl_->scene, occluders[k], "occluder " + std::to_string(k));
  rtcCommitScene(impl_->scene);
  if (rtcGetDeviceError(impl_->device) != RTC_ERROR_NONE) throw InternalError("Embree: building the scene failed");
}
RaycastScene::~RaycastScene() = default;
RaycastScene::RaycastScene(RaycastScene&&) noexcept = default;
RaycastScene& RaycastScene::operator=(RaycastScene&&) noexcept = default;

double RaycastScene::first_hit(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_near, double t_far) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh{};
  rh.ray.org_x = static_cast<float>(o.x());
  rh.ray.org_y = static_cast<float>(o.y());
  rh.ray.org_z = static_cast<float>(o.z());
  rh.ray.dir_x = static_cast<float>(d.x());
  rh.ray.dir_y = static_cast<float>(d.y());
  rh.ray.dir_z = static_cast<float>(d.z());
  rh.ray.tnear = static_cast<float>(t_near);
  rh.ray.tfar = static_cast<float>(t_far);
  rh.ray.mask = 0xFFFFFFFFu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &ctx, &rh);
  return rh.hit.geomID == RTC_INVALID_GEOMETRY_ID ? std::numeric_limits<double>::infinity() : static_cast<double>(rh.ray.tfar);
}

std::vector<double> RaycastScene::first_hits(const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3d>& dirs,
                                             double t_near, double t_far) const {
  std::vector<double> t(dirs.size());
  const long n = static_cast<long>(dirs.size());
#pragma omp parallel for schedule(dynamic, 256) if (n > 4096)  // a team costs more than a few thousand rays
  for (long i = 0; i < n; ++i) t[static_cast<size_t>(i)] = first_hit(origin, dirs[static_cast<size_t>(i)], t_near, t_far);
  return t;
}

Observation with_variances(const std::vector<int>& indices, const geometry::Vertices& p_WP,
                           const geometry::Vertices& normal_W, const Eigen::Vector3d& eye, const NoiseModel& noise) {
  Observation o;
  o.indices = indices;
  o.variance.resize(static_cast<Eigen::Index>(indices.size()));
  for (size_t k = 0; k < indices.size(); ++k) {
    const Eigen::Vector3d p = p_WP.row(indices[k]).transpose();
    const Eigen::Vector3d to_cam = eye - p;
    const double d = to_cam.norm();
    double c = 1.0;
    if (normal_W.rows() == p_WP.rows() && normal_W.row(indices[k]).norm() > 0)
      c = std::abs(normal_W.row(indices[k]).normalized().dot(to_cam / d));
    o.variance[static_cast<Eigen::Index>(k)] = noise.variance(c, d);
  }
  return o;
}

Observation raycast_visibility(const RaycastScene& scene, const geometry::Vertices& p_WP, const geometry::Vertices& normal_W,
                               const Eigen::Isometry3d& X_WC, const PinholeCamera& camera, const RaycastOptions& options) {
  camera.validate();
  if (normal_W.rows() != p_WP.rows())
    throw InputError("raycast visibility: " + std::to_string(normal_W.rows()) + " normals for " + std::to_string(p_WP.rows()) +
                     " points");
  if (!(options.max_incidence_deg > 0 && options.max_incidence_deg <= 90))
    throw InputError("sensing.max_incidence_deg = " + std::to_string(options.max_incidence_deg) + ": must be in (0, 90]");
  const int n = static_cast<int>(p_WP.rows());
  const Eigen::Isometry3d X_CW = X_WC.inverse();
  const Eigen::Vector3d eye = X_WC.translation();
  const double cos_max = std::cos(options.max_incidence_deg * std::numbers::pi / 180);
  std::vector<char> seen(static_cast<size_t>(n), 0);
  std::vector<double> cosines(static_cast<size_t>(n), 0.0);
#pragma omp parallel for schedule(dynamic, 256) if (n > 4096)
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p = p_WP.row(i).transpose();
    const Eigen::Vector3d nrm = normal_W.row(i).transpose();
    if (!(nrm.norm() > 0) || !camera.in_frustum(X_CW * p)) continue;
    const Eigen::Vector3d to_cam = eye - p;
    const double d = to_cam.norm();
    const double c = nrm.normalized().dot(to_cam / d);
    if (c < cos_max) continue;
    const double hit = scene.first_hit(eye, -to_cam / d, 0.0, d + options.surface_tolerance);
    // Seen when nothing lies on the ray before the point's neighbourhood.
    if (hit >= d - options.surface_tolerance) {
      seen[static_cast<size_t>(i)] = 1;
      cosines[static_cast<size_t>(i)] = c;
    }
  }
  Observation o;
  for (int i = 0; i < n; ++i)
    if (seen[static_cast<size_t>(i)]) o.indices.push_back(i);
  o.variance.resize(static_cast<Eigen::Index>(o.indices.size()));
  for (size_t k = 0; k < o.indices.size(); ++k) {
    const int i = o.indices[k];
    o.variance[static_cast<Eigen::Index>(k)] = options.noise.variance(cosines[static_cast<size_t>(i)], (eye - p_WP.row(i).transpose()).norm());
  }
  return o;
}

namespace {

// The parts' readings with their information added, reading r of part k
// with its variance times factor(k, point).
template <class Factor>
Observation combine_with(const std::vector<Observation>& parts, Factor&& factor) {
  std::map<int, double> information;  // point → Σ 1/v, ascending by point
  for (size_t k = 0; k < parts.size(); ++k) {
    const Observation& o = parts[k];
    if (o.variance.size() != static_cast<Eigen::Index>(o.indices.size()))
      throw InputError("combine: an observation has " + std::to_string(o.indices.size()) + " points and " + std::to_string(o.variance.size()) +
                       " variances");
    for (size_t r = 0; r < o.indices.size(); ++r) {
      const double v = o.variance[static_cast<Eigen::Index>(r)];
      if (!(v > 0)) throw InputError("combine: point " + std::to_string(o.indices[r]) + " has variance " + std::to_string(v) + " (must be > 0)");
      information[o.indices[r]] += 1 / (v * factor(k, o.indices[r]));
    }
  }
  Observation out;
  out.indices.reserve(information.size());
  out.variance.resize(static_cast<Eigen::Index>(information.size()));
  for (const auto& [k, info] : information) {
    out.variance[static_cast<Eigen::Index>(out.indices.size())] = 1 / info;
    out.indices.push_back(k);
  }
  return out;
}

}  // namespace

Observation combine(const std::vector<Observation>& parts) {
  return combine_with(parts, [](size_t, int) { return 1.0; });
}

Observation combine(const std::vector<Observation>& parts, const std::vector<double>& times, const std::vector<double>& measured_at,
                    const NoiseModel& noise) {
  if (times.size() != parts.size())
    throw InputError("combine: " + std::to_string(times.size()) + " times for " + std::to_string(parts.size()) + " observations");
  for (size_t k = 0; k < times.size(); ++k)
    if (!std::isfinite(times[k]) || (k > 0 && times[k] < times[k - 1]))
      throw InputError("combine: time " + std::to_string(k) + " = " + std::to_string(times[k]) + ": must be finite and not before the one before");
  std::map<int, double> last;  // point → its latest reading so far
  return combine_with(parts, [&](size_t k, int i) {
    auto it = last.find(i);
    double before = -std::numeric_limits<double>::infinity();
    if (it != last.end()) before = it->second;
    else if (!measured_at.empty()) {
      if (i < 0 || static_cast<size_t>(i) >= measured_at.size())
        throw InputError("combine: point " + std::to_string(i) + " outside the " + std::to_string(measured_at.size()) + " measurement times");
      before = measured_at[static_cast<size_t>(i)];
    }
    last[i] = times[k];
    return noise.persistence(times[k] - before);
  });
}

}  // namespace fieldsense::sensing
