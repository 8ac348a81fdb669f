// Which BLAS CHOLMOD actually calls at run time, and its thread count.
// CHOLMOD's supernodal factorization runs at the speed of that BLAS
// (docs/blas.md): fieldsense wants OpenBLAS' OpenMP build at one thread.
#pragma once

#include <string>

namespace fieldsense {

struct BlasInfo {
  std::string library_path;  ///< resolved path of the loaded libblas.so.3 (or libopenblas)
  std::string vendor;        ///< "OpenBLAS", "netlib reference BLAS", ...
  std::string config;        ///< OpenBLAS' own openblas_get_config(), if any
  std::string threading;     ///< "openmp", "pthreads", "sequential" or "unknown"
  int threads = -1;          ///< current BLAS thread count, -1 if unknown
};

/// Inspects the process: which shared object provides the BLAS symbols
/// (dgemm_) and, for OpenBLAS, its build and thread settings.
BlasInfo blas_info();

/// One-line description, e.g. "OpenBLAS 0.3.21 (openmp, 1 thread) at /usr/lib/...".
std::string describe(const BlasInfo& info);

/// Sets the BLAS thread count where the BLAS allows it (OpenBLAS).
/// Returns false if the loaded BLAS has no such control. fieldsense gets its
/// parallelism from OpenMP above BLAS, so the runner calls this with 1.
/// The OpenMP thread count (omp_get_max_threads) is left as it was.
bool set_blas_threads(int threads);

}  // namespace fieldsense
