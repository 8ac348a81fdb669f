#include "fieldsense/blas.h"

#include <dlfcn.h>
#include <link.h>
#include <omp.h>

#include <climits>
#include <cstdlib>
#include <string>
#include <vector>

namespace fieldsense {
namespace {

std::string real_path(const char* path) {
  if (path == nullptr || *path == '\0') return {};
  char buf[PATH_MAX];
  if (::realpath(path, buf) != nullptr) return buf;
  return path;
}

template <typename Fn>
Fn lookup(const char* name) {
  // POSIX guarantees the object-to-function pointer round trip for dlsym.
  return reinterpret_cast<Fn>(::dlsym(RTLD_DEFAULT, name));
}

}  // namespace

BlasInfo blas_info() {
  BlasInfo info;
  void* dgemm = ::dlsym(RTLD_DEFAULT, "dgemm_");
  if (dgemm == nullptr) {
    info.vendor = "none loaded";
    info.threading = "unknown";
    return info;
  }
  Dl_info where{};
  if (::dladdr(dgemm, &where) != 0) info.library_path = real_path(where.dli_fname);

  using GetConfig = char* (*)();
  using GetInt = int (*)();
  if (auto get_config = lookup<GetConfig>("openblas_get_config")) {
    info.vendor = "OpenBLAS";
    info.config = get_config();
    if (auto get_parallel = lookup<GetInt>("openblas_get_parallel")) {
      switch (get_parallel()) {
        case 0: info.threading = "sequential"; break;
        case 1: info.threading = "pthreads"; break;
        case 2: info.threading = "openmp"; break;
        default: info.threading = "unknown";
      }
    }
    if (auto get_threads = lookup<GetInt>("openblas_get_num_threads")) info.threads = get_threads();
  } else if (lookup<void*>("bli_info_get_version_str") != nullptr) {
    info.vendor = "BLIS";
    info.threading = "unknown";
  } else if (lookup<void*>("mkl_get_max_threads") != nullptr) {
    info.vendor = "Intel MKL";
    info.threading = "unknown";
  } else {
    // The netlib reference BLAS exports nothing but the BLAS itself.
    info.vendor = "netlib reference BLAS";
    info.threading = "sequential";
    info.threads = 1;
  }
  return info;
}

std::string describe(const BlasInfo& info) {
  std::string s = info.vendor;
  if (!info.config.empty()) s += " [" + info.config + "]";
  s += " (" + info.threading;
  if (info.threads >= 0) s += ", " + std::to_string(info.threads) + (info.threads == 1 ? " thread" : " threads");
  s += ")";
  if (!info.library_path.empty()) s += " at " + info.library_path;
  return s;
}

bool set_blas_threads(int threads) {
  using SetInt = void (*)(int);
  if (auto set = lookup<SetInt>("openblas_set_num_threads")) {
    // OpenBLAS' OpenMP build implements this with omp_set_num_threads(),
    // which would silently cap every OpenMP loop of fieldsense at the BLAS
    // count. Keep the OpenMP setting: OpenBLAS stays at `threads` because
    // its thread count is checked before omp_get_max_threads() (docs/blas.md).
    const int omp_threads = omp_get_max_threads();
    set(threads);
    omp_set_num_threads(omp_threads);
    return true;
  }
  return false;
}

}  // namespace fieldsense
