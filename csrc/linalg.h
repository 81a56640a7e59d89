/*
 * linalg.h -- thin wrappers over LAPACK for the kernel: LU with singularity
 * reporting, determinant sign / log|det| from the factors, eigenvalues of a
 * general real matrix, and right singular vectors (for null spaces).
 *
 * Matrices are column-major with leading dimension lda, as LAPACK wants.
 * Workspaces are passed in (sized once at setup via the *_lwork queries),
 * so nothing here allocates.
 */
#ifndef ABK_LINALG_H
#define ABK_LINALG_H

/* LU factorisation in place (dgetrf).  Returns 0 on success, k > 0 if
 * U(k,k) is exactly zero (singular), < 0 on an argument error. */
int abk_lu_factor(int n, double *a, int lda, int *ipiv);

/* Solve A X = B with the factors of abk_lu_factor (dgetrs, no transpose).
 * b is n x nrhs, leading dimension n.  Returns the LAPACK info. */
int abk_lu_solve(int n, const double *lu, int lda, const int *ipiv, double *b, int nrhs);

/* The same with the transpose: A^T X = B (dgetrs "T"). */
int abk_lu_solve_t(int n, const double *lu, int lda, const int *ipiv, double *b, int nrhs);

/* Sign (+1, -1, or 0 if a pivot is zero) and log|det| of the factored matrix. */
void abk_lu_det(int n, const double *lu, int lda, const int *ipiv, int *sign, double *logabs);

/* Eigenvalues of the n x n matrix a (destroyed) into wr, wi (dgeev, no
 * vectors).  Complex pairs come out with wi != 0 exactly.  Returns info. */
int abk_eig(int n, double *a, int lda, double *wr, double *wi, double *work, int lwork);
int abk_eig_lwork(int n);   /* the workspace size abk_eig is given (dgeev's minimum) */

/* Singular values s (min(m,n)) and all right singular vectors as rows of
 * vt (n x n, leading dimension n) of the m x n matrix a (destroyed), via
 * dgesvd.  The last rows of vt span the numerical null space.  Returns info. */
int abk_svd_right(int m, int n, double *a, int lda, double *s, double *vt,
                  double *work, int lwork);
int abk_svd_lwork(int m, int n);

/* Sort eigenvalues by decreasing real part (ties: decreasing imaginary part). */
void abk_sort_eigs(int n, double *wr, double *wi);

#endif
