/*
 * linalg.c -- LAPACK wrappers (see linalg.h).  The Fortran prototypes pass
 * the hidden character-length arguments gfortran expects.
 */
#include "linalg.h"
#include "condense.h"

#define ABK_LU_OWN_MIN 32

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

void dgetrf_(const int *m, const int *n, double *a, const int *lda, int *ipiv, int *info);
void dgetrs_(const char *trans, const int *n, const int *nrhs, const double *a, const int *lda,
             const int *ipiv, double *b, const int *ldb, int *info, size_t ltrans);
void dgeev_(const char *jobvl, const char *jobvr, const int *n, double *a, const int *lda,
            double *wr, double *wi, double *vl, const int *ldvl, double *vr, const int *ldvr,
            double *work, const int *lwork, int *info, size_t ljobvl, size_t ljobvr);
void dgebal_(const char *job, const int *n, double *a, const int *lda, int *ilo, int *ihi,
             double *scale, int *info, size_t ljob);
void dgehd2_(const int *n, const int *ilo, const int *ihi, double *a, const int *lda, double *tau,
             double *work, int *info);
void dlahqr_(const int *wantt, const int *wantz, const int *n, const int *ilo, const int *ihi,
             double *h, const int *ldh, double *wr, double *wi, const int *iloz, const int *ihiz,
             double *z, const int *ldz, int *info);
void dhseqr_(const char *job, const char *compz, const int *n, const int *ilo, const int *ihi,
             double *h, const int *ldh, double *wr, double *wi, double *z, const int *ldz,
             double *work, const int *lwork, int *info, size_t ljob, size_t lcompz);
void dgesvd_(const char *jobu, const char *jobvt, const int *m, const int *n, double *a,
             const int *lda, double *s, double *u, const int *ldu, double *vt, const int *ldvt,
             double *work, const int *lwork, int *info, size_t ljobu, size_t ljobvt);

int abk_lu_factor(int n, double *a, int lda, int *ipiv)
{
    /* order >= 32 (the AE Jacobians of NDIM >= 31, the Lyapunov systems of NDIM >= 16):
     * the kernel's own cache-blocked, vectorised elimination (condense.c), 1.6-2.6
     * times faster here than dgetrf on the reference BLAS (order 33-401); smaller
     * ones keep dgetrf, whose results every small problem's output was made with */
    if (n >= ABK_LU_OWN_MIN) return abk_dk_lu_full(n, a, lda, ipiv);
    int info = 0;
    dgetrf_(&n, &n, a, &lda, ipiv, &info);
    return info;
}

int abk_lu_solve(int n, const double *lu, int lda, const int *ipiv, double *b, int nrhs)
{
    int info = 0;
    dgetrs_("N", &n, &nrhs, lu, &lda, ipiv, b, &n, &info, 1);
    return info;
}

int abk_lu_solve_t(int n, const double *lu, int lda, const int *ipiv, double *b, int nrhs)
{
    int info = 0;
    dgetrs_("T", &n, &nrhs, lu, &lda, ipiv, b, &n, &info, 1);
    return info;
}

void abk_lu_det(int n, const double *lu, int lda, const int *ipiv, int *sign, double *logabs)
{
    int sg = 1;
    double la = 0.0;
    for (int i = 0; i < n; i++) {
        double d = lu[i + (size_t)i * lda];
        if (d == 0.0) {
            *sign = 0;
            *logabs = -INFINITY;
            return;
        }
        if (d < 0) sg = -sg;
        if (ipiv[i] != i + 1) sg = -sg;   /* each row interchange flips the sign */
        la += log(fabs(d));
    }
    *sign = sg;
    *logabs = la;
}

/* From this order on, dgeev's dhseqr runs the multishift QR (dlaqr0: NMIN = 75),
 * whose aggressive early deflation is dgemm-bound: with the reference BLAS the
 * kernel links, the classic double-shift QR (dlahqr, what dhseqr itself runs
 * below 75 and EISPACK's hqr did) is twice as fast for eigenvalues alone
 * (Brusselator Jacobians, order 200 / 400: 13 / 100 ms against 27 / 194 ms). */
#define ABK_EIG_DLAHQR_MIN 75

static int eig_hessenberg_qr(int n, double *a, int lda, double *wr, double *wi, double *work)
{
    int info = 0, ilo = 1, ihi = n, one = 1, no = 0;
    double *scale = work, *tau = work + n, *w2 = work + 2 * n, dummy = 0.0;
    dgebal_("B", &n, a, &lda, &ilo, &ihi, scale, &info, 1);
    if (info != 0) return info;
    dgehd2_(&n, &ilo, &ihi, a, &lda, tau, w2, &info);
    if (info != 0) return info;
    for (int j = 0; j < n; j++)   /* below the subdiagonal: dlahqr wants zeros there */
        for (int i = j + 2; i < n; i++) a[i + (size_t)j * lda] = 0.0;
    double *h = malloc(sizeof(double) * (size_t)n * n);
    if (!h) return -1;
    for (int j = 0; j < n; j++) memcpy(h + (size_t)j * n, a + (size_t)j * lda, sizeof(double) * n);
    for (int i = 0; i < n; i++)
        if (i + 1 < ilo || i + 1 > ihi) { wr[i] = a[i + (size_t)i * lda]; wi[i] = 0.0; }
    dlahqr_(&no, &no, &n, &ilo, &ihi, a, &lda, wr, wi, &one, &n, &dummy, &one, &info);
    if (info > 0) {
        /* no convergence of the double-shift QR (rare): the multishift one, from the
         * Hessenberg form kept in h */
        int lw = n;
        dhseqr_("E", "N", &n, &ilo, &ihi, h, &n, wr, wi, &dummy, &one, w2, &lw, &info, 1, 1);
    }
    free(h);
    return info;
}

int abk_eig(int n, double *a, int lda, double *wr, double *wi, double *work, int lwork)
{
    int info = 0, one = 1;
    double dummy = 0.0;
    if (n >= ABK_EIG_DLAHQR_MIN && lwork >= 3 * n) return eig_hessenberg_qr(n, a, lda, wr, wi, work);
    dgeev_("N", "N", &n, a, &lda, wr, wi, &dummy, &one, &dummy, &one, work, &lwork, &info, 1, 1);
    return info;
}

int abk_eig_lwork(int n)
{
    /* dgeev's minimum, 3n, not its optimal size: with more workspace the Hessenberg
     * reduction runs blocked (dgemm-rich), which with the reference BLAS that the
     * kernel links is slower than the unblocked one (NDIM 400: 17 % more CPU per
     * call); below the blocking cross-over (n < 128) both are the same code */
    return 3 * (n > 1 ? n : 1);
}

int abk_svd_right(int m, int n, double *a, int lda, double *s, double *vt,
                  double *work, int lwork)
{
    int info = 0, one = 1;
    double dummy = 0.0;
    dgesvd_("N", "A", &m, &n, a, &lda, s, &dummy, &one, vt, &n, work, &lwork, &info, 1, 1);
    return info;
}

int abk_svd_lwork(int m, int n)
{
    int info = 0, one = 1, lw = -1;
    double q = 0.0, dummy = 0.0, a = 0.0, s = 0.0, vt = 0.0;
    int lda = m > 0 ? m : 1, ldvt = n > 0 ? n : 1;
    dgesvd_("N", "A", &m, &n, &a, &lda, &s, &dummy, &one, &vt, &ldvt, &q, &lw, &info, 1, 1);
    int mn = m < n ? m : n, mx = m > n ? m : n;
    int minimum = 3 * mn + mx > 5 * mn ? 3 * mn + mx : 5 * mn;
    int need = (int)q;
    if (info != 0 || need < minimum) need = minimum;
    return need > 1 ? need : 1;
}

void abk_sort_eigs(int n, double *wr, double *wi)
{
    /* insertion sort: n is the (small) system dimension */
    for (int i = 1; i < n; i++) {
        double r = wr[i], im = wi[i];
        int j = i - 1;
        while (j >= 0 && (wr[j] < r || (wr[j] == r && wi[j] < im))) {
            wr[j + 1] = wr[j];
            wi[j + 1] = wi[j];
            j--;
        }
        wr[j + 1] = r;
        wi[j + 1] = im;
    }
}
