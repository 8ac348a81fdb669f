#include "congruence.h"

#include <algorithm>
#include <cmath>

#include "fieldsense/error.h"

namespace fieldsense::filter::detail {

void congruence_lower(const SpMat& M, const RelabeledTranspose& Mt, const SpMat& S, const SpMat* extra, SpMat& out, Form form,
                      const std::vector<int>* perm, const std::vector<int>* inv) {
  const bool build = form != Form::kValues;
  const int last_pass = form == Form::kPattern ? 1 : 2;
  const int n = static_cast<int>(M.rows());  // column a of Mt (= Mᵀ): row a of M
  const auto col_of = [perm](int k) { return perm ? (*perm)[static_cast<size_t>(k)] : k; };
  const auto row_to = [inv](Eigen::Index i) { return inv ? (*inv)[static_cast<size_t>(i)] : static_cast<int>(i); };
  const int* tp = Mt.ptr.data();
  const int* tr = Mt.row.data();
  const double* tv = Mt.val.data();
  std::vector<std::vector<int>> rows(build ? static_cast<size_t>(n) : 0);
  // Pass 1 (build): the pattern; pass 2: the values.
  // `out` on the pattern gathered by pass 1, zero values.
  const auto make_pattern = [&] {
    std::vector<int> outer(static_cast<size_t>(n) + 1, 0);
    for (int j = 0; j < n; ++j) outer[static_cast<size_t>(j) + 1] = outer[static_cast<size_t>(j)] + static_cast<int>(rows[static_cast<size_t>(j)].size());
    out = SpMat(n, n);
    out.resizeNonZeros(outer[static_cast<size_t>(n)]);
    std::copy(outer.begin(), outer.end(), out.outerIndexPtr());
    for (int j = 0; j < n; ++j) std::copy(rows[static_cast<size_t>(j)].begin(), rows[static_cast<size_t>(j)].end(), out.innerIndexPtr() + outer[static_cast<size_t>(j)]);
    std::fill(out.valuePtr(), out.valuePtr() + outer[static_cast<size_t>(n)], 0.0);
    rows.clear();
  };
  for (int pass = build ? 1 : 2; pass <= last_pass; ++pass) {
    if (pass == 2 && build) make_pattern();
#pragma omp parallel
    {
      std::vector<double> tw(static_cast<size_t>(n), 0.0), yw(pass == 2 ? static_cast<size_t>(n) : 0, 0.0);
      std::vector<int> tmark(static_cast<size_t>(n), -1), ymark(pass == 1 ? static_cast<size_t>(n) : 0, -1), tl;
#pragma omp for schedule(dynamic, 32)
      for (int j = 0; j < n; ++j) {  // column j of the result: column col_of(j) of Mᵀ S M
        tl.clear();
        for (SpMat::InnerIterator mb(M, col_of(j)); mb; ++mb)
          for (SpMat::InnerIterator sa(S, static_cast<int>(mb.row())); sa; ++sa) {
            const auto a = static_cast<size_t>(sa.row());
            if (tmark[a] != j) tmark[a] = j, tw[a] = 0.0, tl.push_back(static_cast<int>(a));
            tw[a] += sa.value() * mb.value();
          }
        if (pass == 1) {
          std::vector<int>& r = rows[static_cast<size_t>(j)];
          for (int a : tl)
            for (int q = tp[a]; q < tp[a + 1] && tr[q] >= j; ++q) {
              const int i = tr[q];
              if (ymark[static_cast<size_t>(i)] != j) ymark[static_cast<size_t>(i)] = j, r.push_back(i);
            }
          if (extra)
            for (SpMat::InnerIterator e(*extra, col_of(j)); e; ++e) {
              const int i = row_to(e.row());
              if (i >= j && ymark[static_cast<size_t>(i)] != j) ymark[static_cast<size_t>(i)] = j, r.push_back(i);
            }
          std::sort(r.begin(), r.end());
          continue;
        }
        for (int a : tl) {
          const double ta = tw[static_cast<size_t>(a)];
          for (int q = tp[a]; q < tp[a + 1] && tr[q] >= j; ++q) yw[static_cast<size_t>(tr[q])] += tv[q] * ta;
        }
        const int* ri = out.innerIndexPtr();
        double* v = out.valuePtr();
        for (int p = out.outerIndexPtr()[j]; p < out.outerIndexPtr()[j + 1]; ++p) {
          v[p] = yw[static_cast<size_t>(ri[p])];
          yw[static_cast<size_t>(ri[p])] = 0.0;
        }
      }
    }
  }
  if (form == Form::kPattern) make_pattern();
}

std::vector<int> positions_in(const detail::SelectedInverse& Z, const detail::SelectedInverse& F, const std::string& what) {
  const int n = static_cast<int>(F.perm.size());
  const size_t nnzF = F.rowind.size();
  std::vector<int> start(static_cast<size_t>(n) + 1, 0), zrow(nnzF), slot(nnzF), out(nnzF, -1);
  const auto in_z = [&](int j, int p) {
    const int a = Z.inv_perm[static_cast<size_t>(F.perm[static_cast<size_t>(F.rowind[static_cast<size_t>(p)])])];
    const int b = Z.inv_perm[static_cast<size_t>(F.perm[static_cast<size_t>(j)])];
    return std::pair<int, int>(std::max(a, b), std::min(a, b));  // (row, column) of the lower triangle
  };
  for (int j = 0; j < n; ++j)
    for (int p = F.colptr[static_cast<size_t>(j)]; p < F.colptr[static_cast<size_t>(j) + 1]; ++p) ++start[static_cast<size_t>(in_z(j, p).second) + 1];
  for (int i = 0; i < n; ++i) start[static_cast<size_t>(i) + 1] += start[static_cast<size_t>(i)];
  std::vector<int> next(start.begin(), start.end() - 1), where(static_cast<size_t>(n), -1);
  for (int j = 0; j < n; ++j)
    for (int p = F.colptr[static_cast<size_t>(j)]; p < F.colptr[static_cast<size_t>(j) + 1]; ++p) {
      const auto [r, col] = in_z(j, p);
      const int e = next[static_cast<size_t>(col)]++;
      zrow[static_cast<size_t>(e)] = r, slot[static_cast<size_t>(e)] = p;
    }
  for (int col = 0; col < n; ++col) {
    const int q0 = Z.colptr[static_cast<size_t>(col)], q1 = Z.colptr[static_cast<size_t>(col) + 1];
    for (int q = q0; q < q1; ++q) where[static_cast<size_t>(Z.rowind[static_cast<size_t>(q)])] = q;
    for (int e = start[static_cast<size_t>(col)]; e < start[static_cast<size_t>(col) + 1]; ++e) {
      const int q = where[static_cast<size_t>(zrow[static_cast<size_t>(e)])];
      if (q < 0) throw InternalError(what + " misses an entry of F");
      out[static_cast<size_t>(slot[static_cast<size_t>(e)])] = q;
    }
    for (int q = q0; q < q1; ++q) where[static_cast<size_t>(Z.rowind[static_cast<size_t>(q)])] = -1;
  }
  return out;
}

SpMat padded(const SpMat& A, const SpMat& P) {
  SpMat B = A + 0.0 * P;
  B.makeCompressed();
  return B;
}

}  // namespace fieldsense::filter::detail
