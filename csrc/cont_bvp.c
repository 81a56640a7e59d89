/*
 * cont_bvp.c -- the IPS = 2 driver: continuation of periodic orbits by
 * orthogonal collocation and pseudo-arclength.
 *
 * Unknowns: the collocation polynomials of u on t in [0, 1] (values on the
 * collocation mesh, collocation.h) and the two free parameters
 * PAR(ICP(1)), PAR(ICP(2)) (normally ICP(2) = 11, the period T).
 * Equations:
 *   u' = T f(u, p)                       collocation at Gauss points
 *   u(0) - u(1) = 0                      periodicity
 *   int (u - u_old) . u_old' dt = 0      integral phase condition
 *   int (u - u_old) . udot_old dt (THU) + sum THL (p - p_old) pdot_old = ds
 * Every linear system goes through condense.c (O(NTST)); Floquet
 * multipliers come from the same factorisation (floquet.c); the BP test
 * function is the sign of the scaled (shooting) determinant of that
 * factorisation.  Each accepted point is re-linearised once: the Jacobian
 * at the converged point gives its tangent, its multipliers and its
 * determinant, so every test function is a function of the point alone.
 * The location of special points and branch switching at a BP of cycles
 * are in cycle_bif.c (the shared state in cycle_bif.h).
 */
#include "cycle_bif.h"
#include "mesh.h"

#include <math.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>

/* ---------------------------------------------------------------- memory */

static int pt_alloc(bvp *B, bvp_pt *p)
{
    memset(p, 0, sizeof *p);
    const size_t nu = (size_t)B->ntpl * B->n;
    p->u = calloc(nu, sizeof(double));
    p->par = calloc((size_t)B->npa, sizeof(double));
    p->upold = calloc(nu, sizeof(double));
    p->tau = calloc((size_t)B->nx, sizeof(double));
    p->ev_re = calloc((size_t)B->n, sizeof(double));
    p->ev_im = calloc((size_t)B->n, sizeof(double));
    p->ev_log = calloc((size_t)B->n, sizeof(double));
    return (p->u && p->par && p->upold && p->tau && p->ev_re && p->ev_im && p->ev_log) ? 0 : -1;
}

static void pt_free(bvp_pt *p)
{
    free(p->u); free(p->par); free(p->upold); free(p->tau);
    free(p->ev_re); free(p->ev_im); free(p->ev_log);
}

void bvp_pt_copy(const bvp *B, bvp_pt *d, const bvp_pt *s)
{
    const size_t nu = (size_t)B->ntpl * B->n;
    memcpy(d->u, s->u, nu * sizeof(double));
    memcpy(d->par, s->par, (size_t)B->npa * sizeof(double));
    memcpy(d->upold, s->upold, nu * sizeof(double));
    memcpy(d->tau, s->tau, (size_t)B->nx * sizeof(double));
    memcpy(d->ev_re, s->ev_re, (size_t)B->n * sizeof(double));
    memcpy(d->ev_im, s->ev_im, (size_t)B->n * sizeof(double));
    memcpy(d->ev_log, s->ev_log, (size_t)B->n * sizeof(double));
    d->have_ev = s->have_ev; d->nins = s->nins; d->stable = s->stable; d->ev_bad = s->ev_bad;
    memcpy(d->fn, s->fn, sizeof d->fn);
    d->bp_sign = s->bp_sign; d->bp_log = s->bp_log; d->tr_angle = s->tr_angle;
    d->niter = s->niter;
}

static void bvp_free(bvp *B)
{
    abk_bsys_free(B->S);
    abk_floquet_free(B->fw);
    free(B->tm); free(B->t); free(B->wq); free(B->thu);
    free(B->res); free(B->dx); free(B->cscr); free(B->f); free(B->dfdu); free(B->dfdp);
    free(B->zero_rc);
    free(B->tm2); free(B->mscr); free(B->ubuf); free(B->tbuf);
    free(B->pout); free(B->umax); free(B->umin); free(B->cyw); free(B->cfs);
    abk_floquet_free(B->cfw);
    if (B->rbc != B->rbc_) free(B->rbc);
    pt_free(&B->cur); pt_free(&B->nxt); pt_free(&B->trial); pt_free(&B->keep);
    pt_free(&B->la); pt_free(&B->lb);
}

static int bvp_alloc(bvp *B)
{
    const int n = B->n, N = B->N;
    B->S = abk_bsys_new(n, B->m, N, B->np);
    B->fw = abk_floquet_new(n, N);
    B->tm = calloc((size_t)N + 1, sizeof(double));
    B->t = calloc((size_t)B->ntpl, sizeof(double));
    B->wq = calloc((size_t)B->ntpl, sizeof(double));
    B->thu = calloc((size_t)n, sizeof(double));
    B->res = calloc((size_t)N * B->nr, sizeof(double));
    B->zero_rc = calloc((size_t)N * B->nr, sizeof(double));
    B->dx = calloc((size_t)B->nx, sizeof(double));
    B->cscr = calloc((size_t)n * (3 + n + B->np), sizeof(double));
    B->f = calloc((size_t)n, sizeof(double));
    B->dfdu = calloc((size_t)n * n, sizeof(double));
    B->dfdp = calloc((size_t)n * B->npa, sizeof(double));
    B->tm2 = calloc((size_t)N + 1, sizeof(double));
    B->mscr = calloc((size_t)N * (n + 3) + 2, sizeof(double));
    B->ubuf = calloc((size_t)B->ntpl * n, sizeof(double));
    B->tbuf = calloc((size_t)B->ntpl, sizeof(double));
    B->pout = calloc((size_t)B->npa, sizeof(double));
    B->umax = calloc((size_t)n, sizeof(double));
    B->umin = calloc((size_t)n, sizeof(double));
    B->rbc = n <= 64 ? B->rbc_ : calloc((size_t)n, sizeof(double));
    int bad = !B->S || !B->fw || !B->tm || !B->t || !B->wq || !B->thu || !B->res || !B->zero_rc ||
              !B->dx || !B->cscr || !B->f || !B->dfdu || !B->dfdp || !B->tm2 || !B->mscr ||
              !B->ubuf || !B->tbuf || !B->pout || !B->umax || !B->umin || !B->rbc;
    bad |= pt_alloc(B, &B->cur) | pt_alloc(B, &B->nxt) | pt_alloc(B, &B->trial) |
           pt_alloc(B, &B->keep) | pt_alloc(B, &B->la) | pt_alloc(B, &B->lb);
    return bad ? -1 : 0;
}

/* ---------------------------------------------------------------- helpers */

static void set_mesh(bvp *B)
{
    abk_colloc_tpoints(&B->col, B->N, B->tm, B->t);
    abk_colloc_qweights(&B->col, B->N, B->tm, B->wq);
}

/* weighted inner product of two nx vectors (THU on states, THL on parameters) */
double bvp_wdot(const bvp *B, const double *a, const double *b)
{
    const int n = B->n;
    double s = 0.0;
    for (int q = 0; q < B->ntpl; q++) {
        double sq = 0.0;
        for (int c = 0; c < n; c++) sq += B->thu[c] * a[q * n + c] * b[q * n + c];
        s += B->wq[q] * sq;
    }
    for (int l = 0; l < B->np; l++) s += B->thl[l] * a[B->ntpl * n + l] * b[B->ntpl * n + l];
    return s;
}

int bvp_wnormalize(const bvp *B, double *v)
{
    double nv = bvp_wdot(B, v, v);
    if (!(nv > 0.0) || !isfinite(nv)) return -1;
    nv = 1.0 / sqrt(nv);
    for (int i = 0; i < B->nx; i++) v[i] *= nv;
    return 0;
}

/* A user-routine failure: non-finite values are remembered (a step may be
 * retried with a smaller step), anything else is fatal. */
int bvp_user_error(bvp *B, int rc)
{
    if (rc == ABK_ERR_NONFINITE) {
        B->nonfinite = 1;
        snprintf(B->nf_msg, sizeof B->nf_msg, "%s", B->w->info.message);
        B->w->info.status = 0;
        B->w->info.message[0] = 0;
        return 1;
    }
    return rc;
}

/* g = T f(u, p) and its derivatives with respect to u and the free parameters */
static int rhs_fn(void *ctx, const double *u, double *g, double *dgdu, double *dgdp)
{
    bvp *B = ctx;
    if (B->lk) return bvp_cyl_rhs(B, u, g, dgdu, dgdp);
    const int n = B->n;
    const double *par = B->cur_par;
    const double T = par[10];
    int rc;
    if (!dgdu) {
        rc = abk_call_func(B->w, u, par, 0, B->f, NULL, NULL);
        if (rc != ABK_OK) return rc;
        for (int r = 0; r < n; r++) g[r] = T * B->f[r];
        return 0;
    }
    const int nfd = B->rhs_np > 0 ? B->nfdc : 0;
    rc = abk_call_func_cols(B->w, u, par, nfd > 0 ? 2 : 1, B->f, B->dfdu, nfd > 0 ? B->dfdp : NULL,
                            nfd, B->fdcols);
    if (rc != ABK_OK) return rc;
    for (int r = 0; r < n; r++) g[r] = T * B->f[r];
    for (int k = 0; k < n * n; k++) dgdu[k] = T * B->dfdu[k];
    for (int l = 0; l < B->rhs_np; l++) {
        double *col = dgdp + (size_t)l * n;
        if (B->ifree[l] == 10)
            for (int r = 0; r < n; r++) col[r] = B->f[r];
        else
            for (int r = 0; r < n; r++) col[r] = T * B->dfdp[r + (size_t)B->ifree[l] * n];
    }
    return 0;
}

/* upold = T f(u) at the mesh points */
int bvp_eval_upold(bvp *B, bvp_pt *X)
{
    B->cur_par = X->par;
    for (int q = 0; q < B->ntpl; q++) {
        int rc = rhs_fn(B, X->u + (size_t)q * B->n, X->upold + (size_t)q * B->n, NULL, NULL);
        if (rc != 0) return rc;
    }
    return 0;
}


/* The pseudo-arclength condition of arc at (u, par): its residual, and its row (the
 * derivative, into row[0 .. nx)): the weighted tangent, or PAR(ICP(1)) fixed with
 * ARC_FIXP.  Shared by the orbit and every extended system of cont_cycloci.c and
 * cont_cycbp.c, whose last border row it is. */
double bvp_arclength(const bvp *B, const double *u, const double *par, const arc_t *arc)
{
    const int n = B->n, np = B->np, ntpl = B->ntpl;
    double al = 0.0;
    if (arc->mode == ARC_FIXP) {
        al = par[B->ifree[arc->fixl]] - arc->par[B->ifree[arc->fixl]] - arc->ds;
    } else {
        for (int q = 0; q < ntpl; q++)
            for (int c = 0; c < n; c++)
                al += B->wq[q] * B->thu[c] * (u[q * n + c] - arc->u[q * n + c]) * arc->tau[q * n + c];
        for (int l = 0; l < np; l++)
            al += B->thl[l] * (par[B->ifree[l]] - arc->par[B->ifree[l]]) * arc->tau[ntpl * n + l];
        al -= arc->ds;
    }
    return al;
}

/* u(0) - u(1) = 0: the boundary rows of a periodic orbit (and of the blocks of an
 * extended system that are periodic too) */
void bvp_periodic_bc(bvp *B)
{
    const int n = B->n, np = B->np;
    abk_bsys *S = B->S;
    memset(S->bca, 0, sizeof(double) * n * n);
    memset(S->bcb, 0, sizeof(double) * n * n);
    memset(S->bcp, 0, sizeof(double) * n * np);
    for (int c = 0; c < n; c++) {
        S->bca[c + c * n] = 1.0;
        S->bcb[c + c * n] = -1.0;
    }
}

/* the border slot (0 .. np-1) of free parameter idx (0-based), -1 when it is not free */
int bvp_slot(const bvp *B, int idx)
{
    for (int l = 0; l < B->np; l++)
        if (B->ifree[l] == idx) return l;
    return -1;
}

void bvp_arclength_row(const bvp *B, const arc_t *arc, double *ra)
{
    const int n = B->n, np = B->np, ntpl = B->ntpl;
    for (int q = 0; q < ntpl; q++)
        for (int c = 0; c < n; c++)
            ra[q * n + c] = arc->mode == ARC_FIXP ? 0.0 : B->wq[q] * B->thu[c] * arc->tau[q * n + c];
    for (int l = 0; l < np; l++)
        ra[ntpl * n + l] = arc->mode == ARC_FIXP ? (l == arc->fixl ? 1.0 : 0.0) : B->thl[l] * arc->tau[ntpl * n + l];
}


/* Residual (B->res, B->rbc, B->rb) and, if jac, the Jacobian (into S) of
 * the periodic BVP at (u, par); phase condition relative to (ph_u, ph_up). */
int bvp_build(bvp *B, const double *u, const double *par, const double *ph_u,
              const double *ph_up, const arc_t *arc, int jac)
{
    const int n = B->n, m = B->m, N = B->N, np = B->np, ntpl = B->ntpl, nx = B->nx;
    abk_bsys *S = B->S;
    double trace = 0.0;
    B->cur_par = par;
    for (int j = 0; j < N; j++) {
        const double h = B->tm[j + 1] - B->tm[j];
        double tr = 0.0;
        int rc = abk_colloc_interval(&B->col, n, np, h, u + (size_t)j * m * n, rhs_fn, B,
                                     B->res + (size_t)j * B->nr,
                                     jac ? S->blk + (size_t)j * B->nr * S->nc : NULL,
                                     jac ? &tr : NULL, B->cscr);
        if (rc != 0) return rc;
        trace += h * tr;
    }
    B->trace_int = trace;
    if (B->lk) return bvp_cyl_rows(B, u, par, ph_u, ph_up, arc, jac);
    for (int c = 0; c < n; c++) B->rbc[c] = u[c] - u[(size_t)N * m * n + c];
    /* phase */
    double ph = 0.0;
    for (int q = 0; q < ntpl; q++)
        for (int c = 0; c < n; c++)
            ph += B->wq[q] * (u[q * n + c] - ph_u[q * n + c]) * ph_up[q * n + c];
    B->rb[0] = ph;
    B->rb[1] = bvp_arclength(B, u, par, arc);
    if (!jac) return 0;
    bvp_periodic_bc(B);
    double *r0 = S->brd;
    for (int q = 0; q < ntpl; q++)
        for (int c = 0; c < n; c++) r0[q * n + c] = B->wq[q] * ph_up[q * n + c];
    for (int l = 0; l < np; l++) r0[ntpl * n + l] = 0.0;
    bvp_arclength_row(B, arc, S->brd + nx);
    return 0;
}

/* Newton / chord iterations on X (predictor in, solution out), the phase
 * condition relative to base.  Returns 0 converged, 1 not converged (or a
 * singular / non-finite step), < 0 fatal. */
int bvp_newton(bvp *B, bvp_pt *X, const bvp_pt *base, const arc_t *arc, int *niter)
{
    const abk_settings *s = B->s;
    const int n = B->n, ntpl = B->ntpl, np = B->np;
    const size_t nu = (size_t)ntpl * n;
    int have_fact = 0;
    *niter = 0;
    B->newton_fresh = 0;
    for (int it = 1; it <= s->itnw; it++) {
        const int full = !have_fact || it <= s->nwtn;
        B->newton_fresh = 0;
        int rc = bvp_build(B, X->u, X->par, base->u, base->upold, arc, full);
        if (rc != 0) return bvp_user_error(B, rc);
        if (full) {
            rc = abk_bsys_factor(B->S, 0);
            if (rc < 0) return abk_fail(B->w, ABK_ERR_LAPACK, "LAPACK argument error in the BVP solver");
            if (rc > 0) return 1;
            have_fact = 1;
            B->newton_fresh = 1;
        }
        for (size_t k = 0; k < (size_t)B->N * B->nr; k++) B->res[k] = -B->res[k];
        for (int c = 0; c < n; c++) B->rbc[c] = -B->rbc[c];
        double rbn[BVP_NP];
        for (int l = 0; l < np; l++) rbn[l] = -B->rb[l];
        if (abk_bsys_solve(B->S, B->res, B->rbc, rbn, B->dx) != 0)
            return abk_fail(B->w, ABK_ERR_LAPACK, "LAPACK failure in the BVP solver");
        double dumx = 0.0, umx = 0.0;
        for (size_t k = 0; k < nu; k++) {
            if (!isfinite(B->dx[k])) return 1;
            X->u[k] += B->dx[k];
            if (fabs(B->dx[k]) > dumx) dumx = fabs(B->dx[k]);
            if (fabs(X->u[k]) > umx) umx = fabs(X->u[k]);
        }
        int conv = dumx <= s->epsu * (1.0 + umx);
        for (int l = 0; l < np; l++) {
            const double d = B->dx[nu + l];
            if (!isfinite(d)) return 1;
            double *p = &X->par[B->ifree[l]];
            *p += d;
            if (!(fabs(d) <= s->epsl * (1.0 + fabs(*p)))) conv = 0;
        }
        *niter = it;
        if (conv) return 0;
    }
    return 1;
}

/* BP test value relative to a reference log scale (for the bracketing) */
double bvp_bp_value(const bvp_pt *X, double ref)
{
    if (X->bp_sign == 0 || !isfinite(X->bp_log)) return NAN;
    double e = X->bp_log - ref;
    if (e > 700.0) e = 700.0;
    return X->bp_sign * exp(e);
}

/* Liouville: the multipliers' product is det M = exp(int_0^1 T trace f_u dt)
 * > 0.  A discrete monodromy that violates it by more than 10 % of its
 * largest exponent (stiff modes the mesh does not resolve: their
 * multipliers come out far too small and may have the wrong sign, which can
 * drag a slow multiplier through -1) is inaccurate, and PD / TR are not
 * detected on it. */
static int liouville_ok(const bvp *B, const bvp_pt *X)
{
    double sum = 0.0, mx = 0.0;
    int neg = 0;
    for (int k = 0; k < B->n; k++) {
        sum += X->ev_log[k];
        mx = fmax(mx, fabs(X->ev_log[k]));
        if (X->ev_im[k] == 0.0 && X->ev_re[k] < 0.0) neg++;
    }
    return (neg % 2) == 0 && fabs(sum - B->trace_int) <= 0.1 * (1.0 + mx);
}

/* The Floquet multipliers of X from the factorisation of X's own Jacobian,
 * which must be the last one in B->S (analyse), with the stability and the
 * PD / TR test functions that depend on them. */
void bvp_multipliers(bvp *B, bvp_pt *X)
{
    const int n = B->n;
    if (B->lk) {
        bvp_cyl_multipliers(B, X);   /* those of u alone */
        return;
    }
    if (abk_floquet_bsys(B->fw, B->S, X->ev_re, X->ev_im, X->ev_log) != 0) return;
    abk_floquet_sort(n, X->ev_re, X->ev_im, X->ev_log);
    X->have_ev = 1;
    X->nins = abk_floquet_nins(n, X->ev_log);
    X->stable = X->nins == n;
    const double d1 = (X->ev_log[0] > 700.0) ? INFINITY : hypot(X->ev_re[0] - 1.0, X->ev_im[0]);
    X->ev_bad = !(d1 <= BVP_EV_TOL) || !liouville_ok(B, X);
    abk_floquet_tests(n, X->ev_re, X->ev_im, X->ev_log, &X->fn[EV_PD], &X->fn[EV_TR], &X->tr_angle);
}

/* Everything at a converged point X: upold, the Jacobian with X's own
 * phase row and the arclength row of arc, its factorisation, the tangent,
 * the scaled determinant, the multipliers and the test functions.
 * Returns 0, 1 if the Jacobian is singular, < 0 fatal. */
/* The analysis from the factorisation in B->S (the Jacobian at X or, from
 * Newton, at the iterate before its last correction). */
static int analyse_factored(bvp *B, bvp_pt *X, int want_ev)
{
    const int n = B->n, ntpl = B->ntpl;
    double rb[BVP_NP] = {0.0};
    rb[B->np - 1] = 1.0;   /* the arclength row is the last border row */
    memset(B->rbc, 0, sizeof(double) * n);
    if (abk_bsys_solve(B->S, B->zero_rc, B->rbc, rb, X->tau) != 0)
        return abk_fail(B->w, ABK_ERR_LAPACK, "LAPACK failure in the BVP solver");
    for (int i = 0; i < B->nx; i++)
        if (!isfinite(X->tau[i])) return 1;
    if (bvp_wnormalize(B, X->tau) != 0) return 1;
    X->bp_sign = B->S->sdet_sign;
    X->bp_log = B->S->sdet_log;
    X->fn[EV_LP] = X->tau[(size_t)ntpl * n];
    X->fn[EV_BP] = bvp_bp_value(X, 0.0);
    X->fn[EV_PD] = X->fn[EV_TR] = NAN;
    X->tr_angle = NAN;
    X->have_ev = 0;
    X->stable = -1;
    X->nins = 0;
    X->ev_bad = 0;
    if (want_ev) bvp_multipliers(B, X);
    double uz[2 * ABK_MAXLIST];
    int nuz = 0;
    abk_uz_eval(B->w, X->par, uz, &nuz);
    for (int i = 0; i < nuz && i < 2 * ABK_MAXLIST; i++) X->fn[EV_UZ0 + i] = uz[i];
    return 0;
}

/* Everything at a converged point X: upold, the Jacobian with X's own
 * phase row and the arclength row of arc, its factorisation, the tangent,
 * the scaled determinant, the multipliers and the test functions.
 * Returns 0, 1 if the Jacobian is singular, < 0 fatal. */
int bvp_analyse(bvp *B, bvp_pt *X, const arc_t *arc, int want_ev)
{
    int rc = bvp_eval_upold(B, X);
    if (rc != 0) return bvp_user_error(B, rc);
    rc = bvp_build(B, X->u, X->par, X->u, X->upold, arc, 1);
    if (rc != 0) return bvp_user_error(B, rc);
    rc = abk_bsys_factor(B->S, 1);
    if (rc < 0) return abk_fail(B->w, ABK_ERR_LAPACK, "LAPACK argument error in the BVP solver");
    if (rc > 0) return 1;
    return analyse_factored(B, X, want_ev);
}

/* Newton's phase row is the step base's, T f(u) there.  The determinant is
 * linear in that row, through the orbit's time-shift direction (the null
 * vector of the other rows, about T f(u) at X): its sign is X's own only
 * while the two phase directions point the same way.  They do not when two
 * consecutive orbits' fast pulses hardly overlap (long periods near a
 * homoclinic orbit on a coarse mesh): there the sign flips for nothing, a
 * spurious BP.  cos > 0.9 in the phase condition's inner product. */
static int phase_rows_agree(const bvp *B, const double *a, const double *b)
{
    const int nc = B->lk ? B->nu : B->n, ld = B->n;
    double ab = 0.0, aa = 0.0, bb = 0.0;
    for (int q = 0; q < B->ntpl; q++)
        for (int c = 0; c < nc; c++) {
            const double x = a[(size_t)q * ld + c], y = b[(size_t)q * ld + c], w = B->wq[q];
            ab += w * x * y;
            aa += w * x * x;
            bb += w * y * y;
        }
    return ab > 0.9 * sqrt(aa * bb);
}

/* The same after bvp_newton, from the factorisation of its last iteration
 * when that one refactored (as AUTO does: its tangent,
 * fold test and multipliers come from the last Newton system).  That
 * Jacobian is within EPSU of X's, its phase row is the step base's, which
 * changes the tangent only along the orbit's time shift (no parameter
 * component: the fold test is the same), and the ODE blocks the multipliers
 * are made of do not see the phase row.  Falls back to bvp_analyse after a
 * chord iteration. */
int bvp_analyse_newton(bvp *B, bvp_pt *X, const bvp_pt *base, const arc_t *arc, int want_ev)
{
    if (!B->newton_fresh) return bvp_analyse(B, X, arc, want_ev);
    int rc = bvp_eval_upold(B, X);
    if (rc != 0) return bvp_user_error(B, rc);
    if (!phase_rows_agree(B, X->upold, base->upold)) {
        B->newton_fresh = 0;
        return bvp_analyse(B, X, arc, want_ev);
    }
    if (abk_bsys_dets(B->S) != 0) return 1;   /* the determinants, once, here */
    return analyse_factored(B, X, want_ev);
}

/* ---------------------------------------------------------------- output */

static double measure_of(const bvp *B, const double *u)
{
    const int n = B->lk ? B->nu : B->n, ld = B->n, iplt = B->s->iplt;
    int mode = 0, i = 0;
    if (iplt >= 1 && iplt <= n) { mode = 1; i = iplt - 1; }
    else if (iplt <= -1 && iplt >= -n) { mode = 2; i = -iplt - 1; }
    else if (iplt > n && iplt <= 2 * n) { mode = 3; i = iplt - n - 1; }
    else if (iplt > 2 * n && iplt <= 3 * n) { mode = 4; i = iplt - 2 * n - 1; }
    double v = (mode == 1) ? -INFINITY : (mode == 2) ? INFINITY : 0.0;
    for (int q = 0; q < B->ntpl; q++) {
        const double *uq = u + (size_t)q * ld;
        switch (mode) {
        case 0: {
            double s = 0.0;
            for (int c = 0; c < n; c++) s += B->thu[c] * uq[c] * uq[c];
            v += B->wq[q] * s;
            break;
        }
        case 1: if (uq[i] > v) v = uq[i]; break;
        case 2: if (uq[i] < v) v = uq[i]; break;
        case 3: v += B->wq[q] * uq[i]; break;
        default: v += B->wq[q] * uq[i] * uq[i]; break;
        }
    }
    if (mode == 0 || mode == 4) v = sqrt(fabs(v));
    return v;
}

static int emit(bvp *B, const bvp_pt *X, int itp, int lab, int new_branch, double ds_next,
                int stability_known)
{
    abk_work *w = B->w;
    const int n = B->n;
    abk_point p;
    memset(&p, 0, sizeof p);
    for (int c = 0; c < n; c++) {
        B->umax[c] = -INFINITY;
        B->umin[c] = INFINITY;
    }
    for (int q = 0; q < B->ntpl; q++)
        for (int c = 0; c < n; c++) {
            const double v = X->u[(size_t)q * n + c];
            if (v > B->umax[c]) B->umax[c] = v;
            if (v < B->umin[c]) B->umin[c] = v;
        }
    const double meas = measure_of(B, X->u);
    memcpy(B->pout, X->par, sizeof(double) * B->npa);
    if (itp % 10 == ABK_TY_TR && isfinite(X->tr_angle)) B->pout[11] = X->tr_angle;
    abk_getp_ctx gc = {n, B->N, B->m, B->ntpl, B->t, X->u, X->tau, meas};
    abk_set_getp_ctx(&gc);
    int rc = abk_call_pvls(w, X->u, B->pout);
    abk_set_getp_ctx(NULL);
    if (rc != ABK_OK) return rc;
    p.stable = stability_known && X->have_ev ? X->stable : -1;
    p.itp = itp;
    p.lab = lab;
    p.new_branch = new_branch;
    p.ips = 2;
    p.ndim = n;
    p.ntst = B->N;
    p.ncol = B->m;
    p.ntpl = B->ntpl;
    p.t = B->t;
    p.u = X->u;
    p.npar = B->s->npar > 11 ? B->s->npar : 11;
    if (p.npar > B->npa) p.npar = B->npa;
    p.par = B->pout;
    p.nfpr = B->np;
    p.icp = B->icp_out;
    p.rldot = X->tau + (size_t)B->ntpl * n;
    p.udot = X->tau;
    p.measure = meas;
    p.umax = B->umax;
    p.umin = B->umin;
    if (stability_known && X->have_ev) {
        p.nev = B->lk ? B->nu : n;
        p.ev_re = X->ev_re;
        p.ev_im = X->ev_im;
        p.ev_logabs = X->ev_log;
        p.nins = X->nins;
    }
    p.niter = X->niter;
    p.ds_next = ds_next;
    p.fn_lp = stability_known && !B->lk ? X->fn[EV_LP] : NAN;   /* no fold test on a locus */
    p.fn_bp = stability_known ? X->fn[EV_BP] : NAN;
    p.fn_hb = NAN;
    p.fn_pd = stability_known ? X->fn[EV_PD] : NAN;
    p.fn_tr = stability_known ? X->fn[EV_TR] : NAN;
    p.fn_bt = p.fn_cp = p.fn_zh = p.fn_hh = p.l1 = NAN;
    return abk_emit(w, &p);
}

int bvp_emit_point(bvp *B, const bvp_pt *X, int itp, int lab, int new_branch, double ds_next)
{
    return emit(B, X, itp, lab, new_branch, ds_next, 0);
}

/* ---------------------------------------------------------------- events */

static int sp_mentions(const abk_settings *s, int type)
{
    for (int i = 0; i < s->nsp && i < ABK_MAXLIST; i++)
        if (s->sp[i].type == type) return 1;
    return 0;
}

/* ISP for periodic orbits: 0 none, 1 multipliers only, 2 BP + PD + TR,
 * 3 BP only, 4 PD + TR; SP entries of the type override (abk_detect_enabled). */
static int event_enabled(const bvp *B, int ev)
{
    const int isp = B->isp;
    if (B->lk && ev < EV_UZ0) return 0;   /* on a locus: UZ only (no codimension-2 tests yet) */
    switch (ev) {
    case EV_LP: return abk_detect_enabled(B->w, ABK_TY_LPC);
    case EV_BP:
        return sp_mentions(B->s, ABK_TY_BPC) ? abk_detect_enabled(B->w, ABK_TY_BPC)
                                            : (isp == 2 || isp == 3);
    case EV_PD:
    case EV_TR: {
        const int ty = ev == EV_PD ? ABK_TY_PD : ABK_TY_TR;
        return isp != 0 && (sp_mentions(B->s, ty) ? abk_detect_enabled(B->w, ty)
                                                  : (isp == 2 || isp == 4));
    }
    default: return 1;
    }
}

static int event_type(int ev)
{
    switch (ev) {
    case EV_LP: return ABK_TY_LPC;
    case EV_BP: return ABK_TY_BPC;
    case EV_PD: return ABK_TY_PD;
    case EV_TR: return ABK_TY_TR;
    default: return ABK_TY_UZ;
    }
}

/* Does event ev change sign between a and b? */
static int crosses(const bvp *B, int ev, const bvp_pt *a, const bvp_pt *b)
{
    if (ev == EV_BP) return a->bp_sign != 0 && b->bp_sign != 0 && a->bp_sign != b->bp_sign;
    if ((ev == EV_PD || ev == EV_TR) && (!a->have_ev || !b->have_ev || a->ev_bad || b->ev_bad))
        return 0;
    const double fa = a->fn[ev], fb = b->fn[ev];
    /* a branch vertical to working precision: the sign of the parameter
     * component of the tangent is noise (long-period orbits near a
     * homoclinic orbit), not a fold */
    if (ev == EV_LP && fmax(fabs(fa), fabs(fb)) <= 1e-2 * B->s->epsl) return 0;
    return (fa < 0 && fb > 0) || (fa > 0 && fb < 0);
}

/* Near a homoclinic orbit the period of the cycles grows without bound while
 * the principal parameter converges to its homoclinic value exponentially in
 * the period: the branch is vertical.  On orbits the mesh does not resolve
 * (the multipliers miss the trivial +1), the discretisation error of that
 * parameter then exceeds what is left of its variation, and the fold test
 * changes sign for the mesh, not for the orbit: ab's periodic orbits at
 * NTST 20 beyond their first fold (period 26) keep p1 within 1e-5 of it while
 * the period grows fivefold, with a new sign change every few steps as the
 * mesh adapts (their multipliers: 1e5 and 1e-11).  A fold of cycles on such
 * orbits is taken as one only if the branch has moved the parameter
 * (relatively, or absolutely below 1e-2) from the last fold, or from the
 * branch start, by more than 1e-3 of the change of ln T: ab's spurious ones
 * by at most 1.1e-5 of it, its first fold (reached from the Hopf point) by
 * 0.068; a fold pair of cycles moves the parameter about as much as the
 * period. */
#define BVP_VERTICAL 1e-3

static int on_vertical_stretch(const bvp *B, const bvp_pt *a, const bvp_pt *b, double *rel,
                               double *lt)
{
    if (!a->have_ev || !a->ev_bad || !b->have_ev || !b->ev_bad) return 0;
    const int ip = B->ifree[0];
    const double dp = fmax(B->fold_dp,
                           fmax(fabs(a->par[ip] - B->fold_p), fabs(b->par[ip] - B->fold_p)));
    *rel = dp / fmax(fabs(B->fold_p), 1e-2);
    *lt = fabs(log(b->par[10] / B->fold_T));
    return isfinite(*lt) && *rel < BVP_VERTICAL * *lt;
}

/* after an emitted point: a fold (or the branch start) becomes the reference */
static void fold_reference(bvp *B, const bvp_pt *X, int fold)
{
    const double p = X->par[B->ifree[0]];
    if (fold) {
        B->fold_p = p;
        B->fold_T = X->par[10];
        B->fold_dp = 0.0;
    } else {
        B->fold_dp = fmax(B->fold_dp, fabs(p - B->fold_p));
    }
}

double bvp_event_value(const bvp_pt *X, int ev, double bpref)
{
    return ev == EV_BP ? bvp_bp_value(X, bpref) : X->fn[ev];
}

/* A step from base along base->tau by ds into X (predictor + Newton +
 * analysis, with the multipliers if want_ev).  Returns 0 ok, 1 failed,
 * < 0 fatal. */
static int step_to(bvp *B, const bvp_pt *base, double ds, bvp_pt *X, int want_ev)
{
    const int n = B->n, ntpl = B->ntpl;
    const size_t nu = (size_t)ntpl * n;
    memcpy(X->par, base->par, sizeof(double) * B->npa);
    for (size_t k = 0; k < nu; k++) X->u[k] = base->u[k] + ds * base->tau[k];
    for (int l = 0; l < B->np; l++) X->par[B->ifree[l]] += ds * base->tau[nu + l];
    arc_t arc = {base->u, base->par, base->tau, ds, ARC_STEP, 0};
    int nit = 0;
    int rc = bvp_newton(B, X, base, &arc, &nit);
    if (rc != 0) return rc;
    X->niter = nit;
    arc_t arc0 = {base->u, base->par, base->tau, 0.0, ARC_STEP, 0};
    rc = bvp_analyse_newton(B, X, base, &arc0, want_ev);
    return rc;
}

/* ---------------------------------------------------------------- starts */

/* From a Hopf point: u = u_hb + eps Re(e^{2 pi i t} v), T = 2 pi / omega. */
/* A start orbit built by hand (from a HB or a PD) has no stability yet: it is
 * emitted with stable = -1, and only its UZ test functions are known. */
static void mark_unanalysed(abk_work *w, bvp_pt *X)
{
    X->have_ev = 0;
    X->stable = -1;
    X->niter = 0;
    for (int e = 0; e < BVP_MAXEV; e++) X->fn[e] = NAN;
    X->bp_sign = 0;
    X->bp_log = NAN;
    double uz[2 * ABK_MAXLIST];
    int nuz = 0;
    abk_uz_eval(w, X->par, uz, &nuz);
    for (int i = 0; i < nuz; i++) X->fn[EV_UZ0 + i] = uz[i];
}

static int start_from_hb(bvp *B, const abk_solution *st)
{
    abk_work *w = B->w;
    const int n = B->n;
    bvp_pt *X = &B->cur;
    const int nold = st->npar < B->npa ? st->npar : B->npa;
    memcpy(X->par, st->par, sizeof(double) * nold);
    double *J = calloc((size_t)n * n, sizeof(double));
    double *vr = calloc((size_t)n * n, sizeof(double));
    double *wr = calloc((size_t)n, sizeof(double)), *wi = calloc((size_t)n, sizeof(double));
    int lwork = 8 * n + 64, info = 0, one = 1;
    double *work = calloc((size_t)lwork, sizeof(double)), dummy = 0.0;
    int rc = ABK_OK;
    if (!J || !vr || !wr || !wi || !work) { rc = abk_fail(w, ABK_ERR_NOMEM, "out of memory"); goto done; }
    rc = abk_call_func(w, st->u, X->par, 1, B->f, B->dfdu, NULL);
    if (rc != ABK_OK) goto done;
    memcpy(J, B->dfdu, sizeof(double) * n * n);
    dgeev_("N", "V", &n, J, &n, wr, wi, &dummy, &one, vr, &n, work, &lwork, &info, 1, 1);
    if (info != 0) { rc = abk_fail(w, ABK_ERR_LAPACK, "dgeev failed (info %d) at the Hopf point", info); goto done; }
    int k = -1;
    for (int i = 0; i < n; i++)
        if (wi[i] > 0.0 && (k < 0 || fabs(wr[i]) < fabs(wr[k]))) k = i;
    if (k < 0) {
        rc = abk_fail(w, ABK_ERR_START, "the Hopf start (label %d) has no complex eigenvalue pair",
                      st->lab);
        goto done;
    }
    const double omega = wi[k];
    X->par[10] = 2.0 * M_PI / omega;
    const double *vre = vr + (size_t)k * n, *vim = vr + (size_t)(k + 1) * n;
    for (int q = 0; q < B->ntpl; q++) {
        const double c = cos(2.0 * M_PI * B->t[q]), s = sin(2.0 * M_PI * B->t[q]);
        for (int i = 0; i < n; i++) {
            X->u[q * n + i] = st->u[i];
            X->tau[q * n + i] = vre[i] * c - vim[i] * s;
            /* the orbit's time derivative fixes the phase of the first step */
            X->upold[q * n + i] = -2.0 * M_PI * (vre[i] * s + vim[i] * c);
        }
    }
    for (int l = 0; l < B->np; l++) X->tau[(size_t)B->ntpl * n + l] = 0.0;
    if (bvp_wnormalize(B, X->tau) != 0) {
        rc = abk_fail(w, ABK_ERR_START, "degenerate Hopf eigenvector at label %d", st->lab);
        goto done;
    }
    mark_unanalysed(w, X);
    X->fn[EV_LP] = 0.0;
done:
    free(J); free(vr); free(wr); free(wi); free(work);
    return rc;
}

/* Map the record's free-parameter direction onto ours; 1 if it fits. */
int bvp_record_direction(bvp *B, const abk_solution *st, int rn, int rm, const double *rtm,
                         double *tau)
{
    if (st->nfpr < B->np || !st->udot || !st->rldot || !st->icp) return 0;
    double rl[BVP_NP];
    for (int l = 0; l < B->np; l++) {
        int found = -1;
        for (int k = 0; k < st->nfpr; k++)
            if (st->icp[k] == B->ifree[l] + 1) found = k;
        if (found < 0) return 0;
        rl[l] = st->rldot[found];
    }
    abk_mesh_interp(B->n, rn, rm, rtm, st->udot, B->N, B->m, B->tm, tau, B->tbuf);
    for (int l = 0; l < B->np; l++) tau[(size_t)B->ntpl * B->n + l] = rl[l];
    return bvp_wnormalize(B, tau) == 0;
}

/* Record mesh of a periodic record: rtm[0..rn] (allocated). */
int bvp_record_mesh(bvp *B, const abk_solution *st, int *rn, int *rm, double **rtm)
{
    int ntst = st->ntst, ncol = st->ncol;
    if (ncol < ABK_NCOL_MIN || ncol > ABK_NCOL_MAX || ntst < 1 || st->ntpl != ntst * ncol + 1) {
        /* no usable mesh information: treat the points as one collocation mesh
         * of the current NCOL if the count fits */
        if ((st->ntpl - 1) % B->m == 0 && st->ntpl > 1) {
            ncol = B->m;
            ntst = (st->ntpl - 1) / ncol;
        } else {
            return abk_fail(B->w, ABK_ERR_START,
                            "the restart record (label %d) has %d points, which is not NTST*NCOL+1 "
                            "(NTST %d, NCOL %d)", st->lab, st->ntpl, st->ntst, st->ncol);
        }
    }
    double *tm = calloc((size_t)ntst + 1, sizeof(double));
    if (!tm) return abk_fail(B->w, ABK_ERR_NOMEM, "out of memory");
    const double t0 = st->t[0], t1 = st->t[st->ntpl - 1];
    const double span = (t1 > t0) ? t1 - t0 : 1.0;
    for (int j = 0; j <= ntst; j++) tm[j] = (st->t[j * ncol] - t0) / span;
    for (int j = 1; j <= ntst; j++)
        if (!(tm[j] > tm[j - 1])) {
            free(tm);
            return abk_fail(B->w, ABK_ERR_START, "the restart record (label %d) has a non-increasing mesh",
                            st->lab);
        }
    *rn = ntst;
    *rm = ncol;
    *rtm = tm;
    return ABK_OK;
}

/* Put a record's solution (rn, rm, rtm, ru) onto our mesh (adapted to it). */
void bvp_take_solution(bvp *B, int rn, int rm, const double *rtm, const double *ru, double *u)
{
    if (rn == B->N) {
        memcpy(B->tm, rtm, sizeof(double) * (rn + 1));
    } else {
        double *scr = malloc(sizeof(double) * ((size_t)rn * (B->n + 3) + 2));
        if (!scr || abk_mesh_adapt(B->n, rn, rm, rtm, ru, 1, B->N, B->tm, scr) < 0)
            abk_mesh_uniform(B->N, B->tm);
        free(scr);
    }
    set_mesh(B);
    abk_mesh_interp(B->n, rn, rm, rtm, ru, B->N, B->m, B->tm, u, B->tbuf);
}

/* Correct X onto the discrete solution set (ds = 0) and analyse it.
 * have_dir: X->tau is a direction (arclength row), else PAR(ICP(1)) is fixed. */
static int correct_start(bvp *B, bvp_pt *X, int have_dir)
{
    abk_work *w = B->w;
    int rc = bvp_eval_upold(B, X);
    if (rc != 0) {
        if (bvp_user_error(B, rc) == 1) return abk_fail(w, ABK_ERR_NONFINITE, "%s", B->nf_msg);
        return rc;
    }
    bvp_pt_copy(B, &B->keep, X);
    arc_t arc = {B->keep.u, B->keep.par, B->keep.tau, 0.0, have_dir ? ARC_STEP : ARC_FIXP, 0};
    int nit = 0;
    rc = bvp_newton(B, X, &B->keep, &arc, &nit);
    if (rc < 0) return rc;
    if (rc > 0) {
        if (B->nonfinite) return abk_fail(w, ABK_ERR_NONFINITE, "%s", B->nf_msg);
        return abk_fail(w, ABK_ERR_START, "the starting orbit does not converge (no convergence of "
                        "the collocation system at the start)");
    }
    X->niter = nit;
    rc = bvp_analyse(B, X, &arc, B->isp != 0);
    if (rc < 0) return rc;
    if (rc > 0)
        return abk_fail(w, ABK_ERR_START, "the collocation system is singular at the starting orbit");
    if (!have_dir) {
        /* the tangent with PAR(ICP(1)) increasing */
        if (X->tau[(size_t)B->ntpl * B->n] < 0)
            for (int i = 0; i < B->nx; i++) X->tau[i] = -X->tau[i];
        X->fn[EV_LP] = X->tau[(size_t)B->ntpl * B->n];
    }
    return ABK_OK;
}

/* The PD eigenfunction: a null vector of the variational collocation system
 * with u(0) + u(1) = 0, by inverse iteration on the record's own mesh. */
static int pd_eigenfunction(bvp *B, int rn, int rm, const double *rtm, const double *ru,
                            const double *par, double *v)
{
    abk_work *w = B->w;
    const int n = B->n;
    abk_colloc col;
    if (abk_colloc_init(&col, rm) != 0) return abk_fail(w, ABK_ERR_START, "bad NCOL in the PD record");
    abk_bsys *S = abk_bsys_new(n, rm, rn, 0);
    const int nr = rm * n, ntpl = rn * rm + 1;
    double *rc_ = calloc((size_t)rn * nr, sizeof(double));
    double *res = calloc((size_t)nr, sizeof(double));
    double *scr = calloc((size_t)n * (3 + n + 1), sizeof(double));
    double *rbc = calloc((size_t)n, sizeof(double));
    int rc = ABK_OK;
    if (!S || !rc_ || !res || !scr || !rbc) { rc = abk_fail(w, ABK_ERR_NOMEM, "out of memory"); goto done; }
    B->cur_par = par;
    B->rhs_np = 0;   /* no parameter columns needed here */
    for (int j = 0; j < rn && rc == ABK_OK; j++) {
        const double h = rtm[j + 1] - rtm[j];
        int r = abk_colloc_interval(&col, n, 0, h, ru + (size_t)j * rm * n, rhs_fn, B, res,
                                    S->blk + (size_t)j * nr * S->nc, NULL, scr);
        if (r != 0) rc = r;
    }
    B->rhs_np = B->np;
    if (rc != ABK_OK) goto done;
    for (int c = 0; c < n; c++) {
        S->bca[c + c * n] = 1.0;
        S->bcb[c + c * n] = 1.0;
    }
    int f = abk_bsys_factor(S, 0);
    if (f < 0) { rc = abk_fail(w, ABK_ERR_LAPACK, "LAPACK failure (PD eigenfunction)"); goto done; }
    if (f > 0) {
        /* exactly singular (the PD located exactly): perturb the boundary
         * rows slightly so that inverse iteration has factors to work with */
        for (int c = 0; c < n; c++) S->bcb[c + c * n] = 1.0 + 1e-12;
        if (abk_bsys_factor(S, 0) != 0) {
            rc = abk_fail(w, ABK_ERR_START, "the PD eigenfunction could not be computed");
            goto done;
        }
    }
    /* inverse iteration: v <- J^-1 M v, M = values at the Gauss points */
    for (int q = 0; q < ntpl; q++)
        for (int c = 0; c < n; c++) v[q * n + c] = sin(1.0 + 0.37 * q + 1.3 * c);
    for (int it = 0; it < 4; it++) {
        for (int j = 0; j < rn; j++) {
            const double h = rtm[j + 1] - rtm[j];
            for (int i = 0; i < rm; i++)
                for (int c = 0; c < n; c++) {
                    double s = 0.0;
                    for (int k = 0; k <= rm; k++) s += col.lv[i][k] * v[(j * rm + k) * n + c];
                    rc_[j * nr + i * n + c] = h * s;
                }
        }
        memset(rbc, 0, sizeof(double) * n);
        if (abk_bsys_solve(S, rc_, rbc, NULL, v) != 0) {
            rc = abk_fail(w, ABK_ERR_LAPACK, "LAPACK failure (PD eigenfunction)");
            goto done;
        }
        double mx = 0.0;
        for (int q = 0; q < ntpl * n; q++) mx = fmax(mx, fabs(v[q]));
        if (!(mx > 0.0) || !isfinite(mx)) {
            rc = abk_fail(w, ABK_ERR_START, "the PD eigenfunction could not be computed");
            goto done;
        }
        for (int q = 0; q < ntpl * n; q++) v[q] /= mx;
    }
done:
    abk_bsys_free(S);
    free(rc_); free(res); free(scr); free(rbc);
    return rc;
}

/* Branch switching at a PD: the doubled orbit, direction = the PD eigenfunction. */
static int start_from_pd(bvp *B, const abk_solution *st, int rn, int rm, const double *rtm)
{
    abk_work *w = B->w;
    const int n = B->n, rt = rn * rm + 1;
    bvp_pt *X = &B->cur;
    const int nold = st->npar < B->npa ? st->npar : B->npa;
    memcpy(X->par, st->par, sizeof(double) * nold);
    const int dn = 2 * rn, dt = dn * rm + 1;
    double *v = calloc((size_t)rt * n, sizeof(double));
    double *du = calloc((size_t)dt * n, sizeof(double));
    double *dv = calloc((size_t)dt * n, sizeof(double));
    double *dtm = calloc((size_t)dn + 1, sizeof(double));
    int rc = ABK_OK;
    if (!v || !du || !dv || !dtm) { rc = abk_fail(w, ABK_ERR_NOMEM, "out of memory"); goto done; }
    rc = pd_eigenfunction(B, rn, rm, rtm, st->u, X->par, v);
    if (rc != ABK_OK) {
        if (rc > 0) rc = abk_fail(w, ABK_ERR_NONFINITE, "%s", B->nf_msg);
        goto done;
    }
    for (int j = 0; j <= rn; j++) {
        dtm[j] = 0.5 * rtm[j];
        dtm[rn + j] = 0.5 + 0.5 * rtm[j];
    }
    for (int q = 0; q < rt; q++)
        for (int c = 0; c < n; c++) {
            du[q * n + c] = st->u[q * n + c];
            dv[q * n + c] = v[q * n + c];
            du[(rt - 1 + q) * n + c] = st->u[q * n + c];
            dv[(rt - 1 + q) * n + c] = -v[q * n + c];
        }
    X->par[10] = 2.0 * st->par[10];
    bvp_take_solution(B, dn, rm, dtm, du, X->u);
    abk_mesh_interp(n, dn, rm, dtm, dv, B->N, B->m, B->tm, X->tau, B->tbuf);
    for (int l = 0; l < B->np; l++) X->tau[(size_t)B->ntpl * n + l] = 0.0;
    if (bvp_wnormalize(B, X->tau) != 0) { rc = abk_fail(w, ABK_ERR_START, "degenerate PD eigenfunction"); goto done; }
    rc = bvp_eval_upold(B, X);
    if (rc != 0) {
        if (bvp_user_error(B, rc) == 1) rc = abk_fail(w, ABK_ERR_NONFINITE, "%s", B->nf_msg);
        goto done;
    }
    mark_unanalysed(w, X);
done:
    free(v); free(du); free(dv); free(dtm);
    return rc;
}

/* ---------------------------------------------------------------- mesh */

static int adapt_mesh(bvp *B, bvp_pt *X)
{
    const int n = B->n, N = B->N;
    if (abk_mesh_adapt(n, N, B->m, B->tm, X->u, 1, N, B->tm2, B->mscr) < 0) return 0;
    abk_mesh_interp(n, N, B->m, B->tm, X->u, N, B->m, B->tm2, B->ubuf, B->tbuf);
    memcpy(X->u, B->ubuf, sizeof(double) * B->ntpl * n);
    abk_mesh_interp(n, N, B->m, B->tm, X->tau, N, B->m, B->tm2, B->ubuf, B->tbuf);
    memcpy(X->tau, B->ubuf, sizeof(double) * B->ntpl * n);
    memcpy(B->tm, B->tm2, sizeof(double) * (N + 1));
    set_mesh(B);
    bvp_wnormalize(B, X->tau);
    /* re-linearise on the new mesh: tangent and determinant sign there */
    bvp_pt_copy(B, &B->keep, X);
    arc_t arc = {B->keep.u, B->keep.par, B->keep.tau, 0.0, ARC_STEP, 0};
    const int have_ev = X->have_ev, nins = X->nins, stable = X->stable, bad = X->ev_bad;
    double pd = X->fn[EV_PD], tr = X->fn[EV_TR], ang = X->tr_angle;
    int rc = bvp_analyse(B, X, &arc, 0);
    if (rc < 0) return rc;
    if (rc > 0) {
        bvp_pt_copy(B, X, &B->keep);   /* keep the interpolated data */
        return 0;
    }
    memcpy(X->ev_re, B->keep.ev_re, sizeof(double) * n);
    memcpy(X->ev_im, B->keep.ev_im, sizeof(double) * n);
    memcpy(X->ev_log, B->keep.ev_log, sizeof(double) * n);
    X->have_ev = have_ev; X->nins = nins; X->stable = stable; X->ev_bad = bad;
    X->fn[EV_PD] = pd; X->fn[EV_TR] = tr; X->tr_angle = ang;
    return 0;
}


/* ---------------------------------------------------------------- driver */

static int setup(bvp *B, abk_work *w)
{
    const abk_settings *s = &w->s;
    memset(B, 0, sizeof *B);
    B->w = w;
    B->s = s;
    B->n = s->ndim;
    B->m = s->ncol;
    B->N = s->ntst;
    B->npa = w->npar_alloc;
    B->isp = s->isp;
    B->far_ev = -1;
    if (B->npa < 12)
        return abk_fail(w, ABK_ERR_SETTINGS, "IPS = 2 needs at least 12 parameters (PAR(11) = period)");
    if (abk_colloc_init(&B->col, s->ncol) != 0)
        return abk_fail(w, ABK_ERR_SETTINGS, "NCOL = %d: must be 2..7", s->ncol);
    if (s->ntst < 1) return abk_fail(w, ABK_ERR_SETTINGS, "NTST = %d: must be at least 1", s->ntst);
    if (s->isw == -2)
        return abk_fail(w, ABK_ERR_UNSUPPORTED,
                        "ISW = -2 with IPS = 2 is not supported (ISW = 2 continues LPC / PD / TR / BP "
                        "curves of cycles)");
    B->np = B->rhs_np = 2;
    if (s->isw == 2 || s->isw == 3) {
        int crc = bvp_cyl_setup(B);   /* B->n, B->np, B->ifree of the extended system */
        if (crc != ABK_OK) return crc;
    } else {
        /* free parameters: ICP(1) and the next listed one (PAR(11) unless the
         * constants say otherwise) */
        B->ifree[0] = s->icp[0] - 1;
        if (s->nicp >= 2) B->ifree[1] = s->icp[1] - 1;
        else B->ifree[1] = 10;
        if (B->ifree[0] == B->ifree[1])
            return abk_fail(w, ABK_ERR_SETTINGS, "IPS = 2 needs two different free parameters (ICP = [%d, %d])",
                            B->ifree[0] + 1, B->ifree[1] + 1);
    }
    for (int l = 0; l < B->np; l++) {
        if (B->ifree[l] < 0 || B->ifree[l] >= B->npa)
            return abk_fail(w, ABK_ERR_SETTINGS, "bad ICP entry %d", B->ifree[l] + 1);
        B->icp_out[l] = B->ifree[l] + 1;
        if (B->ifree[l] != 10 && (!B->lk || (B->ifree[l] != B->ip_th && B->ifree[l] != B->ip_nrm &&
                                             B->ifree[l] != B->ip_ang)))
            B->fdcols[B->nfdc++] = B->ifree[l];
    }
    B->ntpl = B->N * B->m + 1;
    B->nr = B->m * B->n;
    B->nx = B->ntpl * B->n + B->np;
    if (bvp_alloc(B) != 0) return abk_fail(w, ABK_ERR_NOMEM, "out of memory for the periodic solver");
    for (int c = 0; c < B->n; c++) B->thu[c] = 1.0;
    for (int i = 0; i < s->nthu; i++) {
        const int k = s->thu[i].index;
        if (k >= 1 && k <= B->n) B->thu[k - 1] = s->thu[i].value;
    }
    for (int l = 0; l < B->np; l++) {
        B->thl[l] = 1.0;
        for (int i = 0; i < s->nthl; i++)
            if (s->thl[i].index == B->ifree[l] + 1) B->thl[l] = s->thl[i].value;
    }
    double uz[2 * ABK_MAXLIST];
    abk_uz_eval(w, B->cur.par, uz, &B->nuz);
    abk_mesh_uniform(B->N, B->tm);
    set_mesh(B);
    return ABK_OK;
}

static int start_from_record(bvp *B, const abk_solution *st, int *stab_known);

/* the start point in B->cur; *stab_known: its multipliers are meaningful */
static int make_start(bvp *B, int *stab_known)
{
    abk_work *w = B->w;
    const abk_solution *st = w->start;
    *stab_known = 1;
    if (B->lk && B->stage == 1) {
        *stab_known = 0;
        return bvp_cyl_start1(B);
    }
    abk_solution narrow;
    double *nub = NULL, *ndb = NULL;
    if (st && B->lk == ABK_TY_BPC) {
        /* the stock AUTO-07p's 4n starting data: its first 2n columns are (u, w) */
        int nr = bvp_cbp_narrow(B, st, &narrow, &nub, &ndb);
        if (nr < 0) return abk_fail(w, ABK_ERR_NOMEM, "out of memory");
        if (nr > 0) {
            int rc = start_from_record(B, &narrow, stab_known);
            free(nub); free(ndb);
            return rc;
        }
    }
    return start_from_record(B, st, stab_known);
}

static int start_from_record(bvp *B, const abk_solution *st, int *stab_known)
{
    abk_work *w = B->w;
    const abk_settings *s = B->s;
    const int n = B->n;
    if (st && st->ndim != n)
        return abk_fail(w, ABK_ERR_SETTINGS, "the start record (label %d) has %d components but NDIM = %d",
                        st->lab, st->ndim, n);
    if (!st) {
        /* IRS = 0: stpnt sampled on the (uniform) mesh */
        for (int q = 0; q < B->ntpl; q++) {
            int rc = abk_call_stpnt(w, B->t[q], B->cur.u + (size_t)q * n, B->cur.par);
            if (rc != ABK_OK) return rc;
        }
        if (!(B->cur.par[10] > 0.0))
            return abk_fail(w, ABK_ERR_START, "stpnt must set the period PAR(11) > 0 (got %g)",
                            B->cur.par[10]);
        return correct_start(B, &B->cur, 0);
    }
    const int base = st->itp % 10;
    if (st->ntpl <= 1) {
        if (base == ABK_TY_HB || (s->start_type % 10) == ABK_TY_HB) {
            *stab_known = 0;
            return start_from_hb(B, st);
        }
        return abk_fail(w, ABK_ERR_START,
                        "IPS = 2 restarts from a Hopf point (TY 3) or a periodic orbit; label %d is an "
                        "equilibrium of type %d", st->lab, st->itp);
    }
    int rn = 0, rm = 0;
    double *rtm = NULL;
    int rc = bvp_record_mesh(B, st, &rn, &rm, &rtm);
    if (rc != ABK_OK) return rc;
    const int nold = st->npar < B->npa ? st->npar : B->npa;
    memcpy(B->cur.par, st->par, sizeof(double) * nold);
    if (s->isw == -1 && (base == ABK_TY_PD || (s->start_type % 10) == ABK_TY_PD)) {
        *stab_known = 0;
        rc = start_from_pd(B, st, rn, rm, rtm);
        free(rtm);
        return rc;
    }
    if (s->isw == -1 && (base == ABK_TY_BPC || (s->start_type % 10) == ABK_TY_BPC)) {
        rc = bvp_start_from_bpc(B, st, rn, rm, rtm);
        free(rtm);
        return rc;
    }
    if (!(B->cur.par[10] > 0.0)) {
        free(rtm);
        return abk_fail(w, ABK_ERR_START, "the periodic record (label %d) has period PAR(11) = %g",
                        st->lab, B->cur.par[10]);
    }
    bvp_take_solution(B, rn, rm, rtm, st->u, B->cur.u);
    int have_dir = bvp_record_direction(B, st, rn, rm, rtm, B->cur.tau);
    free(rtm);
    return correct_start(B, &B->cur, have_dir);
}

static int in_window(const bvp *B, const bvp_pt *X)
{
    const abk_settings *s = B->s;
    const double p = X->par[B->ifree[0]];
    const double meas = measure_of(B, X->u);
    return p >= s->rl0 && p <= s->rl1 && meas >= s->a0 && meas <= s->a1;
}

static void ev_notes(bvp *B, const bvp_pt *prev, const bvp_pt *X)
{
    if (!X->have_ev) return;
    if (X->ev_bad && (!prev->have_ev || !prev->ev_bad))
        abk_msg(B->w, 1, "Multiplier inaccurate");
    else if (!X->ev_bad && prev->have_ev && prev->ev_bad)
        abk_msg(B->w, 1, "Multiplier accurate again");
}

/* On an LPC / PD / TR curve a point's type carries the curve's: 10 * ITPST (AUTO's -54 is
 * a UZ on a fold curve of cycles) */
static int locus_type(const bvp *B, int itp)
{
    if (!B->lk || itp == 0) return itp;
    return itp < 0 ? itp - 10 * B->lk : itp + 10 * B->lk;
}

static int run(bvp *B)
{
    abk_work *w = B->w;
    const abk_settings *s = B->s;
    int stab_known = 1;
    int rc = make_start(B, &stab_known);
    if (rc != ABK_OK) return rc;
    if (B->lk && B->stage == 1) return bvp_cyl_stage1(B);

    w->ntot = 0;
    w->nbranches++;
    w->info.nbranches = w->nbranches;
    double ds = s->ds;
    if (fabs(ds) > s->dsmax) ds = ds < 0 ? -s->dsmax : s->dsmax;

    int itp0 = s->start_labelled ? ABK_TY_EP : 0;
    int lab0 = itp0 ? abk_new_label(w, itp0) : 0;
    rc = emit(B, &B->cur, itp0, lab0, 1, ds, stab_known);
    if (rc != ABK_OK) return rc;
    fold_reference(B, &B->cur, 1);
    if (w->stop_requested) return ABK_OK;
    if (s->nmx > 0 && w->ntot >= s->nmx) return ABK_OK;

    bvp_pt *cur = &B->cur, *nxt = &B->nxt;
    const int nev = EV_UZ0 + B->nuz;
    /* a restart at a special point sits on a zero of that point's test
     * function: the first step must not "find" it again */
    const int start_base = w->start ? (s->start_type ? s->start_type : w->start->itp) % 10 : 0;
    int start_ev = -1;
    if (w->start && w->start->ntpl > 1 && s->isw == -1 && start_base == ABK_TY_BPC)
        start_ev = EV_BP;   /* the switched family starts on the BP */
    else if (w->start && w->start->ntpl > 1 && s->isw != -1) {
        if (start_base == ABK_TY_LPC) start_ev = EV_LP;
        else if (start_base == ABK_TY_BPC) start_ev = EV_BP;
        else if (start_base == ABK_TY_PD) start_ev = EV_PD;
        else if (start_base == ABK_TY_TR) start_ev = EV_TR;
        else if (start_base == ABK_TY_UZ) start_ev = EV_UZ0;   /* the UZ entries that vanish there */
    }
    for (long step = 0;; step++) {
        if (step >= BVP_SAFETY_STEPS) {
            abk_msg(w, 2, "Branch stopped after %d steps (NMX = 0 means unlimited; safety cap)",
                    BVP_SAFETY_STEPS);
            return ABK_OK;
        }
        /* ---- one continuation step, halving on failure ---- */
        for (;;) {
            B->nonfinite = 0;
            rc = step_to(B, cur, ds, nxt, B->isp != 0);
            if (rc < 0) return rc;
            if (rc == 0) break;
            if (fabs(ds) <= s->dsmin * (1.0 + 1e-12)) {
                abk_msg(w, 1, "No convergence using minimum step size");
                if (B->nonfinite) return abk_fail(w, ABK_ERR_NONFINITE, "%s", B->nf_msg);
                w->any_mx = 1;
                const int lab = abk_new_label(w, locus_type(B, ABK_TY_MX));
                rc = emit(B, cur, locus_type(B, ABK_TY_MX), lab, 0, ds, 1);
                if (rc != ABK_OK) return rc;
                snprintf(w->info.message, sizeof w->info.message,
                         "MX: no convergence at the minimum step size DSMIN = %g", s->dsmin);
                return ABK_MX;
            }
            abk_msg(w, 1, "Retrying step");
            double a = fabs(ds) * 0.5;
            if (a < s->dsmin) a = s->dsmin;
            ds = ds < 0 ? -a : a;
        }
        ev_notes(B, cur, nxt);
        if (B->far_ev == EV_BP) { cur->bp_sign = B->far_sign; cur->bp_log = B->far_log; }
        else if (B->far_ev >= 0) cur->fn[B->far_ev] = B->far_fn;
        B->far_ev = -1;
        const double ds_used = ds;
        int niter = nxt->niter;

        /* ---- special points in (cur, nxt] ---- */
        int itp = 0, uzi = -1;
        int cand[BVP_MAXEV], ncand = 0;
        double sest[BVP_MAXEV];
        for (int e = 0; e < nev; e++) {
            if (e < EV_UZ0 && !event_enabled(B, e)) continue;
            if (step == 0 && start_ev >= 0 && e == start_ev && e < EV_UZ0) continue;
            /* a UZ zero within the first 0.1 % of the first step is the start's own, from
             * any start (a UZ label, or a UZR / UZSTOP value equal to the start's) */
            if (step == 0 && e >= EV_UZ0 && fabs(cur->fn[e]) <= 1e-3 * fabs(nxt->fn[e] - cur->fn[e]))
                continue;
            if (!crosses(B, e, cur, nxt)) continue;
            if (e == EV_BP && cur->have_ev && cur->ev_bad && nxt->have_ev && nxt->ev_bad) {
                /* the location would be rejected (cycle_bif.c): the mesh resolves
                 * neither end's multipliers */
                abk_msg(w, 1, "Possible special point (BP test function changes sign where the "
                        "mesh does not resolve the orbit's multipliers: rejected)");
                continue;
            }
            double vrel, vlt;
            if (e == EV_LP && on_vertical_stretch(B, cur, nxt, &vrel, &vlt)) {
                abk_msg(w, 1, "Possible special point (LPC test function changes sign where PAR(%d) "
                        "has stayed within %.1e of the last fold (or the start) while ln PERIOD "
                        "changed by %.2f, on orbits the mesh does not resolve: rejected)",
                        s->icp[0], vrel, vlt);
                continue;
            }
            double fa = bvp_event_value(cur, e, fmax(cur->bp_log, nxt->bp_log));
            double fb = bvp_event_value(nxt, e, fmax(cur->bp_log, nxt->bp_log));
            double sfrac = (isfinite(fa) && isfinite(fb) && fa != fb) ? fa / (fa - fb) : 0.5;
            cand[ncand] = e;
            sest[ncand++] = sfrac;
        }
        /* earliest estimated crossing first */
        for (int i = 1; i < ncand; i++)
            for (int k = i; k > 0 && sest[k] < sest[k - 1]; k--) {
                double ts = sest[k]; sest[k] = sest[k - 1]; sest[k - 1] = ts;
                int te = cand[k]; cand[k] = cand[k - 1]; cand[k - 1] = te;
            }
        int located = -1;
        double far_fn = NAN, far_log = NAN;
        int far_sign = 0;
        for (int i = 0; i < ncand; i++) {
            const int e = cand[i];
            int found = 0;
            rc = bvp_locate(B, e, cur, nxt, ds_used, &found);
            if (rc < 0) return rc;
            if (!found) continue;
            /* a UZ solved for directly took a real Newton solve from the chord: its
             * iterations adapt the step, as those of AUTO's last location solve */
            if (B->loc_direct) niter = B->trial.niter;
            else rc = bvp_location_iterations(B, cur, nxt, B->loc_s - ds_used, &niter);
            if (rc < 0) return rc;
            /* the located point replaces nxt */
            far_fn = nxt->fn[e];
            far_sign = nxt->bp_sign;
            far_log = nxt->bp_log;
            bvp_pt_copy(B, nxt, &B->trial);
            nxt->niter = niter;
            located = e;
            itp = event_type(e);
            if (e >= EV_UZ0) uzi = e - EV_UZ0;
            break;
        }

        /* ---- labels, stops ---- */
        double ds_next = ds;
        if (s->iads > 0 && (w->ntot + 1) % s->iads == 0) ds_next = abk_adapt_ds(s, ds, niter);
        int end = 0;
        if (!in_window(B, nxt)) end = 1;
        if (s->nmx > 0 && w->ntot + 1 >= s->nmx) end = 1;
        if (end && (itp == 0)) itp = ABK_TY_EP;
        if (itp == 0 && s->npr > 0 && (w->ntot + 1) % s->npr == 0) itp = ABK_TY_RG;
        if (uzi >= 0 && abk_uz_stops(w, uzi)) end = 1;
        itp = locus_type(B, itp);
        const int lab = itp ? abk_new_label(w, itp) : 0;
        rc = emit(B, nxt, itp, lab, 0, ds_next, 1);
        if (rc != ABK_OK) return rc;
        fold_reference(B, nxt, located == EV_LP);
        if (end || w->stop_requested) return ABK_OK;
        /* the crossed function continues from the far side's value, so the
         * zero just located is not detected again */
        B->far_ev = located;
        B->far_fn = far_fn;
        B->far_sign = far_sign;
        B->far_log = far_log;

        /* ---- advance ---- */
        bvp_pt tmp = *cur;
        *cur = *nxt;
        *nxt = tmp;
        ds = ds_next;
        if (s->iad > 0 && w->ntot % s->iad == 0) {
            rc = adapt_mesh(B, cur);
            if (rc < 0) return rc;
        }
    }
}

int abk_bvp_solve(abk_work *w)
{
    bvp B;
    int rc = setup(&B, w);
    if (rc == ABK_OK) {
        rc = run(&B);
        if (rc >= 0 && w->info.message[0] == 0)
            snprintf(w->info.message, sizeof w->info.message, "%s",
                     w->stop_requested ? "stopped (STOP/UZSTOP/SP)" : "normal end");
    }
    bvp_free(&B);
    return rc;
}
