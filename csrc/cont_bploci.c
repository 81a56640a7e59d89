/*
 * cont_bploci.c -- continuation of branch points of equilibria (IPS = 0/1)
 * started at a labelled BP: ISW = 2 (two parameters, the "non-generic"
 * case, e.g. a symmetric problem whose BPs persist in two parameters) and
 * ISW = 3 (three parameters, the generic case).  This is the definition the
 * AUTO-07p manual gives (sec. 10.8.4: ISW = 2 "in a non-generic (symmetric)
 * system", ISW = 3 "in a generic (non-symmetric) system ... two additional
 * free parameters"); the layout of the unknowns and of the s. records was
 * read off the stock AUTO-07p's output files (docs/constants.md, "ISW").
 *
 * Derivation.  A branch point of F(u, p1) = 0 (n equations, u in R^n) is a
 * solution where the n x (n+1) matrix [F_u  F_p1] has rank n - 1: there is
 * a psi != 0 with psi^T F_u = 0 and psi^T F_p1 = 0.  Counting: the
 * conditions F = 0 (n), F_u^T psi = 0 (n), psi^T F_p1 = 0 (1) and a
 * normalisation <psi, psi> = 1 (1) are 2n + 2 equations in u, psi, p1 and
 * the further free parameters.  So generically (ISW = 3) a BP curve needs
 * p1, p2, p3: 2n + 3 unknowns, a one-dimensional solution set.
 *
 * With only p1, p2 free (ISW = 2) the count is one short; the system is
 * completed by an unknown b that unfolds F:
 *     F(u, p) + b psi = 0,  F_u^T psi = 0,  <psi, psi> = 1,  psi^T F_p1 = 0.
 * Its solutions with b = 0 are branch points of the original problem.  In a
 * problem where BPs are structural (a symmetry, a trivial solution that
 * exists for all p) they form a curve in (p1, p2) and b stays 0 on it; in a
 * generic problem b moves away from 0 and the curve is one of branch points
 * of the perturbed problem F + b psi.  The bordering by psi keeps the
 * Jacobian of the system regular at a BP: the derivative of F + b psi
 * with respect to b is psi, which is exactly the direction missing from
 * the range of F_u (psi spans its left null space).
 *
 * Unknowns x (N = 2n + 3 entries), stored as the stock AUTO-07p stores
 * them in its s. files (NDIM = 2n + 2 values per point, PAR(ICP(1)) as
 * the principal continuation parameter after them):
 *     u (n), psi (n), PAR(ICP(2)), b (ISW = 2) or PAR(ICP(3)) (ISW = 3), PAR(ICP(1))
 * For ISW = 3, b = 0 is fixed, so F(u, p) = 0 exactly.
 *
 * Detection along the curve: LP (type 12), the fold of the curve with
 * respect to PAR(ICP(1)) (the PAR(ICP(1)) component of the unit tangent
 * changes sign; AUTO's "Fold Function" on BP curves), when ILP = 1; UZ
 * (type -14).  End points are 19 (EP), MX -19, regular output points 14:
 * the type base plus 10 (ITPST = 1, a BP curve).  AUTO also prints a "BP
 * Function" on these curves; what it detects is not documented and is not
 * reproduced here (docs/constants.md).
 *
 * This file: the start, the events and the run; the workspace, the system,
 * Newton and the evaluation of a point are in bploci_system.c (bploci.h).
 */
#include "bploci.h"
#include "linalg.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- emission ------------------------------------------------------------------- */

static int emit(abk_work *w, bp_ws *ws, const bp_pt *p, int itp, int new_branch, double ds)
{
    const int n = ws->n, N = ws->N;
    abk_point *q = &ws->out;
    /* the s. record lists ICP(1..2) (ISW = 2) or ICP(1..3) with the
     * derivatives of PAR(ICP(1)) and of the last two unknowns (b or
     * PAR(ICP(3)) last), as the stock AUTO-07p writes them */
    int nf = ws->isw == 3 ? 3 : 2;
    for (int k = 0; k < nf; k++) ws->icp[k] = w->s.icp[k];
    ws->rldot[0] = p->dir[N - 1];
    if (nf == 2) {
        ws->rldot[1] = p->dir[2 * n + 1];
    } else {
        ws->rldot[1] = p->dir[2 * n];
        ws->rldot[2] = p->dir[2 * n + 1];
    }
    const abk_curve_out o = {itp, new_branch, ws->m, ws->np, nf, n, p->niter, p->x, &ws->tzero,
                             p->par, ws->rldot, p->dir, p->ev_re, p->ev_im, ws->icp,
                             p->measure, ds};
    abk_curve_point(w, &o, q);
    q->fn_lp = p->lp;
    q->locus = 1;
    return abk_emit(w, q);
}

/* ---- start ------------------------------------------------------------------------ */

/* The extended start from the restart record: a one-parameter BP (NDIM = n:
 * psi from the SVD of F_u, b = 0) or a point of an earlier BP curve (its
 * stored extended state, NDIM = 2n + 2). */
static int build_start(abk_work *w, bp_ws *ws, bp_pt *p)
{
    const abk_solution *st = w->start;
    const int n = ws->n, N = ws->N;
    memset(p->x, 0, sizeof(double) * (size_t)N);
    int np = st->npar < ws->np ? st->npar : ws->np;
    memcpy(p->par, st->par, sizeof(double) * (size_t)np);
    p->x[N - 1] = p->par[ws->ip1];
    if (st->ndim == ws->m) {
        memcpy(p->x, st->u, sizeof(double) * (size_t)ws->m);
        return ABK_OK;
    }
    if (st->ndim != n)
        return abk_fail(w, ABK_ERR_START,
                        "ISW = %d: the restart record (label %d) has %d values per point; expected NDIM = %d "
                        "(a one-parameter BP) or %d (a point of a BP curve)",
                        ws->isw, st->lab, st->ndim, n, ws->m);
    memcpy(p->x, st->u, sizeof(double) * (size_t)n);
    p->x[2 * n] = p->par[ws->ip2];
    p->x[2 * n + 1] = ws->ip3 >= 0 ? p->par[ws->ip3] : 0.0;
    abk_bpl_set_par(ws, p->x, p->par);
    int rc = abk_bpl_derivs(w, ws, p->x, ws->parw);
    if (rc != ABK_OK) return rc;
    /* psi: the left singular vector of F_u for its smallest singular value,
     * i.e. the right one of F_u^T */
    int lw = abk_svd_lwork(n, n);
    double *a = calloc((size_t)n * n * 2 + (size_t)n + (size_t)(lw > 1 ? lw : 1), sizeof(double));
    if (!a) return abk_fail(w, ABK_ERR_NOMEM, "out of memory");
    double *vt = a + (size_t)n * n, *sv = vt + (size_t)n * n, *wk = sv + n;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) a[i + (size_t)j * n] = ws->A[j + (size_t)i * n];
    int info = abk_svd_right(n, n, a, n, sv, vt, wk, lw);
    double *psi = p->x + n;
    int big = 0;
    for (int j = 0; j < n; j++) {
        psi[j] = vt[(n - 1) + (size_t)j * n];
        if (fabs(psi[j]) > fabs(psi[big])) big = j;
    }
    free(a);
    if (info != 0) return abk_fail(w, ABK_ERR_LAPACK, "SVD failed at the branch-point start");
    double sg = psi[big] < 0 ? -1.0 : 1.0, nn = sqrt(abk_bpl_vdot(n, psi, psi));
    for (int j = 0; j < n; j++) psi[j] *= sg / nn;
    return ABK_OK;
}

/* ---- events ------------------------------------------------------------------------ */

static double fval(const bp_pt *p, int k) { return k == 0 ? p->lp : p->uz[k - 1]; }


/* the point at chord fraction t between a and b (interpolated from the
 * bracket ends pa, pb), corrected on the plane normal to the chord */
static int chord_point(abk_work *w, bp_ws *ws, const bp_pt *a, const bp_pt *b, double t, const bp_pt *pa,
                       double ta, const bp_pt *pb, double tb, bp_pt *out)
{
    const int N = ws->N;
    double *c = ws->sec;
    for (int j = 0; j < N; j++) c[j] = b->x[j] - a->x[j];
    double L = sqrt(fabs(abk_bpl_wdot(ws, c, c)));
    if (!(L > 0)) return BPL_NOCONV;
    for (int j = 0; j < N; j++) c[j] /= L;
    double f = tb != ta ? (t - ta) / (tb - ta) : 0.0;
    for (int j = 0; j < N; j++) out->x[j] = pa->x[j] + f * (pb->x[j] - pa->x[j]);
    memcpy(out->par, a->par, sizeof(double) * (size_t)ws->np);
    int nit = 0;
    int rc = abk_bpl_newton(w, ws, out->x, a->par, a->x, c, t * L, &nit);
    if (rc != ABK_OK) return rc;
    out->niter = nit;
    out->t = t;
    return abk_bpl_eval(w, ws, out, a->dir);
}

/* the chord-bracket location of curve_tools.c, on this driver's points */
typedef struct { abk_work *w; bp_ws *ws; const bp_pt *a, *b; int k; } chord_ctx;

static int chord_solve(void *ctx, double t, const void *la, double ta, const void *lb, double tb,
                       void *lt)
{
    chord_ctx *c = ctx;
    return chord_point(c->w, c->ws, c->a, c->b, t, la, ta, lb, tb, lt);
}

static double chord_value(void *ctx, const void *p)
{
    chord_ctx *c = ctx;
    return fval(p, c->k);
}

static void chord_copy(void *ctx, void *dst, const void *src)
{
    chord_ctx *c = ctx;
    abk_bpl_copy(c->ws, dst, src);
}

/* the zero of event function k between a and b into out; *found = 1 on success */
static int locate(abk_work *w, bp_ws *ws, const bp_pt *a, const bp_pt *b, int k, bp_pt *out, int *found)
{
    chord_ctx c = {w, ws, a, b, k};
    abk_chord_locator L = {&c, chord_solve, chord_value, chord_copy, BPL_NOCONV,
                           &ws->la, &ws->lb, &ws->lt};
    return abk_curve_locate(&w->s, &L, a, b, out, found);
}

static int window_ok(const abk_work *w, const bp_ws *ws, const bp_pt *p)
{
    return abk_curve_in_window(&w->s, p->x[ws->N - 1], p->measure);
}

/* locate the LP / UZ events between cur and B and emit them in order along the chord */
static int analyse(abk_work *w, bp_ws *ws, double ds, int first, int *stop)
{
    int kinds[BPL_NEV], nloc = 0;
    *stop = 0;
    for (int k = 0; k < 1 + ws->nuz && nloc < BPL_NEV; k++) {
        if (k == 0 && !abk_detect_enabled(w, ABK_TY_LP)) continue;
        if (first && k > 0 && abk_curve_start_zero(fval(&ws->cur, k), fval(&ws->B, k))) continue;
        if (!abk_curve_sign_change(fval(&ws->cur, k), fval(&ws->B, k))) continue;
        int found = 0;
        int rc = locate(w, ws, &ws->cur, &ws->B, k, &ws->ev[nloc], &found);
        if (rc != ABK_OK) return rc;
        if (!found) {
            abk_msg(w, 1, "Possible special point (%s) could not be located", k == 0 ? "LP" : "UZ");
            continue;
        }
        kinds[nloc++] = k;
    }
    double ts[BPL_NEV];
    for (int j = 0; j < nloc; j++) ts[j] = ws->ev[j].t;
    for (int best, k; (best = abk_curve_next_event(nloc, kinds, ts, &k)) >= 0;) {
        bp_pt *e = &ws->ev[best];
        if (!window_ok(w, ws, e)) continue;
        int rc = emit(w, ws, e, k == 0 ? 12 : -14, 0, ds);
        if (rc != ABK_OK) return rc;
        if ((*stop = abk_curve_stops_at(w, k - 1))) return ABK_OK;
    }
    return ABK_OK;
}

/* ---- the run ------------------------------------------------------------------------ */

/* a step from cur with size ds into B: tangent predictor, corrector on the plane
 * normal to the tangent, then the evaluation (for abk_curve_step) */
typedef struct { abk_work *w; bp_ws *ws; bp_pt *cur, *B; } step_ctx;

static int try_step(void *ctx, double ds)
{
    step_ctx *c = ctx;
    bp_ws *ws = c->ws;
    bp_pt *cur = c->cur, *B = c->B;
    for (int j = 0; j < ws->N; j++) B->x[j] = cur->x[j] + ds * cur->dir[j];
    memcpy(B->par, cur->par, sizeof(double) * (size_t)ws->np);
    int nit = 0;
    int rc = abk_bpl_newton(c->w, ws, B->x, cur->par, cur->x, cur->dir, ds, &nit);
    if (rc != ABK_OK) return rc;
    B->niter = nit;
    return abk_bpl_eval(c->w, ws, B, cur->dir);
}

static int run(abk_work *w, bp_ws *ws)
{
    const abk_settings *s = &w->s;
    const int N = ws->N, m = ws->m;
    bp_pt *cur = &ws->cur, *B = &ws->B;
    int rc = build_start(w, ws, cur);
    if (rc != ABK_OK) return rc;
    /* correct the start with PAR(ICP(1)) fixed, else with PAR(ICP(2)) fixed */
    int nit = 0;
    double *x0 = calloc((size_t)N, sizeof(double));
    if (!x0) return abk_fail(w, ABK_ERR_NOMEM, "out of memory");
    memcpy(x0, cur->x, sizeof(double) * (size_t)N);
    for (int tryp = 0; tryp < 2; tryp++) {
        double *d = ws->sec;
        int j = tryp == 0 ? N - 1 : 2 * ws->n;
        memset(d, 0, sizeof(double) * (size_t)N);
        d[j] = 1.0 / ws->wt[j];
        memcpy(cur->x, x0, sizeof(double) * (size_t)N);
        rc = abk_bpl_newton(w, ws, cur->x, cur->par, x0, d, 0.0, &nit);
        if (rc <= ABK_OK) break;
    }
    free(x0);
    if (rc < 0) return rc;
    if (rc != ABK_OK)
        return abk_fail(w, ABK_ERR_START,
                        "ISW = %d: the branch-point system does not converge at the start (label %d); is it a "
                        "BP of PAR(%d)?", ws->isw, w->start->lab, ws->ip1 + 1);
    abk_bpl_set_par(ws, cur->x, cur->par);
    memcpy(cur->par, ws->parw, sizeof(double) * (size_t)ws->np);
    /* first direction: the null vector of dR/dx, PAR(ICP(1)) increasing */
    rc = abk_bpl_jacobian(w, ws, cur->x, cur->par);
    if (rc != ABK_OK) return rc;
    rc = abk_curve_null_direction(w, m, N, ws->J, N - 1, B->dir);   /* B is free until the first step */
    if (rc != ABK_OK) return rc;
    rc = abk_bpl_eval(w, ws, cur, B->dir);
    if (rc != ABK_OK) return rc;

    w->ntot = 0;
    w->nbranches++;
    w->info.nbranches = w->nbranches;
    double ds = abk_clamp_ds(s, s->ds);
    rc = emit(w, ws, cur, 0, 1, ds);
    if (rc != ABK_OK || w->stop_requested) return rc;
    for (long step = 0; step < BPL_SAFETY; step++) {
        step_ctx sc = {w, ws, cur, B};
        rc = abk_curve_step(w, &ds, try_step, &sc);
        if (rc < 0) return rc;
        if (rc == 0) return emit(w, ws, cur, -19, 0, ds);
        double ds_next = s->iads > 0 ? abk_adapt_ds(s, ds, B->niter) : ds;
        int stop = 0;
        rc = analyse(w, ws, ds, step == 0, &stop);
        if (rc != ABK_OK || stop) return rc;
        if (!window_ok(w, ws, B)) return emit(w, ws, B, 19, 0, ds_next);
        int itp = 0;
        if (s->nmx > 0 && w->ntot + 1 >= s->nmx)
            itp = 19;
        else if (s->npr > 0 && (w->ntot + 1) % s->npr == 0)
            itp = 14;
        if ((rc = emit(w, ws, B, itp, 0, ds_next)) != ABK_OK) return rc;
        abk_bpl_copy(ws, cur, B);
        ds = ds_next;
        if (itp == 19 || w->stop_requested) return ABK_OK;
    }
    return ABK_OK;
}

int abk_bploci_solve(abk_work *w)
{
    const abk_settings *s = &w->s;
    int need = s->isw == 3 ? 3 : 2;
    if (!w->start)
        return abk_fail(w, ABK_ERR_SETTINGS, "ISW = %d needs a restart point (IRS = the label of a BP)", s->isw);
    if (s->nicp < need)
        return abk_fail(w, ABK_ERR_SETTINGS,
                        "ISW = %d at a branch point needs %d continuation parameters in ICP (got %d)", s->isw,
                        need, s->nicp);
    /* a BP of a one-parameter branch (1) or any labelled point of a BP curve (1x, -1x) */
    int t = s->start_type;
    if (!(t % 10 == ABK_TY_BP || abs(t) / 10 == 1))
        return abk_fail(w, ABK_ERR_START,
                        "ISW = %d with IPS = %d continues branch points: start from a BP label (or a point "
                        "of a BP curve); label %d has type %d", s->isw, s->ips, w->start->lab, t);
    for (int i = 0; i < need; i++)
        for (int j = i + 1; j < need; j++)
            if (s->icp[i] == s->icp[j])
                return abk_fail(w, ABK_ERR_SETTINGS, "ISW = %d: ICP lists PAR(%d) twice", s->isw, s->icp[i]);
    bp_ws *ws = abk_bpl_alloc(w);
    if (!ws) return abk_fail(w, ABK_ERR_NOMEM, "out of memory for the branch-point curve workspace");
    int rc = run(w, ws);
    abk_bpl_free(ws);
    if (rc < 0) return rc;
    if (w->info.message[0] == 0)
        snprintf(w->info.message, sizeof w->info.message, "%s",
                 w->any_mx ? "MX: no convergence at DSMIN" : w->stop_requested ? "stopped" : "normal end");
    return w->any_mx ? ABK_MX : ABK_OK;
}
