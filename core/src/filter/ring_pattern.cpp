#include <algorithm>
#include <vector>

#include "fieldsense/error.h"
#include "fieldsense/filter/ring_pattern.h"

namespace fieldsense::filter {

using SpMat = Eigen::SparseMatrix<double>;

std::vector<std::vector<int>> graph_adjacency(const SpMat& graph) {
  const int n = static_cast<int>(graph.rows());
  if (graph.cols() != n) throw InputError("graph_adjacency: the graph's matrix is not square");
  std::vector<std::vector<int>> adj(static_cast<size_t>(n));
  for (int c = 0; c < graph.outerSize(); ++c)
    for (SpMat::InnerIterator it(graph, c); it; ++it) {
      const int r = static_cast<int>(it.row());
      if (r == c) continue;
      adj[static_cast<size_t>(c)].push_back(r);
      adj[static_cast<size_t>(r)].push_back(c);
    }
  for (auto& v : adj) {
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
  }
  return adj;
}

SpMat ring_distances(const SpMat& graph, int k) {
  const std::vector<std::vector<int>> adj = graph_adjacency(graph);
  const int n = static_cast<int>(adj.size());
  // A breadth-first search of depth k from every vertex (a stamp per
  // source marks the visited vertices): n × (ring size) work, no sparse
  // matrix products.
  std::vector<int> stamp(static_cast<size_t>(n), -1), outer(static_cast<size_t>(n) + 1, 0), frontier, next;
  std::vector<std::pair<int, int>> found;  // (vertex, distance) of one column
  std::vector<int> inner;
  std::vector<double> dist;
  for (int j = 0; j < n; ++j) {
    found.assign(1, {j, 0});
    stamp[static_cast<size_t>(j)] = j;
    frontier.assign(1, j);
    for (int d = 1; d <= k && !frontier.empty(); ++d) {
      next.clear();
      for (int v : frontier)
        for (int w : adj[static_cast<size_t>(v)])
          if (stamp[static_cast<size_t>(w)] != j) {
            stamp[static_cast<size_t>(w)] = j;
            found.emplace_back(w, d);
            next.push_back(w);
          }
      frontier.swap(next);
    }
    std::sort(found.begin(), found.end());
    for (const auto& [w, d] : found) inner.push_back(w), dist.push_back(d);
    outer[static_cast<size_t>(j) + 1] = static_cast<int>(inner.size());
  }
  SpMat R(n, n);
  R.resizeNonZeros(static_cast<Eigen::Index>(inner.size()));
  std::copy(outer.begin(), outer.end(), R.outerIndexPtr());
  std::copy(inner.begin(), inner.end(), R.innerIndexPtr());
  std::copy(dist.begin(), dist.end(), R.valuePtr());
  return R;
}

SpMat ring_pattern(const SpMat& graph, int k) {
  SpMat R = ring_distances(graph, k);
  std::fill(R.valuePtr(), R.valuePtr() + R.nonZeros(), 1.0);
  return R;
}

}  // namespace fieldsense::filter
