// The few BLAS/LAPACK kernels the supernodal loops call on column-major
// Eigen blocks (the BLAS CHOLMOD uses: OpenBLAS' AVX2 kernels are several
// times faster than Eigen's portable ones in this build). Private to core.
#pragma once

#include <Eigen/Core>
#include <cstddef>

extern "C" {
void dgemm_(const char* ta, const char* tb, const int* m, const int* n, const int* k, const double* alpha,
            const double* a, const int* lda, const double* b, const int* ldb, const double* beta, double* c,
            const int* ldc, std::size_t, std::size_t);
void dsymm_(const char* side, const char* uplo, const int* m, const int* n, const double* alpha, const double* a,
            const int* lda, const double* b, const int* ldb, const double* beta, double* c, const int* ldc,
            std::size_t, std::size_t);
void dtrmm_(const char* side, const char* uplo, const char* ta, const char* diag, const int* m, const int* n,
            const double* alpha, const double* a, const int* lda, double* b, const int* ldb, std::size_t,
            std::size_t, std::size_t, std::size_t);
void dtrsm_(const char* side, const char* uplo, const char* ta, const char* diag, const int* m, const int* n,
            const double* alpha, const double* a, const int* lda, double* b, const int* ldb, std::size_t,
            std::size_t, std::size_t, std::size_t);
void dsyrk_(const char* uplo, const char* trans, const int* n, const int* k, const double* alpha, const double* a,
            const int* lda, const double* beta, double* c, const int* ldc, std::size_t, std::size_t);
void dpotrf_(const char* uplo, const int* n, double* a, const int* lda, int* info, std::size_t);
}

namespace fieldsense::filter::detail::blas {

using Mat = Eigen::MatrixXd;
inline int ld(const Mat& a) { return a.rows() > 0 ? static_cast<int>(a.rows()) : 1; }

/// C = alpha · op(A) op(B) + beta · C (C sized by the caller).
inline void gemm(char ta, char tb, double alpha, const Mat& A, const Mat& B, double beta, Mat& C) {
  const int m = static_cast<int>(C.rows()), n = static_cast<int>(C.cols());
  const int k = static_cast<int>(ta == 'N' ? A.cols() : A.rows());
  if (m == 0 || n == 0) return;
  const int lda = ld(A), ldb = ld(B), ldc = ld(C);
  dgemm_(&ta, &tb, &m, &n, &k, &alpha, A.data(), &lda, B.data(), &ldb, &beta, C.data(), &ldc, 1, 1);
}

/// C = alpha · op(A) op(B) + beta · C on raw column-major storage (blocks
/// of larger matrices: each with its leading dimension).
inline void gemm_raw(char ta, char tb, int m, int n, int k, double alpha, const double* A, int lda, const double* B,
                     int ldb, double beta, double* C, int ldc) {
  if (m == 0 || n == 0) return;
  dgemm_(&ta, &tb, &m, &n, &k, &alpha, A, &lda, B, &ldb, &beta, C, &ldc, 1, 1);
}

/// The lower triangle of C = alpha · A Aᵀ + beta · C (C n × n sized by the caller).
inline void syrk_lower(double alpha, const Mat& A, double beta, Mat& C) {
  const int n = static_cast<int>(C.rows()), k = static_cast<int>(A.cols());
  if (n == 0) return;
  const char uplo = 'L', trans = 'N';
  const int lda = ld(A), ldc = ld(C);
  dsyrk_(&uplo, &trans, &n, &k, &alpha, A.data(), &lda, &beta, C.data(), &ldc, 1, 1);
}

/// The lower triangle of C = alpha · Aᵀ A + beta · C (A k × n, C n × n sized by the caller).
inline void syrk_lower_transposed(double alpha, const Mat& A, double beta, Mat& C) {
  const int n = static_cast<int>(C.rows()), k = static_cast<int>(A.rows());
  if (n == 0) return;
  const char uplo = 'L', trans = 'T';
  const int lda = ld(A), ldc = ld(C);
  dsyrk_(&uplo, &trans, &n, &k, &alpha, A.data(), &lda, &beta, C.data(), &ldc, 1, 1);
}

/// C = alpha · A B + beta · C, A symmetric (its lower triangle is read).
inline void symm_left_lower(double alpha, const Mat& A, const Mat& B, double beta, Mat& C) {
  const int m = static_cast<int>(C.rows()), n = static_cast<int>(C.cols());
  if (m == 0 || n == 0) return;
  const char side = 'L', uplo = 'L';
  const int lda = ld(A), ldb = ld(B), ldc = ld(C);
  dsymm_(&side, &uplo, &m, &n, &alpha, A.data(), &lda, B.data(), &ldb, &beta, C.data(), &ldc, 1, 1);
}

/// B = alpha · op(T) B (side 'L') or alpha · B op(T) (side 'R'), T lower triangular.
inline void trmm_lower(char side, char ta, double alpha, const Mat& T, Mat& B) {
  const int m = static_cast<int>(B.rows()), n = static_cast<int>(B.cols());
  if (m == 0 || n == 0) return;
  const char uplo = 'L', diag = 'N';
  const int lda = ld(T), ldb = ld(B);
  dtrmm_(&side, &uplo, &ta, &diag, &m, &n, &alpha, T.data(), &lda, B.data(), &ldb, 1, 1, 1, 1);
}

/// B = alpha · op(T)⁻¹ B (side 'L') or alpha · B op(T)⁻¹ (side 'R'), T lower triangular.
inline void trsm_lower(char side, char ta, double alpha, const Mat& T, Mat& B) {
  const int m = static_cast<int>(B.rows()), n = static_cast<int>(B.cols());
  if (m == 0 || n == 0) return;
  const char uplo = 'L', diag = 'N';
  const int lda = ld(T), ldb = ld(B);
  dtrsm_(&side, &uplo, &ta, &diag, &m, &n, &alpha, T.data(), &lda, B.data(), &ldb, 1, 1, 1, 1);
}

/// In-place Cholesky A = L Lᵀ of the lower triangle; false if A is not
/// positive definite.
inline bool potrf_lower(Mat& A) {
  const int n = static_cast<int>(A.rows());
  if (n == 0) return true;
  const char uplo = 'L';
  const int lda = ld(A);
  int info = 0;
  dpotrf_(&uplo, &n, A.data(), &lda, &info, 1);
  return info == 0;
}

/// Raw-storage forms for blocks of a larger column-major matrix (leading
/// dimension lda): the lower Cholesky of the n × n block at A (false if it
/// is not positive definite), B = B Tᵀ⁻¹ for the m × n block at B with T
/// lower triangular, and the lower triangle of C −= A Aᵀ (C n × n, A n × k).
inline bool potrf_lower_raw(int n, double* A, int lda) {
  if (n == 0) return true;
  const char uplo = 'L';
  int info = 0;
  dpotrf_(&uplo, &n, A, &lda, &info, 1);
  return info == 0;
}
inline void trsm_right_lower_transposed_raw(int m, int n, const double* T, int ldt, double* B, int ldb) {
  if (m == 0 || n == 0) return;
  const char side = 'R', uplo = 'L', ta = 'T', diag = 'N';
  const double one = 1.0;
  dtrsm_(&side, &uplo, &ta, &diag, &m, &n, &one, T, &ldt, B, &ldb, 1, 1, 1, 1);
}
inline void syrk_lower_subtract_raw(int n, int k, const double* A, int lda, double* C, int ldc) {
  if (n == 0 || k == 0) return;
  const char uplo = 'L', trans = 'N';
  const double minus_one = -1.0, one = 1.0;
  dsyrk_(&uplo, &trans, &n, &k, &minus_one, A, &lda, &one, C, &ldc, 1, 1);
}

}  // namespace fieldsense::filter::detail::blas
