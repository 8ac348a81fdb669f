// The k-ring pattern of a graph: the sparse filter's information pattern.
#pragma once

#include <Eigen/SparseCore>

namespace fieldsense::filter {
/// The k-ring pattern of a graph given as a sparse matrix's pattern
/// (diagonal included): entry (i, j) iff the graph distance is ≤ k.
Eigen::SparseMatrix<double> ring_pattern(const Eigen::SparseMatrix<double>& graph, int k);

}  // namespace fieldsense::filter
