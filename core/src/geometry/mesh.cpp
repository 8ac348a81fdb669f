#include "fieldsense/geometry/mesh.h"

#include <algorithm>
#include <unordered_map>

#include "fieldsense/error.h"

namespace fieldsense::geometry {
namespace {

inline Eigen::Vector3d row(const Vertices& V, int i) { return V.row(i).transpose(); }

}  // namespace

MeshTopology analyze_topology(const TriangleMesh& mesh) {
  MeshTopology t;
  // Directed edge (a,b) packed into 64 bits; count uses of each undirected
  // edge and of each direction.
  struct Count {
    int forward = 0;
    int backward = 0;
  };
  std::unordered_map<uint64_t, Count> edges;
  edges.reserve(static_cast<size_t>(mesh.num_faces()) * 2);
  std::vector<char> used(static_cast<size_t>(mesh.num_vertices()), 0);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    for (int e = 0; e < 3; ++e) {
      const int a = mesh.F(f, e), b = mesh.F(f, (e + 1) % 3);
      used[static_cast<size_t>(a)] = 1;
      const uint64_t lo = static_cast<uint32_t>(std::min(a, b)), hi = static_cast<uint32_t>(std::max(a, b));
      Count& c = edges[(lo << 32) | hi];
      (a < b ? c.forward : c.backward)++;
    }
  }
  for (const auto& [key, c] : edges) {
    const int n = c.forward + c.backward;
    if (n == 1) ++t.boundary_edges;
    else if (n > 2) ++t.non_manifold_edges;
    else if (c.forward != 1) ++t.inconsistent_edges;
  }
  t.isolated_vertices = std::count(used.begin(), used.end(), 0);
  return t;
}

void require_closed(const TriangleMesh& mesh, const std::string& what, const std::string& operation) {
  const MeshTopology t = analyze_topology(mesh);
  if (!t.closed())
    throw InputError(what + ": " + operation + " needs a closed, consistently oriented two-manifold mesh, but it has " +
                     std::to_string(t.boundary_edges) + " boundary edges, " + std::to_string(t.non_manifold_edges) +
                     " non-manifold edges and " + std::to_string(t.inconsistent_edges) +
                     " inconsistently oriented edges");
}

Eigen::AlignedBox3d bounding_box(const TriangleMesh& mesh) {
  Eigen::AlignedBox3d box;
  for (int i = 0; i < mesh.num_vertices(); ++i) box.extend(row(mesh.V, i));
  return box;
}

Eigen::VectorXd face_areas(const TriangleMesh& mesh) {
  Eigen::VectorXd a(mesh.num_faces());
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d p0 = row(mesh.V, mesh.F(f, 0)), p1 = row(mesh.V, mesh.F(f, 1)), p2 = row(mesh.V, mesh.F(f, 2));
    a[f] = 0.5 * (p1 - p0).cross(p2 - p0).norm();
  }
  return a;
}

Eigen::VectorXd vertex_areas(const TriangleMesh& mesh) {
  Eigen::VectorXd va = Eigen::VectorXd::Zero(mesh.num_vertices());
  const Eigen::VectorXd fa = face_areas(mesh);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int e = 0; e < 3; ++e) va[mesh.F(f, e)] += fa[f] / 3.0;
  return va;
}

Vertices vertex_normals(const TriangleMesh& mesh) {
  Vertices n = Vertices::Zero(mesh.num_vertices(), 3);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d p0 = row(mesh.V, mesh.F(f, 0)), p1 = row(mesh.V, mesh.F(f, 1)), p2 = row(mesh.V, mesh.F(f, 2));
    const Eigen::Vector3d an = (p1 - p0).cross(p2 - p0);  // 2·area·unit normal
    for (int e = 0; e < 3; ++e) n.row(mesh.F(f, e)) += an.transpose();
  }
  for (int i = 0; i < n.rows(); ++i) {
    const double len = n.row(i).norm();
    if (len > 0) n.row(i) /= len;
  }
  return n;
}

double signed_volume(const TriangleMesh& mesh) {
  double v = 0;
  for (int f = 0; f < mesh.num_faces(); ++f)
    v += row(mesh.V, mesh.F(f, 0)).dot(row(mesh.V, mesh.F(f, 1)).cross(row(mesh.V, mesh.F(f, 2))));
  return v / 6.0;
}

double surface_area(const TriangleMesh& mesh) { return face_areas(mesh).sum(); }

int64_t drop_degenerate_faces(TriangleMesh& mesh, double rel_tol) {
  std::vector<int> keep;
  keep.reserve(static_cast<size_t>(mesh.num_faces()));
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const int a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
    if (a == b || b == c || a == c) continue;
    const Eigen::Vector3d p0 = row(mesh.V, a), p1 = row(mesh.V, b), p2 = row(mesh.V, c);
    const double cross2 = (p1 - p0).cross(p2 - p0).squaredNorm();
    const double longest2 = std::max({(p1 - p0).squaredNorm(), (p2 - p1).squaredNorm(), (p0 - p2).squaredNorm()});
    if (!(cross2 > rel_tol * longest2 * longest2)) continue;
    keep.push_back(f);
  }
  const int64_t dropped = mesh.num_faces() - static_cast<int64_t>(keep.size());
  if (dropped > 0) {
    Faces F(static_cast<Eigen::Index>(keep.size()), 3);
    for (size_t k = 0; k < keep.size(); ++k) F.row(static_cast<Eigen::Index>(k)) = mesh.F.row(keep[k]);
    mesh.F = std::move(F);
  }
  return dropped;
}

}  // namespace fieldsense::geometry
