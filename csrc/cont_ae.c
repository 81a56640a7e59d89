/*
 * cont_ae.c -- the algebraic continuation driver (IPS = 0 without
 * stability, IPS = 1 equilibria with eigenvalues), AUTO-07p style.
 *
 * Per branch: correct the start point, find the first direction, emit the
 * start, then step by pseudo-arclength (Newton, step-size control, retries
 * down to DSMIN, MX below it).  After every accepted step the interval from
 * the previous point is analysed (analyze()): sign changes of the fold and
 * BP test functions, UZ functions, and the number of unstable eigenvalues.
 * When the data at the two ends cannot be explained by at most one
 * LP/BP/HB crossing (two Hopf points in one step, a fold hiding a Hopf
 * point, ...) the interval is bisected (re-solved midpoints) until every
 * piece is simple, then each crossing is located.  As in AUTO, a located
 * point takes the place of the step point and continuation proceeds from
 * it; the test-function data just past it are those of the step point.
 *
 * Step geometry, as measured on AUTO-07p's own runs (b.ab.1, b.lor.1,
 * b.pf reproduced to 1e-11 before the first special point): consecutive
 * points lie exactly one step apart (|x_k+1 - x_k|_W = |ds|, Newton on
 * that sphere), the predictor is the secant of the previous step, and a
 * start without a stored direction takes one hidden step along the null
 * vector and computes the second point one step on from there.  The
 * first step off a branch point uses the plane normal to the new
 * direction instead.
 *
 * Automatic branch switching (MXBF != 0, ISW = 1): after a branch ends,
 * every queued BP starts new branches along the second null direction,
 * both ways (one way for MXBF < 0).
 */
#include "testfn.h"
#include "loci.h"
#include "linalg.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define AE_SAFETY_STEPS 1000000   /* NMX = 0 means unlimited: cap runaway branches */
#define AE_BPQ_MAX 256
#define AE_REFINE_BUDGET (4 * AE_MAXDEPTH)   /* midpoints per step at most */

enum { END_NONE = 0, END_EP, END_MX, END_STOP };

typedef struct {
    int nemit;      /* located points emitted in this step */
    int end;        /* END_* requested by a located point */
    double ds_next;
} step_ctx;

/* ---- workspace -------------------------------------------------------- */

int abk_ae_alloc(abk_work *w)
{
    const abk_settings *s = &w->s;
    struct abk_ae_ws *ws = calloc(1, sizeof *ws);
    if (!ws) return abk_fail(w, ABK_ERR_NOMEM, "out of memory for the AE workspace");
    w->ae = ws;
    int n = s->ndim, n1 = n + 1;
    ws->n = n;
    ws->n1 = n1;
    ws->ip = s->icp[0] - 1;
    ws->np = w->npar_alloc;
    ws->nuz = s->nuzr + s->nuzstop;
    ws->ev_on = s->ips == 1;
    ws->lp_on = abk_detect_enabled(w, ABK_TY_LP);
    ws->bp_on = abk_detect_enabled(w, ABK_TY_BP);
    ws->hb_on = ws->ev_on && abk_detect_enabled(w, ABK_TY_HB);

    size_t sn = (size_t)n, sn1 = (size_t)n1, snp = (size_t)ws->np;
    ws->wt = calloc(sn1, sizeof(double));
    ws->A = calloc(sn1 * sn1, sizeof(double));
    ws->ipiv = calloc(sn1, sizeof(int));
    ws->rhs = calloc(sn1, sizeof(double));
    ws->f = calloc(sn, sizeof(double));
    ws->dfdu = calloc(sn * sn, sizeof(double));
    ws->dfdp = calloc(sn * snp, sizeof(double));
    ws->evA = calloc(sn * sn, sizeof(double));
    ws->evlwork = abk_eig_lwork(n);
    ws->evwork = calloc((size_t)ws->evlwork, sizeof(double));
    ws->svdA = calloc(sn * sn1, sizeof(double));
    ws->svds = calloc(sn1, sizeof(double));
    ws->svdvt = calloc(sn1 * sn1, sizeof(double));
    ws->svdlwork = abk_svd_lwork(n, n1);
    ws->svdwork = calloc((size_t)ws->svdlwork, sizeof(double));
    ws->parw = calloc(snp, sizeof(double));
    ws->vtmp = calloc(sn1, sizeof(double));
    ws->vrow = calloc(sn1, sizeof(double));
    ws->sec = calloc(sn1, sizeof(double));
    if (!ws->wt || !ws->A || !ws->ipiv || !ws->rhs || !ws->f || !ws->dfdu || !ws->dfdp || !ws->evA ||
        !ws->evwork || !ws->svdA || !ws->svds || !ws->svdvt || !ws->svdwork || !ws->parw || !ws->vtmp ||
        !ws->vrow || !ws->sec)
        return abk_fail(w, ABK_ERR_NOMEM, "out of memory for the AE workspace");

    for (int i = 0; i < n; i++) ws->wt[i] = 1.0;
    for (int k = 0; k < s->nthu; k++) ws->wt[s->thu[k].index - 1] = s->thu[k].value;
    ws->wt[n] = 1.0;
    for (int k = 0; k < s->nthl; k++)
        if (s->thl[k].index == s->icp[0]) ws->wt[n] = s->thl[k].value;

    ae_pt *pts[] = {&ws->cur, &ws->eff, &ws->B, &ws->pre, &ws->last, &ws->la, &ws->lb, &ws->lt};
    for (size_t k = 0; k < sizeof pts / sizeof pts[0]; k++)
        if (ae_pt_alloc(ws, pts[k]) != ABK_OK) return abk_fail(w, ABK_ERR_NOMEM, "out of memory");
    for (int k = 0; k <= AE_MAXDEPTH; k++)
        if (ae_pt_alloc(ws, &ws->mid[k]) != ABK_OK) return abk_fail(w, ABK_ERR_NOMEM, "out of memory");
    ws->nevs_cap = 3 + ws->nuz;
    ws->evs = calloc((size_t)ws->nevs_cap, sizeof(ae_pt));
    ws->evs_kind = calloc((size_t)ws->nevs_cap, sizeof(int));
    ws->evs_uzi = calloc((size_t)ws->nevs_cap, sizeof(int));
    if (!ws->evs || !ws->evs_kind || !ws->evs_uzi) return abk_fail(w, ABK_ERR_NOMEM, "out of memory");
    for (int k = 0; k < ws->nevs_cap; k++)
        if (ae_pt_alloc(ws, &ws->evs[k]) != ABK_OK) return abk_fail(w, ABK_ERR_NOMEM, "out of memory");

    int mx = abs(s->mxbf);
    if (mx > 0 && s->isw == 1 && ws->bp_on) {
        ws->bpq_cap = mx < AE_BPQ_MAX ? mx : AE_BPQ_MAX;
        ws->bpq = calloc((size_t)ws->bpq_cap, sizeof(ae_bp_entry));
        if (!ws->bpq) return abk_fail(w, ABK_ERR_NOMEM, "out of memory");
        for (int k = 0; k < ws->bpq_cap; k++)
            if (ae_pt_alloc(ws, &ws->bpq[k].pt) != ABK_OK) return abk_fail(w, ABK_ERR_NOMEM, "out of memory");
    }
    return ABK_OK;
}

void abk_ae_free(abk_work *w)
{
    struct abk_ae_ws *ws = w->ae;
    if (!ws) return;
    ae_pt *pts[] = {&ws->cur, &ws->eff, &ws->B, &ws->pre, &ws->last, &ws->la, &ws->lb, &ws->lt};
    for (size_t k = 0; k < sizeof pts / sizeof pts[0]; k++) ae_pt_free(pts[k]);
    for (int k = 0; k <= AE_MAXDEPTH; k++) ae_pt_free(&ws->mid[k]);
    if (ws->evs)
        for (int k = 0; k < ws->nevs_cap; k++) ae_pt_free(&ws->evs[k]);
    if (ws->bpq)
        for (int k = 0; k < ws->bpq_cap; k++) ae_pt_free(&ws->bpq[k].pt);
    free(ws->evs);
    free(ws->evs_kind);
    free(ws->evs_uzi);
    free(ws->bpq);
    free(ws->wt);
    free(ws->A);
    free(ws->ipiv);
    free(ws->rhs);
    free(ws->f);
    free(ws->dfdu);
    free(ws->dfdp);
    free(ws->evA);
    free(ws->evwork);
    free(ws->svdA);
    free(ws->svds);
    free(ws->svdvt);
    free(ws->svdwork);
    free(ws->parw);
    free(ws->vtmp);
    free(ws->vrow);
    free(ws->sec);
    free(ws);
    w->ae = NULL;
}

/* ---- emission ----------------------------------------------------------- */

static int window_ok(const abk_work *w, const struct abk_ae_ws *ws, const ae_pt *p)
{
    double pv = p->x[ws->n];
    return !(pv < w->s.rl0 || pv > w->s.rl1 || p->measure < w->s.a0 || p->measure > w->s.a1);
}

static int emit_point(abk_work *w, struct abk_ae_ws *ws, const ae_pt *p, int itp, int stable,
                      int new_branch, double ds_next)
{
    abk_point *q = &ws->out;
    memset(q, 0, sizeof *q);
    q->itp = itp;
    q->lab = (itp % 10 != 0) ? abk_new_label(w, itp) : 0;
    q->stable = ws->ev_on ? stable : -1;
    q->new_branch = new_branch;
    q->ips = w->s.ips;
    q->ndim = ws->n;
    q->ntst = 0;
    q->ncol = 0;
    q->ntpl = 1;
    q->t = &ws->tzero;
    q->u = p->x;
    q->npar = w->s.npar > 0 ? w->s.npar : ws->np;
    if (q->npar > ws->np) q->npar = ws->np;
    q->par = p->par;
    q->nfpr = 1;
    q->icp = &w->s.icp[0];
    q->rldot = &p->dir[ws->n];
    q->udot = p->dir;
    q->measure = p->measure;
    q->umax = p->x;
    q->umin = p->x;
    q->nev = ws->ev_on ? ws->n : 0;
    q->ev_re = ws->ev_on ? p->ev_re : NULL;
    q->ev_im = ws->ev_on ? p->ev_im : NULL;
    q->ev_logabs = NULL;
    q->nins = ws->ev_on ? p->nins : 0;
    q->niter = p->niter;
    q->ds_next = ds_next;
    q->fn_lp = ws->lp_on ? p->f_lp : NAN;
    q->fn_bp = ws->bp_on ? p->f_bp : NAN;
    q->fn_hb = ws->hb_on ? (p->has_cpx ? p->f_hb : 0.0) : NAN;
    q->fn_pd = NAN;
    q->fn_tr = NAN;
    q->fn_bt = q->fn_cp = q->fn_zh = q->fn_hh = q->l1 = NAN;
    if (itp % 10 == ABK_TY_HB && ws->ev_on && p->has_cpx) {   /* sub- or supercritical (lyapunov.c) */
        int rc = abk_lyapunov1(w, p->x, p->par, p->omega, &q->l1);
        if (rc != ABK_OK) return rc;
    }
    return abk_emit(w, q);
}

static const char *kind_name(int kind)
{
    static const char *names[] = {"LP", "BP", "HB", "UZ"};
    return names[kind];
}

/* Emit a located point (if inside the window) and do its bookkeeping. */
static int emit_located(abk_work *w, struct abk_ae_ws *ws, const ae_pt *p, int kind, int uzi,
                        int stable_left, int nunst_right, step_ctx *sc)
{
    static const int itp_of[] = {ABK_TY_LP, ABK_TY_BP, ABK_TY_HB, ABK_TY_UZ};
    if (!window_ok(w, ws, p)) return ABK_OK;   /* past RL0/RL1/A0/A1: the step point ends the branch */
    int stable = kind == AE_EV_UZ ? p->nunst == 0 : stable_left;
    int rc = emit_point(w, ws, p, itp_of[kind], stable, 0, sc->ds_next);
    if (rc != ABK_OK) return rc;
    ae_pt_copy(ws, &ws->last, p);
    sc->nemit++;
    if (kind == AE_EV_BP && ws->bpq) {
        if (ws->nbpq < ws->bpq_cap) {
            ae_pt_copy(ws, &ws->bpq[ws->nbpq].pt, p);
            ws->bpq[ws->nbpq].lab = w->lab;
            ws->bpq[ws->nbpq].nunst_after = nunst_right;
            ws->nbpq++;
        }
    }
    if (kind == AE_EV_UZ && abk_uz_stops(w, uzi)) sc->end = END_STOP;
    if (w->stop_requested) sc->end = END_STOP;
    return ABK_OK;
}

/* ---- interval analysis -------------------------------------------------- */

static int analyze(abk_work *w, struct abk_ae_ws *ws, const ae_pt *gx, const ae_pt *dx,
                   const ae_pt *y, int depth, step_ctx *sc);

/* Split [gx, y] at its chord midpoint and analyse both halves.  Returns
 * AE_NOCONV (nothing done) when the midpoint does not converge. */
static int bisect(abk_work *w, struct abk_ae_ws *ws, const ae_pt *gx, const ae_pt *dx,
                  const ae_pt *y, int depth, step_ctx *sc)
{
    if (ws->refine_budget <= 0) return AE_NOCONV;   /* bounded work per step */
    ws->refine_budget--;
    ae_pt *m = &ws->mid[depth];
    int rc = ae_chord_point(w, ws, gx, y, 0.5, gx, 0.0, y, 1.0, m);
    if (rc != ABK_OK) return rc;
    rc = analyze(w, ws, gx, dx, m, depth + 1, sc);
    if (rc != ABK_OK || sc->end) return rc;
    return analyze(w, ws, m, m, y, depth + 1, sc);
}

static int sgn_differs(double a, double b) { return (a > 0) != (b > 0); }

static int analyze(abk_work *w, struct abk_ae_ws *ws, const ae_pt *gx, const ae_pt *dx,
                   const ae_pt *y, int depth, step_ctx *sc)
{
    int lpc = sgn_differs(dx->f_lp, y->f_lp);
    int bpc = sgn_differs(dx->f_bp, y->f_bp);
    int dn = ws->ev_on ? y->nrob - dx->nrob : 0;
    int r = lpc + bpc;
    int hbchk = ws->hb_on;
    int ncx = hbchk ? ae_cpx_crossings(ws, dx, y) : 0;
    double om0 = ws->hb_om0, om1 = ws->hb_om1, re0 = ws->hb_re0, re1 = ws->hb_re1;
    int simple = 1;
    if ((lpc && ws->lp_on) + (bpc && ws->bp_on) >= 2) simple = 0;
    if (hbchk) {
        /* every real crossing (LP or BP) moves one eigenvalue through 0, a
         * Hopf crossing two; anything else hides more than one event */
        if (r >= 2)
            simple = 0;
        else if (r == 1 && abs(dn) != 1)
            simple = 0;
        else if (r == 0 && dn != 0 && abs(dn) != 2)
            simple = 0;
        else if (ncx >= 2 || (r == 1 && ncx >= 1))
            simple = 0;   /* the pair structure shows more crossings than the counts */
    }
    int can_refine = depth < AE_MAXDEPTH;
    if (!simple && can_refine) {
        abk_msg(w, 0, "Refining a step: LP %d BP %d, unstable %d -> %d, Hopf pairs crossing %d (level %d)",
                lpc, bpc, dx->nrob, y->nrob, ncx, depth + 1);
        int rc = bisect(w, ws, gx, dx, y, depth, sc);
        if (rc != AE_NOCONV) return rc;
        can_refine = 0;   /* the midpoint failed: locate what can be located */
    }
    if (!simple)
        abk_msg(w, 1, "Possible special point: several events in one step could not be separated");

    int nloc = 0, found = 0, rc;
    /* Hopf: the counts say one pair crossed; or, when the step could not be
     * split, whatever crossing the pair structure shows */
    int want_hb = hbchk && r == 0 && (abs(dn) == 2 || (!simple && (dn != 0 || ncx > 0)));
    int want[3] = {lpc && ws->lp_on, bpc && ws->bp_on, want_hb};
    for (int kind = AE_EV_LP; kind <= AE_EV_HB; kind++) {
        if (!want[kind]) continue;
        ae_pt *e = &ws->evs[nloc];
        ws->hb_track = kind == AE_EV_HB && ncx == 1;
        ws->hb_om0 = om0;
        ws->hb_om1 = om1;
        ws->hb_re0 = re0;
        ws->hb_re1 = re1;
        rc = ae_locate(w, ws, gx, dx, y, kind, 0, e, &found);
        if (rc != ABK_OK) return rc;
        if (kind == AE_EV_HB && found) {
            /* a genuine crossing has a near-zero real part; a jump between
             * two pairs does not */
            double lim = ws->hb_track ? 0.01 * fmax(fabs(re0), fabs(re1))
                                      : 0.01 * fmax(fabs(dx->f_hb), fabs(y->f_hb));
            if (!(fabs(ae_fval(ws, e, AE_EV_HB, 0)) <= lim)) found = 0;
        }
        ws->hb_track = 0;
        if (!found) {
            if (can_refine) {
                rc = bisect(w, ws, gx, dx, y, depth, sc);
                if (rc != AE_NOCONV) return rc;
                can_refine = 0;
            }
            abk_msg(w, 1, "Possible special point (%s) could not be located", kind_name(kind));
            continue;
        }
        if (found == 2)
            abk_msg(w, 1, "Location of %s did not converge in ITMX iterations", kind_name(kind));
        /* the located crossing must account for the stability change */
        if (hbchk && simple && can_refine) {
            int m = kind == AE_EV_HB ? 2 : 1;
            int excl = ae_nunst_excluding(ws, e, kind);
            if (dx->nrob + y->nrob != 2 * excl + m) {
                abk_msg(w, 0, "Refining a step: the %s found does not explain unstable %d -> %d (level %d)",
                        kind_name(kind), dx->nrob, y->nrob, depth + 1);
                rc = bisect(w, ws, gx, dx, y, depth, sc);
                if (rc != AE_NOCONV) return rc;
                can_refine = 0;
            }
        }
        ws->evs_kind[nloc] = kind;
        ws->evs_uzi[nloc] = 0;
        nloc++;
    }
    for (int i = 0; i < ws->nuz && nloc < ws->nevs_cap; i++) {
        if (!sgn_differs(dx->uz[i], y->uz[i])) continue;
        ae_pt *e = &ws->evs[nloc];
        rc = ae_locate(w, ws, gx, dx, y, AE_EV_UZ, i, e, &found);
        if (rc != ABK_OK) return rc;
        if (!found) continue;
        ws->evs_kind[nloc] = AE_EV_UZ;
        ws->evs_uzi[nloc] = i;
        nloc++;
    }
    /* emit in arclength order */
    int stable_left = dx->nunst == 0;
    for (int k = 0; k < nloc && !sc->end; k++) {
        int best = -1;
        for (int j = 0; j < nloc; j++)
            if (ws->evs_kind[j] >= 0 && (best < 0 || ws->evs[j].t < ws->evs[best].t)) best = j;
        if (best < 0) break;
        rc = emit_located(w, ws, &ws->evs[best], ws->evs_kind[best], ws->evs_uzi[best], stable_left,
                          y->nunst, sc);
        if (rc != ABK_OK) return rc;
        ws->evs_kind[best] = -1;
    }
    return ABK_OK;
}

/* ---- stepping ------------------------------------------------------------ */

/* Newton step from `from` with predictor from + ds * pdir into `to`:
 * the new point lies at distance |ds| from `from` (AE_SPHERE) or on the
 * hyperplane <x - from, pdir> = ds (AE_PLANE).  Halves ds on failure;
 * *mx = 1 when even DSMIN fails. */
static int take_step(abk_work *w, struct abk_ae_ws *ws, const ae_pt *from, const double *pdir,
                     int mode, ae_pt *to, double *ds, int *mx)
{
    const abk_settings *s = &w->s;
    *mx = 0;
    for (;;) {
        for (int j = 0; j < ws->n1; j++) to->x[j] = from->x[j] + *ds * pdir[j];
        memcpy(to->par, from->par, sizeof(double) * ws->np);
        int nit = 0;
        int rc = ae_newton(w, ws, to->x, from->par, from->x, pdir, *ds, mode, &nit, NULL);
        if (rc < 0) return rc;
        if (rc == ABK_OK) {
            to->niter = nit;
            to->t = 1.0;
            return ae_eval(w, ws, to, from->dir);
        }
        if (fabs(*ds) <= s->dsmin * (1.0 + 1e-12)) {
            abk_msg(w, 1, "No convergence using minimum step size");
            *mx = 1;
            return ABK_OK;
        }
        *ds *= 0.5;
        if (fabs(*ds) < s->dsmin) *ds = *ds < 0 ? -s->dsmin : s->dsmin;
        abk_msg(w, 1, "Retrying step");
    }
}

/* ---- branch start ---------------------------------------------------------- */

/* Orient v so that its largest-magnitude component is positive. */
static void orient_largest(const struct abk_ae_ws *ws, double *v)
{
    int k = 0;
    for (int j = 1; j < ws->n1; j++)
        if (fabs(v[j]) > fabs(v[k]) * (1.0 + 1e-12)) k = j;
    if (v[k] < 0)
        for (int j = 0; j < ws->n1; j++) v[j] = -v[j];
}

static void wnormalize(const struct abk_ae_ws *ws, double *v)
{
    double nz = sqrt(fabs(ae_wdot(ws, v, v)));
    if (nz > 0)
        for (int j = 0; j < ws->n1; j++) v[j] /= nz;
}

/* Bring the start point onto the branch: pseudo-arclength Newton along a
 * known direction first (regular at folds), then Newton with the
 * parameter fixed, then along the null vector. */
static int correct_start(abk_work *w, struct abk_ae_ws *ws, ae_pt *p, const double *dir)
{
    const int n1 = ws->n1;
    double *x0 = ws->mid[0].x;   /* scratch: mid[] is free outside a step */
    double *d = ws->mid[0].dir;
    memcpy(x0, p->x, sizeof(double) * n1);
    int nit = 0, sing = 0, rc;
    if (dir) {
        rc = ae_newton(w, ws, p->x, p->par, x0, dir, 0.0, AE_PLANE, &nit, &sing);
        if (rc <= 0) return rc;
        memcpy(p->x, x0, sizeof(double) * n1);
    }
    rc = ae_newton(w, ws, p->x, p->par, x0, x0, 0.0, AE_FIXP, &nit, &sing);
    if (rc <= 0) return rc;
    int singular = sing;
    memcpy(p->x, x0, sizeof(double) * n1);
    if (!dir) {
        rc = ae_start_nullvector(w, ws, p->x, p->par, d);
        if (rc != ABK_OK) return rc;
        rc = ae_newton(w, ws, p->x, p->par, x0, d, 0.0, AE_PLANE, &nit, &sing);
        if (rc <= 0) return rc;
        memcpy(p->x, x0, sizeof(double) * n1);
    }
    rc = ae_jacobian(w, ws, p->x, p->par, 0);
    if (rc != ABK_OK) return rc;
    double res = 0.0;
    for (int i = 0; i < ws->n; i++) res = fmax(res, fabs(ws->f[i]));
    return abk_fail(w, ABK_ERR_START,
                    "the starting point does not converge: Newton with PAR(%d) = %g fixed %s "
                    "(max|F| = %.3g at the start); check stpnt / the restart record",
                    w->s.icp[0], p->x[ws->n],
                    singular ? "met a singular Jacobian" : "did not converge in ITNW iterations", res);
}

/* The second branch direction at a branch point p, orthogonal (weighted)
 * to the branch tangent t1 inside the 2-D null space of [F_u F_p]. */
static int switch_direction(abk_work *w, struct abk_ae_ws *ws, const ae_pt *p, const double *t1,
                            double *t2)
{
    const int n1 = ws->n1;
    double *v1 = ws->mid[1].x, *v2 = ws->mid[1].dir;
    int rc = ae_nullspace(w, ws, p->x, p->par, v1, v2);
    if (rc != ABK_OK) return rc;
    double c1 = ae_wdot(ws, t1, v1), c2 = ae_wdot(ws, t1, v2);
    for (int j = 0; j < n1; j++) t2[j] = c2 * v1[j] - c1 * v2[j];
    double nz = sqrt(fabs(ae_wdot(ws, t2, t2)));
    if (!(nz > 1e-8)) {
        /* t1 is not in the computed null space: take the null vector least
         * aligned with it */
        memcpy(t2, fabs(c1) < fabs(c2) ? v1 : v2, sizeof(double) * n1);
    }
    wnormalize(ws, t2);
    orient_largest(ws, t2);
    return ABK_OK;
}

typedef struct {
    int is_switch;          /* start along the second direction of a BP */
    const ae_pt *bp;        /* is_switch: the BP (x, par, dir = branch tangent) */
    double ds;              /* signed first step */
    int label_first;        /* EP label on the first point */
    int suppress_type;      /* restart at a special point of this base type (0: none) */
    int nunst_at_start;     /* >= 0: stability to report on the first point */
} branch_init;

/* Copy into eff the data of the step point for the test functions that are
 * unreliable at the start point (it sits on a zero of them): the type of a
 * restart label, everything at a branch point, and UZ functions that
 * vanish there (a restart from a UZ label). */
static void suppress_first(const abk_work *w, struct abk_ae_ws *ws, ae_pt *eff, const ae_pt *b,
                           int is_switch, int type)
{
    for (int i = 0; i < ws->nuz; i++) {
        double v = i < w->s.nuzr ? w->s.uzr[i].value : w->s.uzstop[i - w->s.nuzr].value;
        if (fabs(eff->uz[i]) <= 1e-7 * (1.0 + fabs(v))) eff->uz[i] = b->uz[i];
    }
    if (is_switch || type == ABK_TY_LP) eff->f_lp = b->f_lp;
    if (is_switch || type == ABK_TY_BP) eff->f_bp = b->f_bp;
    if (is_switch || type == ABK_TY_LP || type == ABK_TY_BP || type == ABK_TY_HB) {
        eff->nunst = b->nunst;
        eff->nrob = b->nrob;
        eff->f_hb = b->f_hb;
        eff->has_cpx = b->has_cpx;
        memcpy(eff->ev_re, b->ev_re, sizeof(double) * ws->n);
        memcpy(eff->ev_im, b->ev_im, sizeof(double) * ws->n);
    }
}

static int run_branch(abk_work *w, struct abk_ae_ws *ws, const branch_init *bi)
{
    const abk_settings *s = &w->s;
    const int n = ws->n, n1 = ws->n1;
    ae_pt *cur = &ws->cur, *eff = &ws->eff, *B = &ws->B;
    double ds = abk_clamp_ds(s, bi->ds);
    int prestep = 0, rc;

    w->ntot = 0;
    w->nbranches++;
    w->info.nbranches = w->nbranches;
    /* AUTO counts the special points of STOP / SP (and ends the computation there) per
     * branch: STOP = ['BP2'] ends each branch, and each direction of a switched one, at
     * its own second BP, and the run goes on with the branches queued for switching */
    memset(w->type_count, 0, sizeof w->type_count);
    w->uz_count = 0;
    w->stop_requested = 0;

    if (bi->is_switch) {
        ae_pt_copy(ws, cur, bi->bp);
        double *t2 = ws->vtmp;
        rc = switch_direction(w, ws, bi->bp, bi->bp->dir, t2);
        if (rc != ABK_OK) return rc;
        memcpy(cur->dir, t2, sizeof(double) * n1);
    } else {
        /* cur->x, cur->par hold the start; cur->dir a stored direction or zeros */
        double dn = sqrt(fabs(ae_wdot(ws, cur->dir, cur->dir)));
        int have_dir = dn > 0 && isfinite(dn);
        if (have_dir) wnormalize(ws, cur->dir);
        /* a BP record is left as it is: every bordered system is nearly
         * singular there, and the record is a converged point already */
        rc = bi->suppress_type == ABK_TY_BP ? ABK_OK : correct_start(w, ws, cur, have_dir ? cur->dir : NULL);
        if (rc != ABK_OK) return rc;
        if (!have_dir) {
            rc = ae_start_nullvector(w, ws, cur->x, cur->par, cur->dir);
            if (rc != ABK_OK) return rc;
            wnormalize(ws, cur->dir);
            if (fabs(cur->dir[n]) > 1e-12) {
                if (cur->dir[n] < 0)
                    for (int j = 0; j < n1; j++) cur->dir[j] = -cur->dir[j];
            } else {
                orient_largest(ws, cur->dir);
            }
            prestep = 1;
        }
    }
    /* evaluate the start; at a BP the bordered tangent is ill-conditioned,
     * so the switching direction is kept as computed */
    memcpy(ws->vtmp, cur->dir, sizeof(double) * n1);
    cur->niter = 0;
    rc = ae_eval(w, ws, cur, ws->vtmp);
    if (rc != ABK_OK) return rc;
    if (bi->is_switch) {
        memcpy(cur->dir, ws->vtmp, sizeof(double) * n1);
        cur->f_lp = cur->dir[n];
    }
    /* at a branch point the zero eigenvalue has no sign: report the
     * stability just past it on the branch it was found on (as AUTO's
     * located BP, slightly past the crossing, shows it) */
    int stable0 = bi->nunst_at_start >= 0 ? bi->nunst_at_start == 0 : cur->nunst == 0;
    rc = emit_point(w, ws, cur, bi->label_first ? ABK_TY_EP : 0, stable0, 1, ds);
    if (rc != ABK_OK) return rc;
    if (w->stop_requested) return ABK_OK;
    ae_pt_copy(ws, eff, cur);

    int first = 1, mx = 0;
    long steps = 0;
    ws->have_sec = 0;
    for (;;) {
        if (++steps > AE_SAFETY_STEPS) {
            abk_msg(w, 2, "Branch stopped after %d steps (NMX = 0 means unlimited; safety cap)",
                    AE_SAFETY_STEPS);
            break;
        }
        const ae_pt *from = cur;
        if (prestep) {
            /* AUTO's start: a hidden first step along the null vector, then
             * the second point one step further on along that secant */
            rc = take_step(w, ws, cur, cur->dir, AE_SPHERE, &ws->pre, &ds, &mx);
            if (rc != ABK_OK) return rc;
            if (!mx) {
                for (int j = 0; j < n1; j++) ws->sec[j] = (ws->pre.x[j] - cur->x[j]) / ds;
                from = &ws->pre;
                rc = take_step(w, ws, from, ws->sec, AE_SPHERE, B, &ds, &mx);
            }
            prestep = 0;
            first = 0;   /* the hidden step was the branch's first: this one adapts */
        } else if (bi->is_switch && steps == 1) {
            /* off a branch point: the plane through it normal to the new direction */
            rc = take_step(w, ws, cur, cur->dir, AE_PLANE, B, &ds, &mx);
        } else {
            rc = take_step(w, ws, cur, ws->have_sec ? ws->sec : cur->dir, AE_SPHERE, B, &ds, &mx);
        }
        if (rc != ABK_OK) return rc;
        /* secant of this step, the predictor direction of the next one */
        if (!mx) {
            for (int j = 0; j < n1; j++) ws->sec[j] = (B->x[j] - from->x[j]) / ds;
            ws->have_sec = 1;
        }
        if (mx) {
            w->any_mx = 1;
            return emit_point(w, ws, cur, ABK_TY_MX, eff->nunst == 0, 0, ds);
        }
        if (steps == 1) suppress_first(w, ws, eff, B, bi->is_switch, bi->suppress_type);

        step_ctx sc = {0, END_NONE, ds};
        if (!first && s->iads > 0 && (w->ntot + 1) % s->iads == 0) sc.ds_next = abk_adapt_ds(s, ds, B->niter);
        first = 0;
        /* located points report the step that will really be used next */
        double ds_adapted = sc.ds_next;
        sc.ds_next = ds;

        ws->refine_budget = AE_REFINE_BUDGET;
        rc = analyze(w, ws, cur, eff, B, 0, &sc);
        if (rc != ABK_OK) return rc;
        if (sc.end) return ABK_OK;

        sc.ds_next = ds_adapted;
        if (!window_ok(w, ws, B)) return emit_point(w, ws, B, ABK_TY_EP, B->nunst == 0, 0, sc.ds_next);
        if (sc.nemit > 0) {
            /* AUTO does not adapt the step that ended in a located point */
            ws->have_sec = 0;   /* from a located point: predict along its tangent */
            ae_pt_copy(ws, cur, &ws->last);
            ae_pt_copy(ws, eff, B);
            /* the geometry (and PAR) is the located point's */
            memcpy(eff->x, cur->x, sizeof(double) * n1);
            if (s->nmx > 0 && w->ntot >= s->nmx) return ABK_OK;
            continue;
        }
        ds = sc.ds_next;
        int itp = 0;
        if (s->nmx > 0 && w->ntot + 1 >= s->nmx)
            itp = ABK_TY_EP;
        else if (s->npr > 0 && (w->ntot + 1) % s->npr == 0)
            itp = ABK_TY_RG;
        rc = emit_point(w, ws, B, itp, B->nunst == 0, 0, ds);
        if (rc != ABK_OK) return rc;
        ae_pt_copy(ws, cur, B);
        ae_pt_copy(ws, eff, B);
        if (itp == ABK_TY_EP || w->stop_requested) return ABK_OK;
    }
    return ABK_OK;
}

/* ---- the run ------------------------------------------------------------- */

int abk_ae_solve(abk_work *w)
{
    const abk_settings *s = &w->s;
    struct abk_ae_ws *ws = w->ae;
    if (!ws) return abk_fail(w, ABK_ERR_SETTINGS, "the AE workspace was not set up");
    const int n = ws->n, n1 = ws->n1;
    ae_pt *cur = &ws->cur;
    int rc;

    ws->nbpq = 0;
    memset(cur->x, 0, sizeof(double) * n1);
    memset(cur->dir, 0, sizeof(double) * n1);
    memset(cur->par, 0, sizeof(double) * ws->np);
    if (w->start) {
        const abk_solution *st = w->start;
        memcpy(cur->x, st->u, sizeof(double) * n);   /* AE: the first (only) t point */
        int np = st->npar < ws->np ? st->npar : ws->np;
        memcpy(cur->par, st->par, sizeof(double) * (size_t)np);
        if (st->nfpr > 0 && st->icp[0] == s->icp[0] && st->udot && st->rldot) {
            memcpy(cur->dir, st->udot, sizeof(double) * n);
            cur->dir[n] = st->rldot[0];
        }
    } else {
        rc = abk_call_stpnt(w, 0.0, cur->x, cur->par);
        if (rc != ABK_OK) return rc;
    }
    cur->x[n] = cur->par[ws->ip];

    int start_base = s->start_type % 10;
    branch_init bi = {0, NULL, s->ds, s->start_labelled != 0, 0, -1};
    if (w->start && (start_base == ABK_TY_LP || start_base == ABK_TY_BP || start_base == ABK_TY_HB))
        bi.suppress_type = start_base;

    if (s->isw == -1 && w->start && start_base == ABK_TY_BP) {
        /* branch switching from a BP record: needs the branch tangent there */
        double dn = sqrt(fabs(ae_wdot(ws, cur->dir, cur->dir)));
        if (!(dn > 0))
            return abk_fail(w, ABK_ERR_START,
                            "branch switching (ISW = -1) at label %d needs the branch direction in the "
                            "restart record (write it with IIS >= 1)",
                            w->start->lab);
        wnormalize(ws, cur->dir);
        /* no correction: at a BP every bordered system is nearly singular, and
         * the record is a converged point already */
        /* the stored direction is the first branch's tangent t1 */
        bi.is_switch = 1;
        bi.bp = cur;
        bi.suppress_type = 0;
    }

    rc = run_branch(w, ws, &bi);
    if (rc != ABK_OK) return rc;
    int stopped = w->stop_requested;

    /* automatic branch switching at the queued BPs (a STOP ends a branch, not the run) */
    for (int q = 0; q < ws->nbpq; q++) {
        int ibr = w->next_ibr++;
        for (int side = 0; side < (s->mxbf < 0 ? 1 : 2); side++) {
            w->ibr = ibr;
            branch_init sb = {1, &ws->bpq[q].pt, side == 0 ? s->ds : -s->ds, 0, 0, ws->bpq[q].nunst_after};
            rc = run_branch(w, ws, &sb);
            if (rc != ABK_OK) return rc;
            stopped |= w->stop_requested;
        }
    }
    if (w->info.message[0] == 0)
        snprintf(w->info.message, sizeof w->info.message, "%s", w->any_mx ? "MX: no convergence at DSMIN" :
                 stopped ? "stopped (STOP/UZSTOP/SP)" : "normal end");
    return w->any_mx ? ABK_MX : ABK_OK;
}
