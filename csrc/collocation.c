/*
 * collocation.c -- Gauss-Legendre collocation tables and the per-interval
 * residual / Jacobian blocks (see collocation.h).
 */
#include "collocation.h"

#include <math.h>
#include <string.h>

/* Legendre P_n(x) and P_n'(x) by the three-term recurrence. */
static void legendre(int n, double x, double *p, double *dp)
{
    double p0 = 1.0, p1 = x;
    if (n == 0) { *p = 1.0; *dp = 0.0; return; }
    for (int k = 2; k <= n; k++) {
        double p2 = ((2 * k - 1) * x * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
    }
    *p = p1;
    *dp = n * (x * p1 - p0) / (x * x - 1.0);
}

int abk_gauss_legendre(int npts, double *x, double *w)
{
    if (npts < 1 || npts > 10) return -1;
    for (int i = 0; i < npts; i++) {
        /* Newton from the classical asymptotic guess; converges in a few steps */
        double r = cos(M_PI * (i + 0.75) / (npts + 0.5));
        double p = 0.0, dp = 1.0;
        for (int it = 0; it < 100; it++) {
            legendre(npts, r, &p, &dp);
            double dr = p / dp;
            r -= dr;
            if (fabs(dr) < 1e-16) break;
        }
        legendre(npts, r, &p, &dp);
        /* map [-1, 1] -> [0, 1], ascending order */
        x[npts - 1 - i] = 0.5 * (1.0 + r);
        w[npts - 1 - i] = 1.0 / ((1.0 - r * r) * dp * dp);
    }
    return 0;
}

void abk_lagrange(int ncol, double s, double *l, double *dl)
{
    const int m = ncol;
    for (int k = 0; k <= m; k++) {
        const double sk = (double)k / m;
        double val = 1.0, der = 0.0;
        for (int q = 0; q <= m; q++) {
            if (q == k) continue;
            const double sq = (double)q / m;
            const double fac = (s - sq) / (sk - sq);
            /* product rule, accumulated: (val*fac)' = der*fac + val/(sk-sq) */
            der = der * fac + val / (sk - sq);
            val *= fac;
        }
        l[k] = val;
        if (dl) dl[k] = der;
    }
}

int abk_colloc_init(abk_colloc *c, int ncol)
{
    if (ncol < ABK_NCOL_MIN || ncol > ABK_NCOL_MAX) return -1;
    memset(c, 0, sizeof *c);
    c->ncol = ncol;
    if (abk_gauss_legendre(ncol, c->z, c->gw) != 0) return -1;
    for (int i = 0; i < ncol; i++) abk_lagrange(ncol, c->z[i], c->lv[i], c->ld[i]);
    /* integral of L_k: Gauss with m points is exact for degree m <= 2m-1 */
    for (int k = 0; k <= ncol; k++) {
        double s = 0.0;
        for (int i = 0; i < ncol; i++) s += c->gw[i] * c->lv[i][k];
        c->wq[k] = s;
    }
    /* m-th derivative of L_k = m! / prod_{q != k} (s_k - s_q) */
    double fact = 1.0;
    for (int k = 2; k <= ncol; k++) fact *= k;
    for (int k = 0; k <= ncol; k++) {
        double den = 1.0;
        for (int q = 0; q <= ncol; q++)
            if (q != k) den *= (double)(k - q) / ncol;
        c->dm[k] = fact / den;
    }
    return 0;
}

void abk_colloc_tpoints(const abk_colloc *c, int ntst, const double *tm, double *t)
{
    const int m = c->ncol;
    for (int j = 0; j < ntst; j++) {
        const double h = tm[j + 1] - tm[j];
        for (int k = 0; k < m; k++) t[j * m + k] = tm[j] + k * h / m;
    }
    t[ntst * m] = tm[ntst];
}

void abk_colloc_qweights(const abk_colloc *c, int ntst, const double *tm, double *wq)
{
    const int m = c->ncol;
    for (int q = 0; q <= ntst * m; q++) wq[q] = 0.0;
    for (int j = 0; j < ntst; j++) {
        const double h = tm[j + 1] - tm[j];
        for (int k = 0; k <= m; k++) wq[j * m + k] += h * c->wq[k];
    }
}

int abk_colloc_interval(const abk_colloc *c, int n, int np, double h, const double *uj,
                        abk_rhs_fn fn, void *ctx, double *res, double *jac, double *trace,
                        double *scratch)
{
    const int m = c->ncol;
    const int nr = m * n;
    double *uz = scratch;            /* n */
    double *g = uz + n;              /* n */
    double *dgdu = g + n;            /* n*n */
    double *dgdp = dgdu + n * n;     /* n*np */

    if (jac) memset(jac, 0, sizeof(double) * (size_t)nr * (size_t)(n * (m + 1) + np));
    if (trace) *trace = 0.0;
    for (int i = 0; i < m; i++) {
        for (int r = 0; r < n; r++) {
            double v = 0.0, d = 0.0;
            for (int k = 0; k <= m; k++) {
                v += c->lv[i][k] * uj[k * n + r];
                d += c->ld[i][k] * uj[k * n + r];
            }
            uz[r] = v;
            res[i * n + r] = d;   /* the polynomial's s-derivative; g added below */
        }
        int rc = fn(ctx, uz, g, jac ? dgdu : NULL, jac ? dgdp : NULL);
        if (rc != 0) return rc;
        for (int r = 0; r < n; r++) res[i * n + r] -= h * g[r];
        if (!jac) continue;
        if (trace)
            for (int r = 0; r < n; r++) *trace += c->gw[i] * dgdu[r + r * n];
        for (int k = 0; k <= m; k++) {
            const double lk = c->lv[i][k], dk = c->ld[i][k];
            for (int cc = 0; cc < n; cc++) {
                double *col = jac + (size_t)(k * n + cc) * nr + i * n;
                for (int r = 0; r < n; r++) col[r] = -h * lk * dgdu[r + cc * n];
                col[cc] += dk;
            }
        }
        for (int l = 0; l < np; l++) {
            double *col = jac + (size_t)(n * (m + 1) + l) * nr + i * n;
            for (int r = 0; r < n; r++) col[r] = -h * dgdp[r + l * n];
        }
    }
    return 0;
}
