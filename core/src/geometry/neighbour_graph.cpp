#include "fieldsense/geometry/neighbour_graph.h"

#include <algorithm>
#include <map>
#include <queue>
#include <unordered_map>

#include "fieldsense/error.h"

namespace fieldsense::geometry {

NeighbourGraph surface_graph(const TriangleMesh& mesh, const ControlPointSet& points) {
  const int nv = mesh.num_vertices();
  // Undirected vertex adjacency (boundary edges of open meshes included).
  std::vector<std::vector<int>> adj(static_cast<size_t>(nv));
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int e = 0; e < 3; ++e) {
      const int a = mesh.F(f, e), b = mesh.F(f, (e + 1) % 3);
      adj[static_cast<size_t>(a)].push_back(b);
      adj[static_cast<size_t>(b)].push_back(a);
    }
  for (auto& n : adj) {
    std::sort(n.begin(), n.end());
    n.erase(std::unique(n.begin(), n.end()), n.end());
  }
  // Region growing along mesh edges, each vertex claimed by the seed that
  // is closest in Euclidean distance among the fronts that reach it: on a
  // smooth surface these are the Voronoi cells of the control points
  // restricted to the surface, yet every region stays connected through the
  // mesh, so no region jumps across a thin gap. Ties: smaller point index.
  std::vector<int> label(static_cast<size_t>(nv), -1);
  using Item = std::tuple<double, int, int>;  // squared distance to the seed, label, vertex
  std::priority_queue<Item, std::vector<Item>, std::greater<>> heap;
  for (int i = 0; i < points.size(); ++i) {
    if (points.kind[static_cast<size_t>(i)] != PointKind::kSurface) continue;
    const int v = points.vertex_id[static_cast<size_t>(i)];
    if (v < 0 || v >= nv) throw InputError("surface graph: control point " + std::to_string(i) + " has vertex id " +
                                           std::to_string(v) + ", not a vertex of the mesh");
    heap.emplace(0.0, i, v);
  }
  while (!heap.empty()) {
    const auto [d, l, v] = heap.top();
    heap.pop();
    const auto vi = static_cast<size_t>(v);
    if (label[vi] >= 0) continue;
    label[vi] = l;
    for (int w : adj[vi])
      if (label[static_cast<size_t>(w)] < 0)
        heap.emplace((mesh.V.row(w) - points.p_WP.row(l)).squaredNorm(), l, w);
  }
  NeighbourGraph g;
  g.kind = NeighbourGraph::Kind::kSurface;
  g.measure = Eigen::VectorXd::Zero(points.size());
  const Eigen::VectorXd va = vertex_areas(mesh);
  for (int v = 0; v < nv; ++v)
    if (label[static_cast<size_t>(v)] >= 0) g.measure[label[static_cast<size_t>(v)]] += va[v];
  // Region boundaries: inside each face, the barycentric dual segment from
  // an edge's midpoint to the face centroid separates the edge's endpoints.
  // Summing the segments' in-surface normals (oriented from region i to j)
  // gives the integrated normal N_ij of the boundary, which a zigzag of fine
  // segments reproduces exactly (the normals telescope to the chord's), and
  // the two-point flux factor is (N_ij · d_ij/|d_ij|) / |d_ij|.
  std::map<std::pair<int, int>, Eigen::Vector3d> normal_sum;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d p0 = mesh.V.row(mesh.F(f, 0)).transpose(), p1 = mesh.V.row(mesh.F(f, 1)).transpose(),
                          p2 = mesh.V.row(mesh.F(f, 2)).transpose();
    const Eigen::Vector3d centroid = (p0 + p1 + p2) / 3.0;
    const Eigen::Vector3d nf = (p1 - p0).cross(p2 - p0).normalized();
    for (int e = 0; e < 3; ++e) {
      int a = mesh.F(f, e), b = mesh.F(f, (e + 1) % 3);
      int la = label[static_cast<size_t>(a)], lb = label[static_cast<size_t>(b)];
      if (la < 0 || lb < 0 || la == lb) continue;
      if (la > lb) {
        std::swap(a, b);
        std::swap(la, lb);
      }
      const Eigen::Vector3d mid = 0.5 * (mesh.V.row(a) + mesh.V.row(b)).transpose();
      Eigen::Vector3d n = (centroid - mid).cross(nf);  // |n| = segment length
      if (n.dot((mesh.V.row(b) - mesh.V.row(a)).transpose()) < 0) n = -n;
      auto [it, fresh] = normal_sum.try_emplace({la, lb}, Eigen::Vector3d::Zero());
      it->second += n;
    }
  }
  for (const auto& [ij, nsum] : normal_sum) {
    GraphEdge e;
    e.i = ij.first;
    e.j = ij.second;
    const Eigen::Vector3d d = (points.p_WP.row(e.j) - points.p_WP.row(e.i)).transpose();
    e.length = d.norm();
    const double flux_width = nsum.dot(d) / e.length;
    if (!(flux_width > 0)) continue;  // regions touching only at a corner, or against the line of centres
    e.factor = flux_width / e.length;
    g.edges.push_back(e);
  }
  return g;
}

NeighbourGraph lattice_graph(const std::vector<std::array<int, 3>>& ijk, const Eigen::Vector3d& h) {
  if (!(h.minCoeff() > 0) || !h.allFinite()) throw InputError("lattice graph: spacing must be finite and > 0");
  std::map<std::array<int, 3>, int> index;
  for (size_t p = 0; p < ijk.size(); ++p)
    if (!index.emplace(ijk[p], static_cast<int>(p)).second)
      throw InputError("lattice graph: points " + std::to_string(index[ijk[p]]) + " and " + std::to_string(p) +
                       " share lattice coordinates (" + std::to_string(ijk[p][0]) + ", " + std::to_string(ijk[p][1]) +
                       ", " + std::to_string(ijk[p][2]) + ")");
  NeighbourGraph g;
  g.kind = NeighbourGraph::Kind::kVolume;
  g.measure = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(ijk.size()), h.prod());
  for (size_t p = 0; p < ijk.size(); ++p)
    for (int a = 0; a < 3; ++a) {
      std::array<int, 3> q = ijk[p];
      ++q[static_cast<size_t>(a)];
      auto it = index.find(q);
      if (it == index.end()) continue;
      GraphEdge e;
      e.i = std::min(static_cast<int>(p), it->second);
      e.j = std::max(static_cast<int>(p), it->second);
      e.length = h[a];
      e.factor = h.prod() / (h[a] * h[a]);  // (face area) / spacing
      g.edges.push_back(e);
    }
  std::sort(g.edges.begin(), g.edges.end(), [](const GraphEdge& x, const GraphEdge& y) {
    return x.i < y.i || (x.i == y.i && x.j < y.j);
  });
  return g;
}

Eigen::SparseMatrix<double> graph_laplacian(const NeighbourGraph& g) {
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(g.edges.size() * 4);
  for (const GraphEdge& e : g.edges) {
    t.emplace_back(e.i, e.j, -e.factor);
    t.emplace_back(e.j, e.i, -e.factor);
    t.emplace_back(e.i, e.i, e.factor);
    t.emplace_back(e.j, e.j, e.factor);
  }
  Eigen::SparseMatrix<double> L(g.num_points(), g.num_points());
  L.setFromTriplets(t.begin(), t.end());
  return L;
}

}  // namespace fieldsense::geometry
