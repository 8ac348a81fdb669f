// Reference: the setup script's contract (docs/blas.md) — CHOLMOD must call
// OpenBLAS' OpenMP build, never the netlib reference or the pthreads build.
#include "fieldsense/blas.h"

#include <gtest/gtest.h>
#include <omp.h>

namespace fieldsense {
namespace {

TEST(Blas, LoadedBlasIsOpenBlasOpenMpBuild) {
  const BlasInfo info = blas_info();
  EXPECT_EQ(info.vendor, "OpenBLAS") << describe(info);
  EXPECT_EQ(info.threading, "openmp") << describe(info);
  EXPECT_NE(info.library_path.find("openblas-openmp"), std::string::npos) << describe(info);
}

TEST(Blas, ThreadCountIsSetExplicitly) {
  ASSERT_TRUE(set_blas_threads(2));
  EXPECT_EQ(blas_info().threads, 2);
  ASSERT_TRUE(set_blas_threads(1));
  EXPECT_EQ(blas_info().threads, 1);
  EXPECT_NE(describe(blas_info()).find("1 thread)"), std::string::npos);
}

// OpenBLAS' OpenMP build sets omp_set_num_threads() inside
// openblas_set_num_threads(); fieldsense's own OpenMP loops must keep their
// threads, and BLAS must stay serial inside and outside parallel regions.
TEST(Blas, SettingBlasThreadsKeepsOpenMpThreads) {
  omp_set_num_threads(2);
  ASSERT_TRUE(set_blas_threads(1));
  EXPECT_EQ(omp_get_max_threads(), 2);
  EXPECT_EQ(blas_info().threads, 1);
  int team = 0;
#pragma omp parallel
  {
#pragma omp single
    team = omp_get_num_threads();
  }
  EXPECT_EQ(team, 2);
  EXPECT_EQ(blas_info().threads, 1);
}

}  // namespace
}  // namespace fieldsense
