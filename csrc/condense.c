/*
 * condense.c -- condensation of parameters and block elimination for the
 * collocation systems (see condense.h for the structure).
 */
#include "condense.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>


/* ---------------------------------------------------------------- kernels */

/* The kernels below are cache-blocked over columns, and each element still
 * receives exactly the same floating-point operations in the same order as in
 * the plain column loops (a_ij -= l_ik u_kj for k = 0, 1, ..., skipped where
 * u_kj == 0): the results are bitwise those of the unblocked loops, only the
 * memory traffic is smaller (a column of L is read once per block of columns
 * instead of once per column; the interior block of an NDIM 100 interval is
 * 400 x 300, far beyond the caches). */
#define DK_LU_NB 8     /* columns per block of the LU */
#define DK_RHS_NB 4    /* right-hand sides per block of the triangular solves */
#define DK_BLOCKED_MIN 48  /* below this many rows the plain loops are cheaper (loop overhead) */
/* The blocked paths only run on big blocks, where GCC's -O3 vectorisation of the
 * column updates pays (Brusselator NDIM 100 orbits: 2.35 s -> 1.6 s CPU); on the
 * small blocks of most problems the whole kernel at -O3 is slower (ab.2 +15 %).
 * Vectorising c[i] -= a[i] * b elementwise changes no rounding (no FMA on the
 * default x86-64 target, no reassociation without -ffast-math). */
#if defined(__GNUC__) && !defined(__clang__)
#define DK_BIG __attribute__((optimize("O3")))
#else
#define DK_BIG
#endif

/* col_c(k+1:m) -= col_c(k) L(k+1:m, k) for the columns c of [c0, c1), k in [k0, k1) */
static DK_BIG void lu_update(double *a, int lda, int m, int k0, int k1, int c0, int c1)
{
    for (int k = k0; k < k1; k++) {
        const double *ck = a + (size_t)k * lda;
        for (int c = c0; c < c1; c++) {
            double *col = a + (size_t)c * lda;
            const double f = col[k];
            if (f != 0.0)
                for (int i = k + 1; i < m; i++) col[i] -= f * ck[i];
        }
    }
}

/* Column k's pivot (partial pivoting, as dgetf2): its row swapped with row k over
 * all n columns, the multipliers below it scaled.  Returns 0, or 1 with nothing
 * changed but ipiv[k] when the column is zero from row k down. */
static inline int pivot_column(int m, int n, double *a, int lda, int *ipiv, int k)
{
    double *ck = a + (size_t)k * lda;
    int p = k;
    double amax = fabs(ck[k]);
    for (int i = k + 1; i < m; i++)
        if (fabs(ck[i]) > amax) { amax = fabs(ck[i]); p = i; }
    ipiv[k] = p + 1;
    if (amax == 0.0) return 1;
    if (p != k)
        for (int c = 0; c < n; c++) {
            double *col = a + (size_t)c * lda;
            const double t = col[k]; col[k] = col[p]; col[p] = t;
        }
    const double inv = 1.0 / ck[k];
    for (int i = k + 1; i < m; i++) ck[i] *= inv;
    return 0;
}

/* the plain right-looking loop, for blocks that fit in the caches anyway */
static int dk_lu_plain(int m, int n, double *a, int lda, int *ipiv)
{
    for (int k = 0; k < n; k++) {
        const double *ck = a + (size_t)k * lda;
        if (pivot_column(m, n, a, lda, ipiv, k)) return k + 1;
        for (int c = k + 1; c < n; c++) {
            double *col = a + (size_t)c * lda;
            const double f = col[k];
            if (f != 0.0)
                for (int i = k + 1; i < m; i++) col[i] -= f * ck[i];
        }
    }
    return 0;
}

static int dk_lu_blocked(int m, int n, double *a, int lda, int *ipiv, int stop_at_zero);

int abk_dk_lu(int m, int n, double *a, int lda, int *ipiv)
{
    if (m < DK_BLOCKED_MIN) return dk_lu_plain(m, n, a, lda, ipiv);
    return dk_lu_blocked(m, n, a, lda, ipiv, 1);
}

int abk_dk_lu_full(int n, double *a, int lda, int *ipiv)
{
    return dk_lu_blocked(n, n, a, lda, ipiv, 0);
}

static int dk_lu_blocked(int m, int n, double *a, int lda, int *ipiv, int stop_at_zero)
{
    int first_zero = 0;
    /* left-looking by blocks of columns: a block receives the updates of all
     * earlier columns (in their order), then is factored right-looking inside;
     * row interchanges are applied to whole rows at once, as the unblocked
     * right-looking loop does (the updates commute with them row by row) */
    for (int j0 = 0; j0 < n; j0 += DK_LU_NB) {
        const int j1 = j0 + DK_LU_NB < n ? j0 + DK_LU_NB : n;
        lu_update(a, lda, m, 0, j0, j0, j1);
        for (int k = j0; k < j1; k++) {
            if (pivot_column(m, n, a, lda, ipiv, k)) {
                if (stop_at_zero) return k + 1;
                /* as dgetf2: note the first zero pivot, leave the (zero) column */
                if (!first_zero) first_zero = k + 1;
                continue;
            }
            lu_update(a, lda, m, k, k + 1, k + 1, j1);
        }
    }
    return first_zero;
}

/* rows k <-> ipiv[k]-1 for k < kk, on ncols columns */
static void swap_rows(int ncols, double *a, int lda, int kk, const int *ipiv)
{
    for (int k = 0; k < kk; k++) {
        const int p = ipiv[k] - 1;
        if (p == k) continue;
        for (int c = 0; c < ncols; c++) {
            double *col = a + (size_t)c * lda;
            const double t = col[k]; col[k] = col[p]; col[p] = t;
        }
    }
}

static DK_BIG void lower_solve_blocked(int k, int ncols, const double *L, int ldl, double *B, int ldb)
{
    for (int c0 = 0; c0 < ncols; c0 += DK_RHS_NB) {
        const int c1 = c0 + DK_RHS_NB < ncols ? c0 + DK_RHS_NB : ncols;
        for (int j = 0; j < k; j++) {
            const double *lj = L + (size_t)j * ldl;
            for (int c = c0; c < c1; c++) {
                double *b = B + (size_t)c * ldb;
                const double bj = b[j];
                if (bj == 0.0) continue;
                for (int i = j + 1; i < k; i++) b[i] -= lj[i] * bj;
            }
        }
    }
}

/* B(0:k, :) := L^-1 B(0:k, :), L unit lower k x k */
static void lower_solve(int k, int ncols, const double *L, int ldl, double *B, int ldb)
{
    if (k >= DK_BLOCKED_MIN && ncols > 1) {
        lower_solve_blocked(k, ncols, L, ldl, B, ldb);
        return;
    }
    for (int c = 0; c < ncols; c++) {
        double *b = B + (size_t)c * ldb;
        for (int j = 0; j < k; j++) {
            const double bj = b[j];
            if (bj == 0.0) continue;
            const double *lj = L + (size_t)j * ldl;
            for (int i = j + 1; i < k; i++) b[i] -= lj[i] * bj;
        }
    }
}

static DK_BIG void sub_mul_blocked(int m, int ncols, int k, const double *A, int lda,
                                   const double *B, int ldb, double *C, int ldc)
{
    for (int c0 = 0; c0 < ncols; c0 += DK_RHS_NB) {
        const int c1 = c0 + DK_RHS_NB < ncols ? c0 + DK_RHS_NB : ncols;
        for (int j = 0; j < k; j++) {
            const double *aj = A + (size_t)j * lda;
            for (int c = c0; c < c1; c++) {
                const double bj = B[(size_t)c * ldb + j];
                if (bj == 0.0) continue;
                double *cc = C + (size_t)c * ldc;
                for (int i = 0; i < m; i++) cc[i] -= aj[i] * bj;
            }
        }
    }
}

/* C (m x ncols) -= A (m x k) B (k x ncols) */
static void sub_mul(int m, int ncols, int k, const double *A, int lda, const double *B, int ldb,
                    double *C, int ldc)
{
    if (m * k >= DK_BLOCKED_MIN * DK_BLOCKED_MIN && ncols > 1) {
        sub_mul_blocked(m, ncols, k, A, lda, B, ldb, C, ldc);
        return;
    }
    for (int c = 0; c < ncols; c++) {
        const double *b = B + (size_t)c * ldb;
        double *cc = C + (size_t)c * ldc;
        for (int j = 0; j < k; j++) {
            const double bj = b[j];
            if (bj == 0.0) continue;
            const double *aj = A + (size_t)j * lda;
            for (int i = 0; i < m; i++) cc[i] -= aj[i] * bj;
        }
    }
}

/* y := U^-T y, U upper k x k */
static void upper_t_solve(int k, const double *U, int ldu, double *y)
{
    for (int j = 0; j < k; j++) {
        const double *uj = U + (size_t)j * ldu;
        double s = y[j];
        for (int i = 0; i < j; i++) s -= uj[i] * y[i];
        y[j] = s / uj[j];
    }
}

/* x := U^-1 x, U upper k x k */
static void upper_solve(int k, const double *U, int ldu, double *x)
{
    for (int j = k - 1; j >= 0; j--) {
        const double *uj = U + (size_t)j * ldu;
        x[j] /= uj[j];
        const double xj = x[j];
        for (int i = 0; i < j; i++) x[i] -= uj[i] * xj;
    }
}

void abk_dk_lu_solve(int n, const double *lu, int lda, const int *ipiv, double *b, int ldb,
                     int nrhs)
{
    swap_rows(nrhs, b, ldb, n, ipiv);
    lower_solve(n, nrhs, lu, lda, b, ldb);
    for (int c = 0; c < nrhs; c++) upper_solve(n, lu, lda, b + (size_t)c * ldb);
}

void abk_dk_qr(int n, double *a, double *q, double *r, double *work)
{
    /* Householder reflections H_k = I - 2 v v^T / (v^T v), v stored in a(k:, k) */
    double *beta = work;
    for (int k = 0; k < n; k++) {
        double *ak = a + (size_t)k * n;
        double nrm = 0.0;
        for (int i = k; i < n; i++) nrm = hypot(nrm, ak[i]);
        if (nrm == 0.0) { beta[k] = 0.0; continue; }
        const double alpha = ak[k] >= 0 ? -nrm : nrm;
        ak[k] -= alpha;   /* v = x - alpha e1 */
        double vv = 0.0;
        for (int i = k; i < n; i++) vv += ak[i] * ak[i];
        beta[k] = (vv > 0.0) ? 2.0 / vv : 0.0;
        for (int c = k + 1; c < n; c++) {
            double *col = a + (size_t)c * n;
            double s = 0.0;
            for (int i = k; i < n; i++) s += ak[i] * col[i];
            s *= beta[k];
            for (int i = k; i < n; i++) col[i] -= s * ak[i];
        }
        /* the diagonal of R is alpha; keep v in ak[k:], remember alpha */
        r[k + (size_t)k * n] = alpha;
    }
    for (int c = 0; c < n; c++)
        for (int i = 0; i < n; i++) {
            if (i < c) r[i + (size_t)c * n] = a[i + (size_t)c * n];
            else if (i > c) r[i + (size_t)c * n] = 0.0;
            else if (beta[c] == 0.0) r[i + (size_t)c * n] = a[i + (size_t)c * n];
        }
    /* Q = H_0 ... H_n-1 applied to the identity, accumulated backwards */
    memset(q, 0, sizeof(double) * (size_t)n * n);
    for (int k = 0; k < n; k++) q[k + (size_t)k * n] = 1.0;
    for (int k = n - 1; k >= 0; k--) {
        if (beta[k] == 0.0) continue;
        const double *v = a + (size_t)k * n;
        for (int c = k; c < n; c++) {
            double *col = q + (size_t)c * n;
            double s = 0.0;
            for (int i = k; i < n; i++) s += v[i] * col[i];
            s *= beta[k];
            for (int i = k; i < n; i++) col[i] -= s * v[i];
        }
    }
}

static void *xcalloc(size_t n, size_t sz, int *bad)
{
    void *p = calloc(n ? n : 1, sz);
    if (!p) *bad = 1;
    return p;
}

abk_bsys *abk_bsys_new(int n, int m, int N, int np)
{
    if (n < 1 || m < 1 || N < 1 || np < 0) return NULL;
    abk_bsys *S = calloc(1, sizeof *S);
    if (!S) return NULL;
    S->n = n; S->m = m; S->N = N; S->np = np;
    S->K = n * (m - 1);
    S->nr = m * n;
    S->nc = n * (m + 1) + np;
    S->ne = 2 * n + np;
    S->ntpl = N * m + 1;
    S->nx = S->ntpl * n + np;
    S->nf = 2 * n + np;
    const size_t Nz = (size_t)N, Nr = (size_t)(N - 1);
    int bad = 0;
    S->blk = xcalloc(Nz * S->nr * S->nc, sizeof(double), &bad);
    S->bca = xcalloc((size_t)n * n, sizeof(double), &bad);
    S->bcb = xcalloc((size_t)n * n, sizeof(double), &bad);
    S->bcp = xcalloc((size_t)n * (np ? np : 1), sizeof(double), &bad);
    S->brd = xcalloc((size_t)np * S->nx, sizeof(double), &bad);
    S->lui = xcalloc(Nz * S->nr * (S->K ? S->K : 1), sizeof(double), &bad);
    S->ipi = xcalloc(Nz * (S->K ? S->K : 1), sizeof(int), &bad);
    S->ext = xcalloc(Nz * S->nr * S->ne, sizeof(double), &bad);
    S->ybi = xcalloc(Nz * np * (S->K ? S->K : 1), sizeof(double), &bad);
    S->lur = xcalloc(Nr * 2 * n * n, sizeof(double), &bad);
    S->ipr = xcalloc(Nr * n, sizeof(int), &bad);
    S->prw = xcalloc(Nr * n * S->ne, sizeof(double), &bad);
    S->ybr = xcalloc(Nr * np * n, sizeof(double), &bad);
    S->fin = xcalloc((size_t)S->nf * S->nf, sizeof(double), &bad);
    S->ipf = xcalloc((size_t)S->nf, sizeof(int), &bad);
    S->run = xcalloc((size_t)n * S->ne, sizeof(double), &bad);
    S->stk = xcalloc((size_t)2 * n * (3 * n + np), sizeof(double), &bad);
    S->blu = xcalloc(Nz * n * n, sizeof(double), &bad);
    S->ipb = xcalloc(Nz * n, sizeof(int), &bad);
    S->rcw = xcalloc(Nz * S->nr, sizeof(double), &bad);
    S->rho = xcalloc(Nz * n, sizeof(double), &bad);
    S->rbw = xcalloc((size_t)(np ? np : 1), sizeof(double), &bad);
    S->fz = xcalloc((size_t)S->nf, sizeof(double), &bad);
    if (bad) { abk_bsys_free(S); return NULL; }
    return S;
}

void abk_bsys_free(abk_bsys *S)
{
    if (!S) return;
    free(S->blk); free(S->bca); free(S->bcb); free(S->bcp); free(S->brd);
    free(S->lui); free(S->ipi); free(S->ext); free(S->ybi);
    free(S->lur); free(S->ipr); free(S->prw); free(S->ybr);
    free(S->fin); free(S->ipf); free(S->run); free(S->stk);
    free(S->blu); free(S->ipb);
    free(S->rcw); free(S->rho); free(S->rbw); free(S->fz);
    free(S);
}

/* Accumulate sign and log|.| of the determinant of an LU factor. */
/* log |det| accumulated as a product kept in range by its binary exponent: one
 * log per factorisation instead of one per pivot (the logs were 3 % of a small
 * periodic run) */
typedef struct { double m; long e; int zero; } logdet;

static void lu_det(int k, const double *a, int lda, const int *ipiv, int *sign, logdet *lg)
{
    for (int i = 0; i < k; i++) {
        const double d = a[i + (size_t)i * lda];
        if (d < 0) *sign = -*sign;
        if (ipiv[i] != i + 1) *sign = -*sign;
        if (d == 0.0) { lg->zero = 1; continue; }
        lg->m *= fabs(d);
        if (lg->m > 0x1p500 || lg->m < 0x1p-500) {
            int e;
            lg->m = frexp(lg->m, &e);
            lg->e += e;
        }
    }
}

static double logdet_value(const logdet *lg)
{
    return lg->zero ? -INFINITY : log(lg->m) + (double)lg->e * M_LN2;
}

/* y (len k) -= (row vector v) * X (k x c block of a matrix with leading dim ld);
 * written out as out[c] -= sum_i v[i] X[i, c]. */
static void rowvec_update(int k, int c, const double *v, const double *X, int ld, double *out)
{
    for (int cc = 0; cc < c; cc++) {
        const double *col = X + (size_t)cc * ld;
        double s = 0.0;
        for (int i = 0; i < k; i++) s += v[i] * col[i];
        out[cc] -= s;
    }
}

int abk_bsys_factor(abk_bsys *S, int want_b)
{
    const int n = S->n, m = S->m, N = S->N, np = S->np, K = S->K, nr = S->nr, nc = S->nc;
    const int ne = S->ne, nx = S->nx, nf = S->nf, n2 = 2 * n;
    int info = 0;
    S->singular = 0;
    S->have_b = 0;

    /* ---- 1. condensation of the interior unknowns, interval by interval ---- */
    for (int j = 0; j < N; j++) {
        const double *bj = S->blk + (size_t)j * nr * nc;
        double *lu = S->lui + (size_t)j * nr * (K ? K : 1);
        int *ip = S->ipi + (size_t)j * (K ? K : 1);
        double *ex = S->ext + (size_t)j * nr * ne;
        memcpy(ex, bj, sizeof(double) * nr * n);                                  /* u_j   */
        memcpy(ex + (size_t)nr * n, bj + (size_t)nr * (n + K), sizeof(double) * nr * n);  /* u_j+1 */
        if (np) memcpy(ex + (size_t)nr * n2, bj + (size_t)nr * (n2 + K), sizeof(double) * nr * np);
        if (K > 0) {
            memcpy(lu, bj + (size_t)nr * n, sizeof(double) * nr * K);
            if (abk_dk_lu(nr, K, lu, nr, ip) != 0) { S->singular = 1; return 1; }
            swap_rows(ne, ex, nr, K, ip);
            lower_solve(K, ne, lu, nr, ex, nr);
            sub_mul(n, ne, K, lu + K, nr, ex, nr, ex + K, nr);
            for (int b = 0; b < np; b++) {
                double *row = S->brd + (size_t)b * nx;
                double *y = S->ybi + ((size_t)j * np + b) * K;
                memcpy(y, row + (size_t)(j * m + 1) * n, sizeof(double) * K);
                upper_t_solve(K, lu, nr, y);
                rowvec_update(K, n, y, ex, nr, row + (size_t)j * m * n);
                rowvec_update(K, n, y, ex + (size_t)nr * n, nr, row + (size_t)(j + 1) * m * n);
                rowvec_update(K, np, y, ex + (size_t)nr * n2, nr, row + (size_t)S->ntpl * n);
                memset(row + (size_t)(j * m + 1) * n, 0, sizeof(double) * K);
            }
        }
    }
    S->have_b = 0;

    /* ---- 2. block elimination of u_1 .. u_N-1 ---- */
    for (int c = 0; c < ne; c++)
        memcpy(S->run + (size_t)c * n, S->ext + (size_t)c * nr + K, sizeof(double) * n);
    double *stk = S->stk;
    double *O = stk + (size_t)n2 * n;   /* outer columns [u_0 | u_k+1 | p] */
    for (int k = 1; k < N; k++) {
        const double *ex = S->ext + (size_t)k * nr * ne;
        memset(stk, 0, sizeof(double) * n2 * (3 * n + np));
        for (int c = 0; c < n; c++) {
            /* top rows: running block; pivot block gets its u_k columns */
            memcpy(stk + (size_t)c * n2, S->run + (size_t)(n + c) * n, sizeof(double) * n);
            memcpy(O + (size_t)c * n2, S->run + (size_t)c * n, sizeof(double) * n);
            /* bottom rows: interval k */
            memcpy(stk + (size_t)c * n2 + n, ex + (size_t)c * nr + K, sizeof(double) * n);
            memcpy(O + (size_t)(n + c) * n2 + n, ex + (size_t)(n + c) * nr + K, sizeof(double) * n);
        }
        for (int c = 0; c < np; c++) {
            memcpy(O + (size_t)(n2 + c) * n2, S->run + (size_t)(n2 + c) * n, sizeof(double) * n);
            memcpy(O + (size_t)(n2 + c) * n2 + n, ex + (size_t)(n2 + c) * nr + K, sizeof(double) * n);
        }
        int *ip = S->ipr + (size_t)(k - 1) * n;
        if (abk_dk_lu(n2, n, stk, n2, ip) != 0) { S->singular = 1; return 1; }
        swap_rows(ne, O, n2, n, ip);
        lower_solve(n, ne, stk, n2, O, n2);
        sub_mul(n, ne, n, stk + n, n2, O, n2, O + n, n2);
        double *lr = S->lur + (size_t)(k - 1) * n2 * n;
        double *pw = S->prw + (size_t)(k - 1) * n * ne;
        memcpy(lr, stk, sizeof(double) * n2 * n);
        for (int c = 0; c < ne; c++) {
            memcpy(pw + (size_t)c * n, O + (size_t)c * n2, sizeof(double) * n);
            memcpy(S->run + (size_t)c * n, O + (size_t)c * n2 + n, sizeof(double) * n);
        }
        for (int b = 0; b < np; b++) {
            double *row = S->brd + (size_t)b * nx;
            double *y = S->ybr + ((size_t)(k - 1) * np + b) * n;
            memcpy(y, row + (size_t)k * m * n, sizeof(double) * n);
            upper_t_solve(n, lr, n2, y);
            rowvec_update(n, n, y, pw, n, row);
            rowvec_update(n, n, y, pw + (size_t)n * n, n, row + (size_t)(k + 1) * m * n);
            rowvec_update(n, np, y, pw + (size_t)n2 * n, n, row + (size_t)S->ntpl * n);
            memset(row + (size_t)k * m * n, 0, sizeof(double) * n);
        }
    }

    /* ---- 3. the dense system in u_0, u_N, p ---- */
    double *F = S->fin;
    for (int c = 0; c < nf; c++) {
        double *col = F + (size_t)c * nf;
        memcpy(col, S->run + (size_t)c * n, sizeof(double) * n);
        for (int r = 0; r < n; r++) {
            col[n + r] = (c < n) ? S->bca[r + c * n]
                       : (c < n2) ? S->bcb[r + (c - n) * n] : S->bcp[r + (c - n2) * n];
        }
        for (int b = 0; b < np; b++) {
            const double *row = S->brd + (size_t)b * nx;
            col[n2 + b] = (c < n) ? row[c]
                        : (c < n2) ? row[(size_t)N * m * n + (c - n)] : row[(size_t)S->ntpl * n + (c - n2)];
        }
    }
    info = abk_dk_lu(nf, nf, F, nf, S->ipf);
    S->fin_info = info;
    S->det_sign = S->sdet_sign = 0;
    S->det_log = S->sdet_log = NAN;
    if (info > 0) { S->singular = 1; return 1; }
    return want_b ? abk_bsys_dets(S) : 0;
}

/* The determinants and the B_j factors of the last factorisation, from what it
 * kept (the pivots of the interior, reduction and final LUs; the B_j blocks in
 * ext): asked once per converged point, not on every Newton iteration. */
int abk_bsys_dets(abk_bsys *S)
{
    const int n = S->n, N = S->N, K = S->K, nr = S->nr, ne = S->ne, nf = S->nf, n2 = 2 * n;
    int fsign = 1, rsign = 1, bsign = 1;
    logdet flog = {1.0, 0, 0}, rlog = {1.0, 0, 0}, blog = {1.0, 0, 0};
    S->have_b = 0;
    S->det_sign = S->sdet_sign = 0;
    S->det_log = S->sdet_log = NAN;
    if (S->singular) return 1;
    for (int j = 0; j < N; j++) {
        if (K > 0) lu_det(K, S->lui + (size_t)j * nr * K, nr, S->ipi + (size_t)j * K, &fsign, &flog);
        const double *ex = S->ext + (size_t)j * nr * ne;
        double *bl = S->blu + (size_t)j * n * n;
        int *ib = S->ipb + (size_t)j * n;
        for (int c = 0; c < n; c++)
            memcpy(bl + (size_t)c * n, ex + (size_t)(n + c) * nr + K, sizeof(double) * n);
        if (abk_dk_lu(n, n, bl, n, ib) != 0) {
            /* an exactly singular B_j: mark the transfer matrix as missing */
            for (int k = 0; k < n; k++) if (ib[k] == 0) ib[k] = k + 1;
            blog.zero = 1;
        } else {
            lu_det(n, bl, n, ib, &bsign, &blog);
        }
    }
    S->have_b = 1;
    for (int k = 1; k < N; k++)
        lu_det(n, S->lur + (size_t)(k - 1) * n2 * n, n2, S->ipr + (size_t)(k - 1) * n, &rsign, &rlog);
    if (S->fin_info == 0) lu_det(nf, S->fin, nf, S->ipf, &rsign, &rlog);
    else rlog.zero = 1;
    S->det_sign = fsign * rsign;
    S->det_log = logdet_value(&flog) + logdet_value(&rlog);
    if (!blog.zero) {
        S->sdet_sign = rsign * bsign;
        S->sdet_log = logdet_value(&rlog) - logdet_value(&blog);
    }
    return 0;
}

int abk_bsys_solve(abk_bsys *S, const double *rc, const double *rbc, const double *rb, double *x)
{
    const int n = S->n, m = S->m, N = S->N, np = S->np, K = S->K, nr = S->nr;
    const int ne = S->ne, nf = S->nf, n2 = 2 * n, ntpl = S->ntpl;
    double *rcw = S->rcw, *rbw = S->rbw, *fz = S->fz;
    memcpy(rcw, rc, sizeof(double) * (size_t)N * nr);
    if (np) memcpy(rbw, rb, sizeof(double) * np);

    /* 1. interval transformations */
    for (int j = 0; j < N && K > 0; j++) {
        double *v = rcw + (size_t)j * nr;
        const double *lu = S->lui + (size_t)j * nr * K;
        swap_rows(1, v, nr, K, S->ipi + (size_t)j * K);
        lower_solve(K, 1, lu, nr, v, nr);
        sub_mul(n, 1, K, lu + K, nr, v, nr, v + K, nr);
        for (int b = 0; b < np; b++) {
            const double *y = S->ybi + ((size_t)j * np + b) * K;
            double s = 0.0;
            for (int i = 0; i < K; i++) s += y[i] * v[i];
            rbw[b] -= s;
        }
    }
    /* 2. reduction sweep; fz[n..2n) carries the running right-hand side */
    memcpy(fz + n, rcw + K, sizeof(double) * n);
    for (int k = 1; k < N; k++) {
        const double *lr = S->lur + (size_t)(k - 1) * n2 * n;
        memcpy(fz, fz + n, sizeof(double) * n);
        memcpy(fz + n, rcw + (size_t)k * nr + K, sizeof(double) * n);
        swap_rows(1, fz, n2, n, S->ipr + (size_t)(k - 1) * n);
        lower_solve(n, 1, lr, n2, fz, n2);
        sub_mul(n, 1, n, lr + n, n2, fz, n2, fz + n, n2);
        double *rk = S->rho + (size_t)k * n;
        memcpy(rk, fz, sizeof(double) * n);
        for (int b = 0; b < np; b++) {
            const double *y = S->ybr + ((size_t)(k - 1) * np + b) * n;
            double s = 0.0;
            for (int i = 0; i < n; i++) s += y[i] * rk[i];
            rbw[b] -= s;
        }
    }
    /* 3. final dense solve */
    memcpy(fz, fz + n, sizeof(double) * n);
    memcpy(fz + n, rbc, sizeof(double) * n);
    if (np) memcpy(fz + n2, rbw, sizeof(double) * np);
    if (S->singular) return -1;
    abk_dk_lu_solve(nf, S->fin, nf, S->ipf, fz, nf, 1);
    memcpy(x, fz, sizeof(double) * n);
    memcpy(x + (size_t)N * m * n, fz + n, sizeof(double) * n);
    if (np) memcpy(x + (size_t)ntpl * n, fz + n2, sizeof(double) * np);
    const double *p = x + (size_t)ntpl * n;
    /* 4. back substitution of the mesh points; fz holds [u_0 | u_k+1 | p] */
    for (int k = N - 1; k >= 1; k--) {
        const double *lr = S->lur + (size_t)(k - 1) * n2 * n;
        const double *pw = S->prw + (size_t)(k - 1) * n * ne;
        double *uk = x + (size_t)k * m * n;
        memcpy(fz, x, sizeof(double) * n);
        memcpy(fz + n, x + (size_t)(k + 1) * m * n, sizeof(double) * n);
        if (np) memcpy(fz + n2, p, sizeof(double) * np);
        memcpy(uk, S->rho + (size_t)k * n, sizeof(double) * n);
        sub_mul(n, 1, ne, pw, n, fz, ne, uk, n);
        upper_solve(n, lr, n2, uk);
    }
    /* 5. interiors */
    for (int j = 0; j < N && K > 0; j++) {
        const double *lu = S->lui + (size_t)j * nr * K;
        const double *ex = S->ext + (size_t)j * nr * ne;
        double *ui = x + (size_t)(j * m + 1) * n;
        memcpy(fz, x + (size_t)j * m * n, sizeof(double) * n);
        memcpy(fz + n, x + (size_t)(j + 1) * m * n, sizeof(double) * n);
        if (np) memcpy(fz + n2, p, sizeof(double) * np);
        memcpy(ui, rcw + (size_t)j * nr, sizeof(double) * K);
        sub_mul(K, 1, ne, ex, nr, fz, ne, ui, K);
        upper_solve(K, lu, nr, ui);
    }
    return 0;
}

const double *abk_bsys_A(const abk_bsys *S, int j, int *ld)
{
    *ld = S->nr;
    return S->ext + (size_t)j * S->nr * S->ne + S->K;
}

const double *abk_bsys_B(const abk_bsys *S, int j, int *ld)
{
    *ld = S->nr;
    return S->ext + (size_t)j * S->nr * S->ne + (size_t)S->n * S->nr + S->K;
}
