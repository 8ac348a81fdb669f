#include <algorithm>
#include <vector>

#include "fieldsense/error.h"
#include "fieldsense/filter/ring_pattern.h"

namespace fieldsense::filter {

using SpMat = Eigen::SparseMatrix<double>;

SpMat ring_pattern(const SpMat& graph, int k) {
  const int n = static_cast<int>(graph.rows());
  if (graph.cols() != n) throw InputError("ring_pattern: the graph's matrix is not square");
  // The symmetric adjacency (pattern of graph + graphᵀ, no diagonal).
  std::vector<std::vector<int>> adj(static_cast<size_t>(n));
  for (int c = 0; c < n; ++c)
    for (SpMat::InnerIterator it(graph, c); it; ++it) {
      const int r = static_cast<int>(it.row());
      if (r == c) continue;
      adj[static_cast<size_t>(c)].push_back(r);
      adj[static_cast<size_t>(r)].push_back(c);
    }
  // A breadth-first search of depth k from every vertex (a stamp per
  // source marks the visited vertices): n × (ring size) work, no sparse
  // matrix products.
  std::vector<int> stamp(static_cast<size_t>(n), -1), outer(static_cast<size_t>(n) + 1, 0), inner, frontier, next;
  for (int j = 0; j < n; ++j) {
    const size_t first = inner.size();
    stamp[static_cast<size_t>(j)] = j;
    inner.push_back(j);
    frontier.assign(1, j);
    for (int d = 0; d < k && !frontier.empty(); ++d) {
      next.clear();
      for (int v : frontier)
        for (int w : adj[static_cast<size_t>(v)])
          if (stamp[static_cast<size_t>(w)] != j) {
            stamp[static_cast<size_t>(w)] = j;
            inner.push_back(w);
            next.push_back(w);
          }
      frontier.swap(next);
    }
    std::sort(inner.begin() + static_cast<std::ptrdiff_t>(first), inner.end());
    outer[static_cast<size_t>(j) + 1] = static_cast<int>(inner.size());
  }
  SpMat R(n, n);
  R.resizeNonZeros(static_cast<Eigen::Index>(inner.size()));
  std::copy(outer.begin(), outer.end(), R.outerIndexPtr());
  std::copy(inner.begin(), inner.end(), R.innerIndexPtr());
  std::fill(R.valuePtr(), R.valuePtr() + inner.size(), 1.0);
  return R;
}

}  // namespace fieldsense::filter
