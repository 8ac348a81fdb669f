#include "block_tridiagonal_lu.h"

#include <Eigen/LU>
#include <algorithm>
#include <cstring>
#include <deque>

#include "dense_blas.h"
#include "sparse_equal.h"
#include "fieldsense/filter/ring_pattern.h"

namespace fieldsense::filter::detail {
namespace {

using SpMat = Eigen::SparseMatrix<double>;

// Levels are merged until a block holds this many rows: below it the GEMMs
// run far from the machine's rate, above it the solve does more work.
constexpr int kMinBlock = 64;
// Columns per task of a solve (one thread's GEMM panel).
constexpr Eigen::Index kChunk = 256;
// A Schur complement block whose reciprocal condition estimate is below
// this is refused (the caller falls back to a pivoting sparse LU).
constexpr double kMinRcond = 1e-10;

// M's graph (its symmetric off-diagonal pattern) as CSR.
void adjacency(const SpMat& M, std::vector<int>& ptr, std::vector<int>& adj) {
  const std::vector<std::vector<int>> nb = graph_adjacency(M);
  ptr.assign(nb.size() + 1, 0);
  adj.clear();
  for (size_t i = 0; i < nb.size(); ++i) {
    adj.insert(adj.end(), nb[i].begin(), nb[i].end());
    ptr[i + 1] = static_cast<int>(adj.size());
  }
}

// Breadth-first levels from `root` over the unvisited vertices; returns
// them in order (level[k] lists the vertices at distance k).
std::vector<std::vector<int>> levels_from(int root, const std::vector<int>& ptr, const std::vector<int>& adj,
                                          std::vector<int>& mark, int stamp) {
  std::vector<std::vector<int>> levels{{root}};
  mark[static_cast<size_t>(root)] = stamp;
  while (true) {
    std::vector<int> next;
    for (int v : levels.back())
      for (int e = ptr[static_cast<size_t>(v)]; e < ptr[static_cast<size_t>(v) + 1]; ++e) {
        const int w = adj[static_cast<size_t>(e)];
        if (mark[static_cast<size_t>(w)] != stamp) {
          mark[static_cast<size_t>(w)] = stamp;
          next.push_back(w);
        }
      }
    if (next.empty()) return levels;
    levels.push_back(std::move(next));
  }
}

// The levels of one connected component from a pseudo-peripheral vertex
// (George & Liu): restart from a least-connected vertex of the last level
// while the depth grows.
std::vector<std::vector<int>> component_levels(int seed, const std::vector<int>& ptr, const std::vector<int>& adj,
                                               std::vector<int>& mark, int& stamp) {
  auto degree = [&](int v) { return ptr[static_cast<size_t>(v) + 1] - ptr[static_cast<size_t>(v)]; };
  std::vector<std::vector<int>> best = levels_from(seed, ptr, adj, mark, ++stamp);
  for (int tries = 0; tries < 8; ++tries) {
    const auto& last = best.back();
    const int root = *std::min_element(last.begin(), last.end(), [&](int a, int b) { return degree(a) < degree(b); });
    auto levels = levels_from(root, ptr, adj, mark, ++stamp);
    if (levels.size() <= best.size()) break;
    best = std::move(levels);
  }
  return best;
}

}  // namespace

bool BlockTridiagonalLu::is_of(const SpMat& M) const { return valid_ && same_matrix(M, of_); }

bool BlockTridiagonalLu::factor(const SpMat& M) {
  valid_ = false;
  s_inv_.clear(), g_.clear(), h_.clear(), order_.clear(), start_.clear();
  const int n = static_cast<int>(M.rows());
  if (M.cols() != n) return false;
  of_ = M;
  of_.makeCompressed();
  std::vector<int> ptr, adj;
  adjacency(of_, ptr, adj);

  // The order: the components one after the other, each by its levels;
  // consecutive levels merged into blocks of at least kMinBlock rows.
  std::vector<int> mark(static_cast<size_t>(n), 0), done(static_cast<size_t>(n), 0);
  int stamp = 0;
  start_.push_back(0);
  int open = 0;  // rows in the block being filled
  for (int s = 0; s < n; ++s) {
    if (done[static_cast<size_t>(s)]) continue;
    for (const auto& level : component_levels(s, ptr, adj, mark, stamp)) {
      for (int v : level) {
        order_.push_back(v);
        done[static_cast<size_t>(v)] = 1;
      }
      open += static_cast<int>(level.size());
      if (open >= kMinBlock) {
        start_.push_back(static_cast<int>(order_.size()));
        open = 0;
      }
    }
  }
  if (open > 0) start_.push_back(n);
  const int N = blocks();

  // The blocks of the permuted M: diagonal D_i, sub A_{i,i−1}, super A_{i,i+1}.
  std::vector<int> pos(static_cast<size_t>(n)), blk(static_cast<size_t>(n));
  for (int a = 0; a < n; ++a) pos[static_cast<size_t>(order_[static_cast<size_t>(a)])] = a;
  for (int i = 0; i < N; ++i)
    for (int a = start_[static_cast<size_t>(i)]; a < start_[static_cast<size_t>(i) + 1]; ++a) blk[static_cast<size_t>(a)] = i;
  auto size_of = [&](int i) { return start_[static_cast<size_t>(i) + 1] - start_[static_cast<size_t>(i)]; };
  std::vector<Eigen::MatrixXd> D(static_cast<size_t>(N)), L(static_cast<size_t>(N)), U(static_cast<size_t>(N));
  for (int i = 0; i < N; ++i) {
    D[static_cast<size_t>(i)].setZero(size_of(i), size_of(i));
    if (i > 0) L[static_cast<size_t>(i)].setZero(size_of(i), size_of(i - 1));
    if (i + 1 < N) U[static_cast<size_t>(i)].setZero(size_of(i), size_of(i + 1));
  }
  for (int c = 0; c < n; ++c)
    for (SpMat::InnerIterator it(of_, c); it; ++it) {
      const int a = pos[static_cast<size_t>(it.row())], b = pos[static_cast<size_t>(c)];
      const int bi = blk[static_cast<size_t>(a)], bj = blk[static_cast<size_t>(b)];
      const int ra = a - start_[static_cast<size_t>(bi)], rb = b - start_[static_cast<size_t>(bj)];
      if (bi == bj)
        D[static_cast<size_t>(bi)](ra, rb) = it.value();
      else if (bj == bi - 1)
        L[static_cast<size_t>(bi)](ra, rb) = it.value();
      else if (bj == bi + 1)
        U[static_cast<size_t>(bi)](ra, rb) = it.value();
      else
        return false;  // not reachable: levels couple only neighbours
    }
  if (!of_.coeffs().allFinite()) return false;

  // Block LU without pivoting across blocks: S_0 = D_0,
  // S_{i+1} = D_{i+1} − A_{i+1,i} S_i⁻¹ A_{i,i+1}; each S_i by a pivoted LU.
  s_inv_.resize(static_cast<size_t>(N));
  g_.resize(static_cast<size_t>(N));
  h_.resize(static_cast<size_t>(N));
  Eigen::MatrixXd S = D[0];
  for (int i = 0; i < N; ++i) {
    const Eigen::PartialPivLU<Eigen::MatrixXd> lu(S);
    if (!(lu.rcond() >= kMinRcond)) return false;
    s_inv_[static_cast<size_t>(i)] = lu.inverse();
    if (i + 1 < N) {
      h_[static_cast<size_t>(i)].noalias() = s_inv_[static_cast<size_t>(i)] * U[static_cast<size_t>(i)];
      g_[static_cast<size_t>(i) + 1].noalias() = L[static_cast<size_t>(i) + 1] * s_inv_[static_cast<size_t>(i)];
      S = D[static_cast<size_t>(i) + 1];
      S.noalias() -= L[static_cast<size_t>(i) + 1] * h_[static_cast<size_t>(i)];
    }
  }
  valid_ = true;
  return true;
}

int BlockTridiagonalLu::largest_block() const {
  int m = 0;
  for (int i = 0; i < blocks(); ++i) m = std::max(m, start_[static_cast<size_t>(i) + 1] - start_[static_cast<size_t>(i)]);
  return m;
}

double BlockTridiagonalLu::solve_flops(Eigen::Index columns) const {
  double per_column = 0;
  for (int i = 0; i < blocks(); ++i) {
    const double ni = static_cast<double>(s_inv_[static_cast<size_t>(i)].rows());
    per_column += 2 * ni * ni + 2 * static_cast<double>(g_[static_cast<size_t>(i)].size()) +
                  2 * static_cast<double>(h_[static_cast<size_t>(i)].size());
  }
  return per_column * static_cast<double>(columns);
}

void BlockTridiagonalLu::solve_in_place(Eigen::MatrixXd& B) const {
  const int N = blocks();
  const Eigen::Index n = B.rows(), cols = B.cols();
  const int ldb = static_cast<int>(std::max<Eigen::Index>(n, 1));
  const Eigen::Index chunks = (cols + kChunk - 1) / kChunk;
  const int widest = largest_block();
#pragma omp parallel
  {
    std::vector<double> tmp(static_cast<size_t>(widest) * static_cast<size_t>(kChunk));
#pragma omp for schedule(dynamic)
    for (Eigen::Index t = 0; t < chunks; ++t) {
      const Eigen::Index c0 = t * kChunk;
      const int w = static_cast<int>(std::min(kChunk, cols - c0));
      auto rows = [&](int i) { return B.data() + c0 * n + start_[static_cast<size_t>(i)]; };
      // Forward: Y_i = B_i − G_i Y_{i−1}.
      for (int i = 1; i < N; ++i) {
        const auto& G = g_[static_cast<size_t>(i)];
        blas::gemm_raw('N', 'N', static_cast<int>(G.rows()), w, static_cast<int>(G.cols()), -1.0, G.data(),
                       static_cast<int>(G.rows()), rows(i - 1), ldb, 1.0, rows(i), ldb);
      }
      // Back: X_i = S_i⁻¹ Y_i − H_i X_{i+1}.
      for (int i = N - 1; i >= 0; --i) {
        const auto& Si = s_inv_[static_cast<size_t>(i)];
        const int ni = static_cast<int>(Si.rows());
        blas::gemm_raw('N', 'N', ni, w, ni, 1.0, Si.data(), ni, rows(i), ldb, 0.0, tmp.data(), ni);
        if (i + 1 < N) {
          const auto& H = h_[static_cast<size_t>(i)];
          blas::gemm_raw('N', 'N', ni, w, static_cast<int>(H.cols()), -1.0, H.data(), ni, rows(i + 1), ldb, 1.0,
                         tmp.data(), ni);
        }
        for (int c = 0; c < w; ++c)
          std::memcpy(rows(i) + static_cast<Eigen::Index>(c) * n, tmp.data() + static_cast<size_t>(c) * static_cast<size_t>(ni),
                      static_cast<size_t>(ni) * sizeof(double));
      }
    }
  }
}

}  // namespace fieldsense::filter::detail
