// Which kernels run on more than one thread. On small problems an OpenMP
// team costs more than it gives — and on a loaded 2-core machine (two
// ctest jobs, two runs at once) a team member waiting for a busy core
// stalls the whole region: the small scenario's run took 111 s with two
// threads beside another busy process and 2.4 s with one. The filter's
// predict/update kernels therefore run on one thread below
// `kSerialBelow` state variables (the team's nthreads ICV set to 1 for the
// call, which CHOLMOD's and OpenBLAS' OpenMP regions follow too), and
// keep the caller's setting above (docs/filter.md "Threads").
#pragma once

#include <omp.h>

namespace fieldsense::detail {

inline constexpr int kSerialBelow = 8000;

/// Sets the calling thread's OpenMP team size to 1 for its lifetime when
/// `serial` (and not already inside a parallel region); restores it after.
class ThreadScope {
 public:
  explicit ThreadScope(bool serial) : saved_(omp_get_max_threads()), active_(serial && saved_ > 1 && !omp_in_parallel()) {
    if (active_) omp_set_num_threads(1);
  }
  ~ThreadScope() {
    if (active_) omp_set_num_threads(saved_);
  }
  ThreadScope(const ThreadScope&) = delete;
  ThreadScope& operator=(const ThreadScope&) = delete;

 private:
  int saved_;
  bool active_;
};

}  // namespace fieldsense::detail
