/*
 * usercall.c -- the kernel's only doors to the user's routines: func with
 * finite checks and finite-difference Jacobians, stpnt, pvls, and getp()
 * with its thread-local solution context.
 *
 * Finite differences (JAC = 0, and dfdp for JAC = -1) are central, with
 * AUTO-style increments: 1e-7 (1 + max|u|) for every state, 1e-7 (1 + |p|)
 * for a parameter p.
 */
#include "internal.h"

#include <math.h>
#include <string.h>

#define FD_REL 1e-7

static __thread const abk_getp_ctx *tls_getp_ctx;

/* Mark which user routine runs (abk_callbacks.user_routine) for a caller that
 * must name it after a crash; two stores per call. */
static inline void enter_user(const abk_work *w, int routine)
{
    if (w->cb.user_routine) *w->cb.user_routine = routine;
}

void abk_set_getp_ctx(const abk_getp_ctx *ctx) { tls_getp_ctx = ctx; }

int abk_call_pvls_equilibrium(abk_work *w, int ndim, const double *t, const double *u,
                              const double *udot, double measure, double *par)
{
    abk_getp_ctx ctx = {ndim, 0, 0, 1, t, u, udot, measure};
    abk_set_getp_ctx(&ctx);
    int rc = abk_call_pvls(w, u, par);
    abk_set_getp_ctx(NULL);
    return rc;
}

/* The principal parameter's value, for messages. */
static void param_note(const abk_work *w, const double *par, char *buf, size_t n)
{
    if (w->s.nicp > 0 && w->s.icp[0] >= 1 && w->s.icp[0] <= w->npar_alloc)
        snprintf(buf, n, "PAR(%d) = %.10g", w->s.icp[0], par[w->s.icp[0] - 1]);
    else
        snprintf(buf, n, "PAR(?)");
}

static int first_nonfinite(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i])) return i;
    return -1;
}

/* The failure report of func (rc != 0, or F(k+1) not finite): out of the
 * hot path, which runs several times per collocation point with JAC = 0. */
static __attribute__((noinline, cold)) int func_failed(abk_work *w, int rc, int k, const double *u,
                                                       const double *par, const double *f,
                                                       const char *what)
{
    char pn[96];
    param_note(w, par, pn, sizeof pn);
    if (rc != 0) return abk_fail(w, ABK_ERR_USER, "func returned %d%s at %s", rc, what, pn);
    return abk_fail(w, ABK_ERR_NONFINITE,
                    "func returned a non-finite value%s: F(%d) = %g at %s (U(1) = %g)",
                    what, k + 1, f[k], pn, u[0]);
}

static inline int raw_func(abk_work *w, const double *u, const double *par, int ijac,
                           double *f, double *dfdu, double *dfdp, const char *what)
{
    const int n = w->s.ndim;
    /* AUTO always hands func real arrays; a user file that writes them even
     * for ijac = 0 must not crash */
    if (!dfdu) dfdu = w->fd_dummy;
    if (!dfdp) dfdp = w->fd_dummy;
    enter_user(w, ABK_ROUTINE_FUNC);
    const int rc = w->prob.user->func(n, u, w->s.icp, par, ijac, f, dfdu, dfdp);
    enter_user(w, ABK_ROUTINE_NONE);
    if (rc != 0) return func_failed(w, rc, 0, u, par, f, what);
    for (int i = 0; i < n; i++)
        if (!isfinite(f[i])) return func_failed(w, 0, i, u, par, f, what);
    return ABK_OK;
}

/* One central-difference column: x is the working copy (of u or of par) in
 * which entry j is perturbed by +-ep; u and par are what func receives (one
 * of them is x).  x[j] is restored from its unperturbed value. */
static inline int central_column(abk_work *w, const double *u, const double *par, double *x, int j,
                                 double ep, double *f0, double *f1, double *col, const char *what)
{
    const int n = w->s.ndim;
    const double xj = x[j];
    x[j] = xj - ep;
    int rc = raw_func(w, u, par, 0, f0, NULL, NULL, what);
    if (rc == ABK_OK) {
        x[j] = xj + ep;
        rc = raw_func(w, u, par, 0, f1, NULL, NULL, what);
    }
    x[j] = xj;
    if (rc != ABK_OK) return rc;
    for (int i = 0; i < n; i++) col[i] = (f1[i] - f0[i]) / (2.0 * ep);
    return ABK_OK;
}

int abk_call_func_cols(abk_work *w, const double *u, const double *par, int ijac,
                       double *f, double *dfdu, double *dfdp, int ncols, const int *cols)
{
    const int n = w->s.ndim;
    const int np = w->npar_alloc;
    const int jac = w->s.jac;
    char pn[96];
    int rc;

    if (ijac <= 0 || jac == 0) {
        rc = raw_func(w, u, par, 0, f, NULL, NULL, "");
        if (rc != ABK_OK || ijac <= 0) return rc;
    } else {
        /* user derivatives: dfdu always, dfdp too when JAC = 1 */
        int uij = (jac == 1 && ijac >= 2) ? 2 : 1;
        memset(dfdu, 0, sizeof(double) * (size_t)n * n);
        if (uij == 2) memset(dfdp, 0, sizeof(double) * (size_t)n * np);
        /* AUTO's interface passes a dfdp array even for ijac = 1 */
        double *dp = dfdp ? dfdp : w->fd_dummy;
        enter_user(w, ABK_ROUTINE_FUNC);
        rc = w->prob.user->func(n, u, w->s.icp, par, uij, f, dfdu, dp);
        enter_user(w, ABK_ROUTINE_NONE);
        if (rc != 0) {
            param_note(w, par, pn, sizeof pn);
            return abk_fail(w, ABK_ERR_USER, "func returned %d at %s", rc, pn);
        }
        int k = first_nonfinite(f, n);
        if (k >= 0) {
            param_note(w, par, pn, sizeof pn);
            return abk_fail(w, ABK_ERR_NONFINITE,
                            "func returned a non-finite value: F(%d) = %g at %s", k + 1, f[k], pn);
        }
        k = first_nonfinite(dfdu, n * n);
        if (k >= 0) {
            param_note(w, par, pn, sizeof pn);
            return abk_fail(w, ABK_ERR_NONFINITE,
                            "func returned a non-finite derivative: dF(%d)/dU(%d) = %g at %s",
                            k % n + 1, k / n + 1, dfdu[k], pn);
        }
        if (uij == 2) {
            for (int c = 0; c < np; c++) {
                if (cols && ncols >= 0) {
                    int want = 0;
                    for (int q = 0; q < ncols; q++) want |= cols[q] == c;
                    if (!want) continue;
                }
                k = first_nonfinite(dfdp + (size_t)c * n, n);
                if (k >= 0) {
                    param_note(w, par, pn, sizeof pn);
                    return abk_fail(w, ABK_ERR_NONFINITE,
                                    "func returned a non-finite derivative: dF(%d)/dPAR(%d) = %g at %s",
                                    k + 1, c + 1, dfdp[(size_t)c * n + k], pn);
                }
            }
            return ABK_OK;
        }
    }

    /* finite differences: dfdu unless the user gave it, then the wanted dfdp columns */
    double *uu = w->fd_u, *pp = w->fd_par, *f0 = w->fd_f0, *f1 = w->fd_f1;
    if (jac == 0) {
        memcpy(uu, u, sizeof(double) * n);
        double umx = 0.0;
        for (int i = 0; i < n; i++)
            if (fabs(u[i]) > umx) umx = fabs(u[i]);
        double ep = FD_REL * (1.0 + umx);
        for (int j = 0; j < n; j++) {
            rc = central_column(w, uu, par, uu, j, ep, f0, f1, dfdu + (size_t)j * n,
                                " (finite-difference dF/dU)");
            if (rc != ABK_OK) return rc;
        }
    }
    if (ijac >= 2) {
        memcpy(pp, par, sizeof(double) * np);
        int nc = cols ? ncols : np;
        for (int q = 0; q < nc; q++) {
            int c = cols ? cols[q] : q;
            if (c < 0 || c >= np) continue;
            double ep = FD_REL * (1.0 + fabs(par[c]));
            rc = central_column(w, u, pp, pp, c, ep, f0, f1, dfdp + (size_t)c * n,
                                " (finite-difference dF/dPAR)");
            if (rc != ABK_OK) return rc;
        }
    }
    return ABK_OK;
}

int abk_call_func(abk_work *w, const double *u, const double *par, int ijac,
                  double *f, double *dfdu, double *dfdp)
{
    return abk_call_func_cols(w, u, par, ijac, f, dfdu, dfdp, -1, NULL);
}

int abk_call_stpnt(abk_work *w, double t, double *u, double *par)
{
    if (!w->prob.user->stpnt)
        return abk_fail(w, ABK_ERR_SETTINGS, "IRS = 0 needs stpnt, but the equations have none");
    enter_user(w, ABK_ROUTINE_STPNT);
    int rc = w->prob.user->stpnt(w->s.ndim, t, u, par);
    enter_user(w, ABK_ROUTINE_NONE);
    if (rc != 0) return abk_fail(w, ABK_ERR_USER, "stpnt returned %d at t = %g", rc, t);
    int k = first_nonfinite(u, w->s.ndim);
    if (k >= 0)
        return abk_fail(w, ABK_ERR_NONFINITE, "stpnt returned a non-finite value: U(%d) = %g at t = %g",
                        k + 1, u[k], t);
    k = first_nonfinite(par, w->npar_alloc);
    if (k >= 0)
        return abk_fail(w, ABK_ERR_NONFINITE, "stpnt returned a non-finite value: PAR(%d) = %g",
                        k + 1, par[k]);
    return ABK_OK;
}

int abk_call_pvls(abk_work *w, const double *u, double *par)
{
    if (!w->prob.user->pvls) return ABK_OK;
    enter_user(w, ABK_ROUTINE_PVLS);
    int rc = w->prob.user->pvls(w->s.ndim, u, par);
    enter_user(w, ABK_ROUTINE_NONE);
    if (rc != 0) return abk_fail(w, ABK_ERR_USER, "pvls returned %d", rc);
    int k = first_nonfinite(par, w->npar_alloc);
    if (k >= 0)
        return abk_fail(w, ABK_ERR_NONFINITE, "pvls returned a non-finite value: PAR(%d) = %g",
                        k + 1, par[k]);
    return ABK_OK;
}

/* ---- getp ------------------------------------------------------------- */

/* Trapezoidal integral over the stored mesh of g(u_i(t)); exact for AE (one point). */
static double mesh_integral(const abk_getp_ctx *c, int i, int squared)
{
    if (c->ntpl <= 1 || !c->t) {
        double v = c->u[i];
        return squared ? v * v : v;
    }
    double s = 0.0;
    for (int j = 0; j + 1 < c->ntpl; j++) {
        double a = c->u[(size_t)j * c->ndim + i], b = c->u[(size_t)(j + 1) * c->ndim + i];
        if (squared) { a *= a; b *= b; }
        s += 0.5 * (a + b) * (c->t[j + 1] - c->t[j]);
    }
    return s;
}

doublereal getp(const char *code, integer ic, const doublereal *u)
{
    const abk_getp_ctx *c = tls_getp_ctx;
    if (!code) return 0.0;
    if (!c || !c->u) {
        /* no context: an algebraic solution passed directly */
        if (!u || ic < 1) return 0.0;
        if (!strncmp(code, "NRM", 3)) return fabs(u[ic - 1]);
        if (!strncmp(code, "INT", 3) || !strncmp(code, "MAX", 3) || !strncmp(code, "MIN", 3) ||
            !strncmp(code, "BV0", 3) || !strncmp(code, "BV1", 3))
            return u[ic - 1];
        return 0.0;
    }
    if (!strncmp(code, "NTST", 4)) return c->ntst;
    if (!strncmp(code, "NCOL", 4)) return c->ncol;
    if (ic < 1 || ic > c->ndim) return 0.0;
    int i = ic - 1, nt = c->ntpl > 0 ? c->ntpl : 1;
    if (!strncmp(code, "NRM", 3)) return sqrt(fabs(mesh_integral(c, i, 1)));
    if (!strncmp(code, "INT", 3)) return mesh_integral(c, i, 0);
    if (!strncmp(code, "BV0", 3)) return c->u[i];
    if (!strncmp(code, "BV1", 3)) return c->u[(size_t)(nt - 1) * c->ndim + i];
    if (!strncmp(code, "MAX", 3) || !strncmp(code, "MIN", 3) ||
        !strncmp(code, "MXT", 3) || !strncmp(code, "MNT", 3)) {
        int want_max = code[1] == 'A' || code[1] == 'X';
        int jbest = 0;
        for (int j = 1; j < nt; j++) {
            double v = c->u[(size_t)j * c->ndim + i], b = c->u[(size_t)jbest * c->ndim + i];
            if (want_max ? v > b : v < b) jbest = j;
        }
        if (code[2] == 'T') return c->t ? c->t[jbest] : 0.0;
        return c->u[(size_t)jbest * c->ndim + i];
    }
    return 0.0;
}
