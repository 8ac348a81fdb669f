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

/// When `serial` (and not already inside a parallel region): for its
/// lifetime the calling thread's OpenMP regions run on one thread — the
/// team-size ICV set to 1 and the max-active-levels ICV to 0, both per
/// thread (data environment). The second is what stops regions with their
/// own `num_threads` clause: CHOLMOD's supernodal factorization (SuiteSparse
/// 5) zeroes and assembles supernodes in `num_threads(4)` regions, a team of
/// four on this 2-core machine that took 10 % of the default run's samples
/// in futex waits and wake-ups even under OMP_NUM_THREADS=1.
class ThreadScope {
 public:
  explicit ThreadScope(bool serial)
      : saved_threads_(omp_get_max_threads()), saved_levels_(omp_get_max_active_levels()), active_(serial && !omp_in_parallel()) {
    if (active_) {
      omp_set_num_threads(1);
      omp_set_max_active_levels(0);
    }
  }
  ~ThreadScope() {
    if (active_) {
      omp_set_max_active_levels(saved_levels_);
      omp_set_num_threads(saved_threads_);
    }
  }
  ThreadScope(const ThreadScope&) = delete;
  ThreadScope& operator=(const ThreadScope&) = delete;

 private:
  int saved_threads_, saved_levels_;
  bool active_;
};

}  // namespace fieldsense::detail
