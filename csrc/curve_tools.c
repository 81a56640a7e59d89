/*
 * curve_tools.c -- the pieces the dense two-parameter curve drivers share: the
 * fold/Hopf curves (cont_loci.c) and the branch-point curves (cont_bploci.c)
 * are both continuations of a dense extended system of N unknowns, with one
 * pseudo-arclength row, and both locate their special points on the chord
 * between two converged points.
 */
#include "loci.h"
#include "linalg.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int abk_curve_correct(const abk_settings *s, int N, double *J, int *ipiv, double *r,
                      const double *wt, const double *d, const double *xa, double sigma,
                      double *x, int ipar)
{
    const int m = N - 1;
    /* the arclength row: <x - xa, d>_W = sigma */
    double c = 0.0;
    for (int j = 0; j < N; j++) {
        J[m + (size_t)j * N] = wt[j] * d[j];
        c += wt[j] * d[j] * (x[j] - xa[j]);
    }
    for (int i = 0; i < m; i++) r[i] = -r[i];
    r[m] = sigma - c;
    if (abk_lu_factor(N, J, N, ipiv) != 0) return ABK_CURVE_SINGULAR;
    abk_lu_solve(N, J, N, ipiv, r, 1);
    /* AUTO's test on the latest correction: EPSL for the parameters, EPSU for the rest */
    double du = 0.0, umx = 0.0, dp = 0.0, pmx = 0.0;
    int finite = 1;
    for (int j = 0; j < N; j++) {
        x[j] += r[j];
        if (!isfinite(x[j])) finite = 0;
        if (j >= ipar) {
            dp = fmax(dp, fabs(r[j]));
            pmx = fmax(pmx, fabs(x[j]));
        } else {
            du = fmax(du, fabs(r[j]));
            umx = fmax(umx, fabs(x[j]));
        }
    }
    if (!finite) return ABK_CURVE_NONFINITE;
    return (dp <= s->epsl * (1.0 + pmx) && du <= s->epsu * (1.0 + umx)) ? 1 : 0;
}

int abk_curve_locate(const abk_settings *s, const abk_chord_locator *L, const void *a,
                     const void *b, void *out, int *found)
{
    *found = 0;
    const double fa = L->value(L->ctx, a), fb = L->value(L->ctx, b);
    double ta = 0.0, tb = 1.0, best = INFINITY;
    abk_bracket br;
    abk_bracket_init(&br, 0.0, fa, 1.0, fb);
    L->copy(L->ctx, L->la, a);
    L->copy(L->ctx, L->lb, b);
    /* at least to EPSS, and to 1e-7 of the chord: the points are cheap here */
    const double tol = s->epss > 0 ? fmin(s->epss, 1e-7) : 1e-10;
    const int maxit = (s->itmx > 0 ? s->itmx : 1) + 20;
    for (int it = 0; it < maxit; it++) {
        const double t = abk_bracket_next(&br);
        const int rc = L->solve(L->ctx, t, L->la, ta, L->lb, tb, L->lt);
        if (rc < 0) return rc;
        if (rc == L->noconv) break;
        const double ft = L->value(L->ctx, L->lt);
        if (!isfinite(ft)) break;
        if (fabs(ft) < best) {
            best = fabs(ft);
            L->copy(L->ctx, out, L->lt);
            *found = 2;
        }
        if (ft == 0.0) break;
        abk_bracket_update(&br, t, ft);
        if (br.side == 1) {
            L->copy(L->ctx, L->lb, L->lt);
            tb = t;
        } else {
            L->copy(L->ctx, L->la, L->lt);
            ta = t;
        }
        if (fabs(br.b - br.a) <= tol || fabs(ft) <= 1e-13 * (fabs(fa) + fabs(fb))) {
            *found = 1;
            break;
        }
    }
    if (*found == 2 && best <= 1e-6 * (fabs(fa) + fabs(fb))) *found = 1;
    return ABK_OK;
}

int abk_curve_fd_jacobian(int m, int N, const double *x, double *xw, double *rp, double *rm,
                          double *J, abk_curve_residual res, void *ctx)
{
    memcpy(xw, x, sizeof(double) * (size_t)N);
    for (int j = 0; j < N; j++) {
        const double h = 1e-6 * (1.0 + fabs(x[j]));
        xw[j] = x[j] + h;
        int rc = res(ctx, xw, rp);
        if (rc != ABK_OK) return rc;
        xw[j] = x[j] - h;
        rc = res(ctx, xw, rm);
        if (rc != ABK_OK) return rc;
        xw[j] = x[j];
        for (int i = 0; i < m; i++) J[i + (size_t)j * N] = (rp[i] - rm[i]) / (2.0 * h);
    }
    return ABK_OK;
}

void abk_curve_point(abk_work *w, const abk_curve_out *o, abk_point *q)
{
    memset(q, 0, sizeof *q);
    q->itp = o->itp;
    q->lab = o->itp % 10 != 0 ? abk_new_label(w, o->itp) : 0;
    q->stable = -1;   /* stability is not a property of a curve point */
    q->new_branch = o->new_branch;
    q->ips = w->s.ips;
    q->ndim = o->ndim;
    q->ntpl = 1;
    q->t = o->t;
    q->u = o->x;
    q->npar = w->s.npar > 0 ? w->s.npar : o->np;
    if (q->npar > o->np) q->npar = o->np;
    q->par = o->par;
    q->nfpr = o->nfpr;
    q->icp = o->icp;
    q->rldot = o->rldot;
    q->udot = o->dir;
    q->measure = o->measure;
    q->umax = o->x;
    q->umin = o->x;
    q->nev = o->nev;
    q->ev_re = o->ev_re;
    q->ev_im = o->ev_im;
    int nins = 0;
    for (int i = 0; i < o->nev; i++)
        if (!(o->ev_re[i] > 0)) nins++;
    q->nins = nins;
    q->niter = o->niter;
    q->ds_next = o->ds;
    q->fn_lp = q->fn_bp = q->fn_hb = q->fn_pd = q->fn_tr = NAN;
    q->fn_bt = q->fn_cp = q->fn_zh = q->fn_hh = q->l1 = NAN;
}

int abk_curve_step(abk_work *w, double *ds, abk_curve_try try_step, void *ctx)
{
    const abk_settings *s = &w->s;
    for (;;) {
        const int rc = try_step(ctx, *ds);
        if (rc < 0) return rc;
        if (rc == 0) return 1;
        if (fabs(*ds) <= s->dsmin * (1.0 + 1e-12)) break;
        *ds *= 0.5;   /* AUTO halves the step down to DSMIN */
        if (fabs(*ds) < s->dsmin) *ds = *ds < 0 ? -s->dsmin : s->dsmin;
        abk_msg(w, 1, "Retrying step");
    }
    abk_msg(w, 1, "No convergence using minimum step size");
    w->any_mx = 1;
    return 0;
}

int abk_curve_in_window(const abk_settings *s, double p, double measure)
{
    return !(p < s->rl0 || p > s->rl1 || measure < s->a0 || measure > s->a1);
}

int abk_curve_next_event(int nloc, int *kinds, const double *t, int *kind)
{
    int best = -1;
    for (int j = 0; j < nloc; j++)
        if (kinds[j] >= 0 && (best < 0 || t[j] < t[best])) best = j;
    if (best >= 0) {
        *kind = kinds[best];
        kinds[best] = -1;
    }
    return best;
}

int abk_curve_stops_at(const abk_work *w, int uz)
{
    return (uz >= 0 && abk_uz_stops(w, uz)) || w->stop_requested;
}

int abk_curve_null_direction(abk_work *w, int m, int N, const double *J, int ip, double *d)
{
    int lw = abk_svd_lwork(m, N);
    double *a = calloc((size_t)m * N + (size_t)N * N + (size_t)N + (size_t)(lw > 1 ? lw : 1),
                       sizeof(double));
    if (!a) return abk_fail(w, ABK_ERR_NOMEM, "out of memory");
    double *vt = a + (size_t)m * N, *sv = vt + (size_t)N * N, *wk = sv + N;
    for (int j = 0; j < N; j++)
        for (int i = 0; i < m; i++) a[i + (size_t)j * m] = J[i + (size_t)j * N];
    int info = abk_svd_right(m, N, a, m, sv, vt, wk, lw);
    int big = 0;
    for (int j = 0; j < N; j++) {
        d[j] = vt[(N - 1) + (size_t)j * N];
        if (fabs(d[j]) > fabs(d[big])) big = j;
    }
    free(a);
    if (info != 0) return abk_fail(w, ABK_ERR_LAPACK, "SVD failed for the first direction");
    double sg = fabs(d[ip]) > 1e-12 ? d[ip] : d[big];
    if (sg < 0)
        for (int j = 0; j < N; j++) d[j] = -d[j];
    return ABK_OK;
}
