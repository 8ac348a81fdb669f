// Graph distances on the model's graph (the pattern of its step matrix):
// the sparse filter's k-ring information pattern and the ensemble filter's
// localization.
#pragma once

#include <Eigen/SparseCore>
#include <vector>

namespace fieldsense::filter {
/// The symmetric adjacency of a graph given as a square sparse matrix's
/// pattern (graph + graphᵀ, no diagonal, explicit zeros included): each
/// vertex's neighbours, ascending. Throws InputError if not square.
std::vector<std::vector<int>> graph_adjacency(const Eigen::SparseMatrix<double>& graph);

/// The k-ring pattern of a graph given as a sparse matrix's pattern
/// (diagonal included): entry (i, j) iff the graph distance is ≤ k.
Eigen::SparseMatrix<double> ring_pattern(const Eigen::SparseMatrix<double>& graph, int k);

/// The same pattern with the graph distance (in edges) as each entry's
/// value: the diagonal stored as an explicit 0.
Eigen::SparseMatrix<double> ring_distances(const Eigen::SparseMatrix<double>& graph, int k);

}  // namespace fieldsense::filter
