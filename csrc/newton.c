/*
 * newton.c -- Newton / chord iterations for algebraic continuation.
 *
 * The augmented system is F(u, p) = 0 together with one scalar condition:
 * the pseudo-arclength hyperplane <x - xa, d>_W = sigma (AE_PLANE), the
 * sphere |x - xa|_W = |sigma| (AE_SPHERE: consecutive points exactly one
 * step apart, which is what AUTO-07p's AE steps satisfy, as b.ab.1 shows to
 * 1e-11), or the parameter held fixed (AE_FIXP, n unknowns).  The first NWTN iterations refactor the
 * Jacobian at the current iterate; later ones reuse the last factors
 * (chord).  Convergence follows AUTO: |dp| <= EPSL (1 + |p|) and
 * max|du| <= EPSU (1 + max|u|), tested on the latest correction.
 */
#include "testfn.h"
#include "linalg.h"

#include <math.h>
#include <string.h>

int ae_jacobian(abk_work *w, struct abk_ae_ws *ws, const double *x, const double *par_base, int ijac)
{
    memcpy(ws->parw, par_base, sizeof(double) * ws->np);
    ws->parw[ws->ip] = x[ws->n];
    return abk_call_func_cols(w, x, ws->parw, ijac, ws->f, ws->dfdu, ws->dfdp, 1, &ws->ip);
}

/* A = [F_u F_p; wt .* d] (n1 x n1), or F_u alone (fixp == AE_FIXP). */
static void assemble(struct abk_ae_ws *ws, const double *d, int fixp)
{
    fixp = fixp == AE_FIXP;
    const int n = ws->n, n1 = ws->n1, m = fixp ? n : n1;
    double *A = ws->A;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) A[i + (size_t)j * m] = ws->dfdu[i + (size_t)j * n];
    if (fixp) return;
    const double *fp = ws->dfdp + (size_t)ws->ip * n;
    for (int i = 0; i < n; i++) A[i + (size_t)n * m] = fp[i];
    for (int j = 0; j < n1; j++) A[n + (size_t)j * m] = ws->wt[j] * d[j];
}

int ae_newton(abk_work *w, struct abk_ae_ws *ws, double *x, const double *par_base,
              const double *xa, const double *d, double sigma, int mode, int *nit, int *singular)
{
    const abk_settings *s = &w->s;
    const int fixp = mode == AE_FIXP, sphere = mode == AE_SPHERE;
    const int n = ws->n, m = fixp ? n : ws->n1;
    double *row = ws->vrow;
    int have_lu = 0;
    *nit = 0;
    if (singular) *singular = 0;
    for (int it = 1; it <= s->itnw; it++) {
        int full = !have_lu || it <= s->nwtn;
        int rc = ae_jacobian(w, ws, x, par_base, full ? 2 : 0);
        if (rc != ABK_OK) return rc;
        if (full) {
            if (sphere) {
                /* |x - xa|_W = |sigma|: the gradient direction is (x - xa) / sigma */
                for (int j = 0; j < ws->n1; j++) row[j] = (x[j] - xa[j]) / sigma;
                assemble(ws, row, mode);
            } else {
                assemble(ws, d, mode);
            }
            if (abk_lu_factor(m, ws->A, m, ws->ipiv) != 0) {
                if (singular) *singular = 1;
                *nit = it;
                return AE_NOCONV;
            }
            have_lu = 1;
        }
        for (int i = 0; i < n; i++) ws->rhs[i] = -ws->f[i];
        if (sphere) {
            double r2 = 0.0;
            for (int j = 0; j < ws->n1; j++) r2 += ws->wt[j] * (x[j] - xa[j]) * (x[j] - xa[j]);
            ws->rhs[n] = (sigma * sigma - r2) / (2.0 * sigma);
        } else if (!fixp) {
            double c = 0.0;
            for (int j = 0; j < ws->n1; j++) c += ws->wt[j] * d[j] * (x[j] - xa[j]);
            ws->rhs[n] = sigma - c;
        }
        abk_lu_solve(m, ws->A, m, ws->ipiv, ws->rhs, 1);
        double du = 0.0, umx = 0.0;
        for (int i = 0; i < n; i++) {
            x[i] += ws->rhs[i];
            if (fabs(ws->rhs[i]) > du) du = fabs(ws->rhs[i]);
        }
        double dp = 0.0;
        if (!fixp) {
            x[n] += ws->rhs[n];
            dp = fabs(ws->rhs[n]);
        }
        int finite = isfinite(du) && isfinite(dp);
        for (int i = 0; i < n && finite; i++) {
            if (!isfinite(x[i])) finite = 0;
            if (fabs(x[i]) > umx) umx = fabs(x[i]);
        }
        *nit = it;
        if (!finite || !isfinite(x[n])) return AE_NOCONV;
        if (dp <= s->epsl * (1.0 + fabs(x[n])) && du <= s->epsu * (1.0 + umx)) return ABK_OK;
    }
    return AE_NOCONV;
}
