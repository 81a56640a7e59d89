/*
 * bploci_system.c -- the extended system of branch-point curves (IPS = 0/1,
 * ISW = 2 / 3; the derivation is at the top of cont_bploci.c): workspace,
 * R(x) and its Jacobian, Newton with the pseudo-arclength condition, and the
 * evaluation of an accepted point.
 */
#include "bploci.h"
#include "linalg.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- workspace ------------------------------------------------------------- */

static size_t pt_len(const bp_ws *ws)
{
    return 2 * (size_t)ws->N + (size_t)ws->np + 2 * (size_t)ws->n + (size_t)(ws->nuz > 0 ? ws->nuz : 1);
}

static int pt_alloc(bp_ws *ws, bp_pt *p)
{
    double *b = calloc(pt_len(ws), sizeof(double));
    memset(p, 0, sizeof *p);
    if (!b) return ABK_ERR_NOMEM;
    p->block = b;
    p->x = b;
    p->dir = b + ws->N;
    p->par = p->dir + ws->N;
    p->ev_re = p->par + ws->np;
    p->ev_im = p->ev_re + ws->n;
    p->uz = p->ev_im + ws->n;
    return ABK_OK;
}

void abk_bpl_copy(const bp_ws *ws, bp_pt *d, const bp_pt *s)
{
    if (d == s) return;
    bp_pt keep = *d;
    *d = *s;
    d->block = keep.block;
    d->x = keep.x;
    d->dir = keep.dir;
    d->par = keep.par;
    d->ev_re = keep.ev_re;
    d->ev_im = keep.ev_im;
    d->uz = keep.uz;
    memcpy(d->block, s->block, pt_len(ws) * sizeof(double));
}

static bp_pt *pt_at(bp_ws *ws, int k)
{
    bp_pt *fixed[] = {&ws->cur, &ws->B, &ws->la, &ws->lb, &ws->lt};
    return k < 5 ? fixed[k] : &ws->ev[k - 5];
}
#define NPTS (5 + BPL_NEV)

void abk_bpl_free(bp_ws *ws)
{
    if (!ws) return;
    for (int k = 0; k < NPTS; k++) free(pt_at(ws, k)->block);
    double *arr[] = {ws->wt, ws->J, ws->r, ws->rp, ws->rm, ws->xw, ws->f, ws->A, ws->fp,
                     ws->f1, ws->f2, ws->up, ws->parw, ws->sec, ws->evA, ws->evwork};
    for (size_t i = 0; i < sizeof arr / sizeof arr[0]; i++) free(arr[i]);
    free(ws->ipiv);
    free(ws);
}

bp_ws *abk_bpl_alloc(abk_work *w)
{
    const abk_settings *s = &w->s;
    bp_ws *ws = calloc(1, sizeof *ws);
    if (!ws) return NULL;
    const int n = s->ndim;
    ws->n = n;
    ws->m = 2 * n + 2;
    ws->N = 2 * n + 3;
    ws->np = w->npar_alloc;
    ws->isw = s->isw;
    ws->ip1 = s->icp[0] - 1;
    ws->ip2 = s->icp[1] - 1;
    ws->ip3 = s->isw == 3 ? s->icp[2] - 1 : -1;
    ws->nuz = s->nuzr + s->nuzstop;
    if (ws->nuz > 2 * ABK_MAXLIST) ws->nuz = 2 * ABK_MAXLIST;
    size_t N = (size_t)ws->N, sn = (size_t)n;
    ws->evlwork = abk_eig_lwork(n);
    ws->wt = calloc(N, sizeof(double));
    ws->J = calloc(N * N, sizeof(double));
    ws->r = calloc(N, sizeof(double));
    ws->rp = calloc(N, sizeof(double));
    ws->rm = calloc(N, sizeof(double));
    ws->xw = calloc(N, sizeof(double));
    ws->sec = calloc(N, sizeof(double));
    ws->f = calloc(sn, sizeof(double));
    ws->fp = calloc(sn, sizeof(double));
    ws->f1 = calloc(sn, sizeof(double));
    ws->f2 = calloc(sn, sizeof(double));
    ws->up = calloc(sn, sizeof(double));
    ws->A = calloc(sn * sn, sizeof(double));
    ws->evA = calloc(sn * sn, sizeof(double));
    ws->evwork = calloc((size_t)(ws->evlwork > 1 ? ws->evlwork : 1), sizeof(double));
    ws->parw = calloc((size_t)ws->np, sizeof(double));
    ws->ipiv = calloc(N, sizeof(int));
    int ok = ws->wt && ws->J && ws->r && ws->rp && ws->rm && ws->xw && ws->sec && ws->f && ws->fp &&
             ws->f1 && ws->f2 && ws->up && ws->A && ws->evA && ws->evwork && ws->parw && ws->ipiv;
    for (int k = 0; ok && k < NPTS; k++)
        if (pt_alloc(ws, pt_at(ws, k)) != ABK_OK) ok = 0;
    if (!ok) {
        abk_bpl_free(ws);
        return NULL;
    }
    /* arclength weights: THU on the states, THL on the free parameters */
    for (int j = 0; j < ws->N; j++) ws->wt[j] = 1.0;
    for (int k = 0; k < s->nthu; k++)
        if (s->thu[k].index >= 1 && s->thu[k].index <= n) ws->wt[s->thu[k].index - 1] = s->thu[k].value;
    for (int k = 0; k < s->nthl; k++) {
        int i = s->thl[k].index - 1;
        if (i == ws->ip1) ws->wt[ws->N - 1] = s->thl[k].value;
        if (i == ws->ip2) ws->wt[2 * n] = s->thl[k].value;
        if (i == ws->ip3) ws->wt[2 * n + 1] = s->thl[k].value;
    }
    return ws;
}

double abk_bpl_vdot(int n, const double *a, const double *b)
{
    double s = 0.0;
    for (int i = 0; i < n; i++) s += a[i] * b[i];
    return s;
}

double abk_bpl_wdot(const bp_ws *ws, const double *a, const double *b)
{
    double s = 0.0;
    for (int j = 0; j < ws->N; j++) s += ws->wt[j] * a[j] * b[j];
    return s;
}

/* ---- the extended system ------------------------------------------------------- */

void abk_bpl_set_par(bp_ws *ws, const double *x, const double *base)
{
    memcpy(ws->parw, base, sizeof(double) * (size_t)ws->np);
    ws->parw[ws->ip1] = x[ws->N - 1];
    ws->parw[ws->ip2] = x[2 * ws->n];
    if (ws->ip3 >= 0) ws->parw[ws->ip3] = x[2 * ws->n + 1];
}

static double b_of(const bp_ws *ws, const double *x) { return ws->isw == 2 ? x[2 * ws->n + 1] : 0.0; }

/* F, F_u (ws->A) and F_p1 (ws->fp) at (u, par).  Without user derivatives
 * central differences with steps ~ eps^(1/3): the residual contains F_u and
 * F_p1, so their truncation error is the error of the computed curve. */
int abk_bpl_derivs(abk_work *w, bp_ws *ws, const double *u, double *par)
{
    const int n = ws->n;
    int rc;
    if (w->s.jac != 0) {
        double *dfdp = calloc((size_t)n * (size_t)ws->np, sizeof(double));
        if (!dfdp) return abk_fail(w, ABK_ERR_NOMEM, "out of memory");
        rc = abk_call_func_cols(w, u, par, 2, ws->f, ws->A, dfdp, 1, &ws->ip1);
        if (rc == ABK_OK) memcpy(ws->fp, dfdp + (size_t)ws->ip1 * n, sizeof(double) * (size_t)n);
        free(dfdp);
        return rc;
    }
    rc = abk_call_func(w, u, par, 0, ws->f, NULL, NULL);
    if (rc != ABK_OK) return rc;
    memcpy(ws->up, u, sizeof(double) * (size_t)n);
    for (int j = 0; j < n; j++) {
        double h = 6e-6 * (1.0 + fabs(u[j]));
        ws->up[j] = u[j] + h;
        if ((rc = abk_call_func(w, ws->up, par, 0, ws->f1, NULL, NULL)) != ABK_OK) return rc;
        ws->up[j] = u[j] - h;
        if ((rc = abk_call_func(w, ws->up, par, 0, ws->f2, NULL, NULL)) != ABK_OK) return rc;
        ws->up[j] = u[j];
        for (int i = 0; i < n; i++) ws->A[i + (size_t)j * n] = (ws->f1[i] - ws->f2[i]) / (2.0 * h);
    }
    double p = par[ws->ip1], h = 6e-6 * (1.0 + fabs(p));
    par[ws->ip1] = p + h;
    rc = abk_call_func(w, u, par, 0, ws->f1, NULL, NULL);
    par[ws->ip1] = p - h;
    if (rc == ABK_OK) rc = abk_call_func(w, u, par, 0, ws->f2, NULL, NULL);
    par[ws->ip1] = p;
    if (rc != ABK_OK) return rc;
    for (int i = 0; i < n; i++) ws->fp[i] = (ws->f1[i] - ws->f2[i]) / (2.0 * h);
    return ABK_OK;
}

/* R(x), m = 2n + 2 values (see the top of the file); leaves F_u in ws->A */
static int residual(abk_work *w, bp_ws *ws, const double *x, const double *base, double *R)
{
    const int n = ws->n;
    abk_bpl_set_par(ws, x, base);
    int rc = abk_bpl_derivs(w, ws, x, ws->parw);
    if (rc != ABK_OK) return rc;
    const double *psi = x + n, b = b_of(ws, x);
    for (int i = 0; i < n; i++) R[i] = ws->f[i] + b * psi[i];
    for (int j = 0; j < n; j++) {   /* (F_u^T psi)_j = column j of F_u . psi */
        const double *col = ws->A + (size_t)j * n;
        R[n + j] = abk_bpl_vdot(n, col, psi);
    }
    R[2 * n] = abk_bpl_vdot(n, psi, psi) - 1.0;
    R[2 * n + 1] = abk_bpl_vdot(n, psi, ws->fp);
    return ABK_OK;
}

typedef struct { abk_work *w; bp_ws *ws; const double *base; } res_ctx;

static int res_at(void *ctx, const double *x, double *r)
{
    res_ctx *c = ctx;
    return residual(c->w, c->ws, x, c->base, r);
}

/* dR/dx (m x N) into rows 0..m-1 of ws->J (leading dimension N), central differences */
int abk_bpl_jacobian(abk_work *w, bp_ws *ws, const double *x, const double *base)
{
    res_ctx c = {w, ws, base};
    return abk_curve_fd_jacobian(ws->m, ws->N, x, ws->xw, ws->rp, ws->rm, ws->J, res_at, &c);
}

/* Newton on R = 0 and <x - xa, d>_W = sigma; x: predictor in, solution out */
int abk_bpl_newton(abk_work *w, bp_ws *ws, double *x, const double *base, const double *xa,
                  const double *d, double sigma, int *nit)
{
    const abk_settings *s = &w->s;
    const int N = ws->N, n = ws->n;   /* rows 0 .. N-2 the system, N-1 the arclength */
    *nit = 0;
    for (int it = 1; it <= s->itnw + 3; it++) {
        int rc = abk_bpl_jacobian(w, ws, x, base);
        if (rc == ABK_OK) rc = residual(w, ws, x, base, ws->r);
        if (rc != ABK_OK) return rc;
        const int c = abk_curve_correct(s, N, ws->J, ws->ipiv, ws->r, ws->wt, d, xa, sigma, x,
                                        2 * n);
        if (c == ABK_CURVE_SINGULAR) return BPL_NOCONV;
        *nit = it;
        if (c == ABK_CURVE_NONFINITE) return BPL_NOCONV;
        if (c == 1) return ABK_OK;
    }
    return BPL_NOCONV;
}

static double measure_of(const abk_work *w, const double *u)
{
    int n = w->s.ndim, ip = w->s.iplt;
    if (ip >= 1 && ip <= n) return u[ip - 1];
    if (ip <= -1 && ip >= -n) return u[-ip - 1];
    return sqrt(abk_bpl_vdot(n, u, u));
}

/* Everything at a converged p->x: unit tangent (oriented along border),
 * eigenvalues of F_u, the fold function, PAR after pvls, UZ functions. */
int abk_bpl_eval(abk_work *w, bp_ws *ws, bp_pt *p, const double *border)
{
    const int n = ws->n, m = ws->m, N = ws->N;
    int rc = abk_bpl_jacobian(w, ws, p->x, p->par);
    if (rc != ABK_OK) return rc;
    for (int j = 0; j < N; j++) ws->J[m + (size_t)j * N] = ws->wt[j] * border[j];
    memset(p->dir, 0, sizeof(double) * (size_t)N);
    p->dir[m] = 1.0;
    if (abk_lu_factor(N, ws->J, N, ws->ipiv) != 0)
        return abk_fail(w, ABK_ERR_LAPACK, "singular extended system on the branch-point curve at PAR(%d) = %g",
                        ws->ip1 + 1, p->x[N - 1]);
    abk_lu_solve(N, ws->J, N, ws->ipiv, p->dir, 1);
    double nz = sqrt(fabs(abk_bpl_wdot(ws, p->dir, p->dir)));
    if (!(nz > 0) || !isfinite(nz)) return abk_fail(w, ABK_ERR_LAPACK, "non-finite tangent on a BP curve");
    if (abk_bpl_wdot(ws, p->dir, border) < 0) nz = -nz;
    for (int j = 0; j < N; j++) p->dir[j] = p->dir[j] / nz + 0.0;
    p->lp = p->dir[N - 1];

    rc = residual(w, ws, p->x, p->par, ws->r);   /* F_u at the point into ws->A */
    if (rc != ABK_OK) return rc;
    memcpy(p->par, ws->parw, sizeof(double) * (size_t)ws->np);
    memcpy(ws->evA, ws->A, sizeof(double) * (size_t)n * n);
    if (abk_eig(n, ws->evA, n, p->ev_re, p->ev_im, ws->evwork, ws->evlwork) != 0)
        for (int i = 0; i < n; i++) p->ev_re[i] = p->ev_im[i] = NAN;
    abk_sort_eigs(n, p->ev_re, p->ev_im);
    p->measure = measure_of(w, p->x);
    if (w->prob.user->pvls) {
        rc = abk_call_pvls_equilibrium(w, n, &ws->tzero, p->x, p->dir, p->measure, p->par);
        if (rc != ABK_OK) return rc;
        abk_bpl_set_par(ws, p->x, p->par);   /* pvls must not move the free parameters */
        memcpy(p->par, ws->parw, sizeof(double) * (size_t)ws->np);
    }
    int nuz = 0;
    double uzv[4 * ABK_MAXLIST];
    abk_uz_eval(w, p->par, uzv, &nuz);
    for (int i = 0; i < ws->nuz && i < nuz; i++) p->uz[i] = uzv[i];
    return ABK_OK;
}
