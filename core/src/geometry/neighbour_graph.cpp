#include "fieldsense/geometry/neighbour_graph.h"

#include <algorithm>
#include <map>
#include <queue>
#include <unordered_map>

#include "fieldsense/error.h"

namespace fieldsense::geometry {

NeighbourGraph surface_graph(const TriangleMesh& mesh, const ControlPointSet& points) {
  const int nv = mesh.num_vertices();
  // Vertex adjacency with edge lengths (CSR).
  std::vector<std::vector<std::pair<int, double>>> adj(static_cast<size_t>(nv));
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int e = 0; e < 3; ++e) {
      const int a = mesh.F(f, e), b = mesh.F(f, (e + 1) % 3);
      if (a < b) {
        const double len = (mesh.V.row(a) - mesh.V.row(b)).norm();
        adj[static_cast<size_t>(a)].push_back({b, len});
        adj[static_cast<size_t>(b)].push_back({a, len});
      }
    }
  // Multi-source Dijkstra; ties broken by the smaller control-point index so
  // the regions are deterministic.
  std::vector<double> dist(static_cast<size_t>(nv), INFINITY);
  std::vector<int> label(static_cast<size_t>(nv), -1);
  using Item = std::tuple<double, int, int>;  // distance, label, vertex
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
    dist[vi] = d;
    for (const auto& [w, len] : adj[vi])
      if (label[static_cast<size_t>(w)] < 0) heap.emplace(d + len, l, w);
  }
  NeighbourGraph g;
  g.kind = NeighbourGraph::Kind::kSurface;
  g.measure = Eigen::VectorXd::Zero(points.size());
  const Eigen::VectorXd va = vertex_areas(mesh);
  for (int v = 0; v < nv; ++v)
    if (label[static_cast<size_t>(v)] >= 0) g.measure[label[static_cast<size_t>(v)]] += va[v];
  // Region boundaries: inside each face, the barycentric dual segment from
  // an edge's midpoint to the face centroid separates the edge's endpoints.
  std::map<std::pair<int, int>, double> boundary;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::RowVector3d centroid = (mesh.V.row(mesh.F(f, 0)) + mesh.V.row(mesh.F(f, 1)) + mesh.V.row(mesh.F(f, 2))) / 3.0;
    for (int e = 0; e < 3; ++e) {
      const int a = mesh.F(f, e), b = mesh.F(f, (e + 1) % 3);
      const int la = label[static_cast<size_t>(a)], lb = label[static_cast<size_t>(b)];
      if (la < 0 || lb < 0 || la == lb) continue;
      const Eigen::RowVector3d mid = 0.5 * (mesh.V.row(a) + mesh.V.row(b));
      boundary[{std::min(la, lb), std::max(la, lb)}] += (centroid - mid).norm();
    }
  }
  for (const auto& [ij, len] : boundary) {
    GraphEdge e;
    e.i = ij.first;
    e.j = ij.second;
    e.length = (points.p_WP.row(e.i) - points.p_WP.row(e.j)).norm();
    e.factor = len / e.length;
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
