#include "fieldsense/geometry/inside.h"

#include <algorithm>
#include <cmath>

#include "fieldsense/error.h"
#include "fieldsense/geometry/point_index.h"

namespace fieldsense::geometry {

// Triangles projected along one axis onto the plane of the other two,
// bucketed in a uniform 2-D grid so a ray meets only the triangles of its cell.
struct InsideTester::Axis {
  int a = 0, u = 1, v = 2;  // ray along +a; (u, v) the projection plane
  struct Tri {
    Eigen::Vector2d p[3];  // projected corners, counter-clockwise
    Eigen::Vector3d n;     // plane normal (unnormalized) and offset for the hit
    double d = 0;
  };
  std::vector<Tri> tris;
  Eigen::Vector2d lo, cell;
  int nu = 1, nv = 1;
  std::vector<std::vector<int>> buckets;

  int bucket(double x, double lo_, double cell_, int n) const {
    return std::clamp(static_cast<int>(std::floor((x - lo_) / cell_)), 0, n - 1);
  }
};

namespace {

inline double edge_fn(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& p) {
  return (b.x() - a.x()) * (p.y() - a.y()) - (b.y() - a.y()) * (p.x() - a.x());
}

// Top-left fill rule for a counter-clockwise triangle: a point exactly on a
// shared edge belongs to exactly one of the two triangles sharing it, so a
// ray through an edge is counted once.
inline bool covers(const Eigen::Vector2d (&t)[3], const Eigen::Vector2d& p) {
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector2d& a = t[k];
    const Eigen::Vector2d& b = t[(k + 1) % 3];
    const double e = edge_fn(a, b, p);
    if (e < 0) return false;
    if (e == 0) {
      const bool top = a.y() == b.y() && b.x() < a.x();
      const bool left = b.y() < a.y();
      if (!(top || left)) return false;
    }
  }
  return true;
}

}  // namespace

InsideTester::InsideTester(const TriangleMesh& mesh, const std::string& what) {
  require_closed(mesh, what, "an inside test");
  const Eigen::AlignedBox3d box = bounding_box(mesh);
  const int nf = mesh.num_faces();
  const int side = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(nf) / 2.0)));
  for (int a = 0; a < 3; ++a) {
    auto ax = std::make_unique<Axis>();
    ax->a = a;
    ax->u = (a + 1) % 3;
    ax->v = (a + 2) % 3;
    ax->lo = Eigen::Vector2d(box.min()[ax->u], box.min()[ax->v]);
    const Eigen::Vector2d ext(box.max()[ax->u] - ax->lo.x(), box.max()[ax->v] - ax->lo.y());
    ax->nu = ax->nv = side;
    ax->cell = Eigen::Vector2d(std::max(ext.x(), 1e-300) / side, std::max(ext.y(), 1e-300) / side);
    ax->buckets.assign(static_cast<size_t>(side * side), {});
    for (int f = 0; f < nf; ++f) {
      Axis::Tri t;
      Eigen::Vector3d q[3];
      for (int k = 0; k < 3; ++k) {
        q[k] = mesh.V.row(mesh.F(f, k)).transpose();
        t.p[k] = Eigen::Vector2d(q[k][ax->u], q[k][ax->v]);
      }
      const double area2 = edge_fn(t.p[0], t.p[1], t.p[2]);
      if (area2 == 0) continue;  // parallel to the ray: never crossed
      if (area2 < 0) std::swap(t.p[1], t.p[2]);
      t.n = (q[1] - q[0]).cross(q[2] - q[0]);
      t.d = t.n.dot(q[0]);
      const int id = static_cast<int>(ax->tris.size());
      ax->tris.push_back(t);
      const double umin = std::min({t.p[0].x(), t.p[1].x(), t.p[2].x()}), umax = std::max({t.p[0].x(), t.p[1].x(), t.p[2].x()});
      const double vmin = std::min({t.p[0].y(), t.p[1].y(), t.p[2].y()}), vmax = std::max({t.p[0].y(), t.p[1].y(), t.p[2].y()});
      const int i0 = ax->bucket(umin, ax->lo.x(), ax->cell.x(), side), i1 = ax->bucket(umax, ax->lo.x(), ax->cell.x(), side);
      const int j0 = ax->bucket(vmin, ax->lo.y(), ax->cell.y(), side), j1 = ax->bucket(vmax, ax->lo.y(), ax->cell.y(), side);
      for (int i = i0; i <= i1; ++i)
        for (int j = j0; j <= j1; ++j) ax->buckets[static_cast<size_t>(i * side + j)].push_back(id);
    }
    axes_.push_back(std::move(ax));
  }
}

InsideTester::~InsideTester() = default;
InsideTester::InsideTester(InsideTester&&) noexcept = default;
InsideTester& InsideTester::operator=(InsideTester&&) noexcept = default;

int InsideTester::crossings(int axis, const Eigen::Vector3d& p) const {
  const Axis& ax = *axes_[static_cast<size_t>(axis)];
  const Eigen::Vector2d q(p[ax.u], p[ax.v]);
  if (q.x() < ax.lo.x() || q.y() < ax.lo.y() || q.x() > ax.lo.x() + ax.cell.x() * ax.nu ||
      q.y() > ax.lo.y() + ax.cell.y() * ax.nv)
    return 0;
  const int i = ax.bucket(q.x(), ax.lo.x(), ax.cell.x(), ax.nu), j = ax.bucket(q.y(), ax.lo.y(), ax.cell.y(), ax.nv);
  int count = 0;
  for (int id : ax.buckets[static_cast<size_t>(i * ax.nv + j)]) {
    const Axis::Tri& t = ax.tris[static_cast<size_t>(id)];
    if (!covers(t.p, q)) continue;
    // Plane n·x = d: solve for the coordinate along the ray.
    const double w = (t.d - t.n[ax.u] * p[ax.u] - t.n[ax.v] * p[ax.v]) / t.n[ax.a];
    if (w > p[ax.a]) ++count;
  }
  return count;
}

bool InsideTester::inside(const Eigen::Vector3d& p) const {
  int votes = 0;
  for (int a = 0; a < 3; ++a) votes += crossings(a, p) & 1;
  return votes >= 2;
}

std::vector<char> InsideTester::inside(const Vertices& points) const {
  std::vector<char> out(static_cast<size_t>(points.rows()));
  const auto n = static_cast<int64_t>(points.rows());
#pragma omp parallel for schedule(dynamic, 256)
  for (int64_t i = 0; i < n; ++i) out[static_cast<size_t>(i)] = inside(Eigen::Vector3d(points.row(i))) ? 1 : 0;
  return out;
}

Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                          const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

struct SurfaceDistance::Impl {
  const TriangleMesh* mesh = nullptr;
  PointIndex vertices;
  std::vector<std::vector<int>> faces_of;  // vertex → incident faces
  double longest_edge = 0;
  explicit Impl(const TriangleMesh& m) : mesh(&m), vertices(m.V), faces_of(static_cast<size_t>(m.num_vertices())) {
    for (int f = 0; f < m.num_faces(); ++f)
      for (int e = 0; e < 3; ++e) {
        faces_of[static_cast<size_t>(m.F(f, e))].push_back(f);
        longest_edge = std::max(longest_edge, (m.V.row(m.F(f, e)) - m.V.row(m.F(f, (e + 1) % 3))).norm());
      }
  }
};

SurfaceDistance::SurfaceDistance(const TriangleMesh& mesh) : impl_(std::make_unique<Impl>(mesh)) {}
SurfaceDistance::~SurfaceDistance() = default;
SurfaceDistance::SurfaceDistance(SurfaceDistance&&) noexcept = default;
SurfaceDistance& SurfaceDistance::operator=(SurfaceDistance&&) noexcept = default;

double SurfaceDistance::distance(const Eigen::Vector3d& p) const {
  const TriangleMesh& m = *impl_->mesh;
  double dv2 = 0;
  impl_->vertices.nearest(p, &dv2);
  double best2 = dv2;
  for (int v : impl_->vertices.within(p, std::sqrt(dv2) + impl_->longest_edge))
    for (int f : impl_->faces_of[static_cast<size_t>(v)]) {
      const Eigen::Vector3d q = closest_point_on_triangle(p, m.V.row(m.F(f, 0)).transpose(), m.V.row(m.F(f, 1)).transpose(),
                                                          m.V.row(m.F(f, 2)).transpose());
      best2 = std::min(best2, (q - p).squaredNorm());
    }
  return std::sqrt(best2);
}

double distance_to_mesh(const TriangleMesh& mesh, const Eigen::Vector3d& p) {
  double best = INFINITY;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d q = closest_point_on_triangle(p, mesh.V.row(mesh.F(f, 0)).transpose(),
                                                        mesh.V.row(mesh.F(f, 1)).transpose(),
                                                        mesh.V.row(mesh.F(f, 2)).transpose());
    best = std::min(best, (q - p).squaredNorm());
  }
  return std::sqrt(best);
}

}  // namespace fieldsense::geometry
