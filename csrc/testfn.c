/*
 * testfn.c -- point evaluation (tangent, test functions, eigenvalues) and
 * special-point location for algebraic continuation.
 *
 * Test functions (all evaluated at converged points):
 *   LP: the parameter component of the unit tangent; it changes sign at a
 *       fold because tangents are oriented continuously along the branch.
 *   BP: det [F_u F_p; b^T] for a border b close to the tangent; its sign is
 *       that of <b, w(J)> with w(J) the cofactor vector spanning ker J,
 *       which turns over at a simple branch point but not at a fold.
 *   HB: the real part of the complex pair nearest the imaginary axis.
 * Location works on a chord parametrisation of the interval [X, Y]: the
 * trial point at t solves F = 0 on the hyperplane <x - X, c>_W = t |c|_W,
 * c = Y - X, so both ends are exact members of the family and a bracketing
 * iteration (Anderson-Bjorck regula falsi) applies.  It stops once two
 * iterates straddle the zero within EPSS (relative to the interval) and
 * then takes one secant step between them, which puts the located point
 * far inside that tolerance (AUTO stops at EPSS itself).
 */
#include "testfn.h"
#include "linalg.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ---- point records ------------------------------------------------------ */

int ae_pt_alloc(struct abk_ae_ws *ws, ae_pt *p)
{
    size_t n1 = (size_t)ws->n1, n = (size_t)ws->n, np = (size_t)ws->np;
    size_t nuz = ws->nuz > 0 ? (size_t)ws->nuz : 1;
    size_t total = 2 * n1 + np + 2 * n + nuz;
    memset(p, 0, sizeof *p);
    double *b = calloc(total, sizeof(double));
    if (!b) return ABK_ERR_NOMEM;
    p->block = b;
    p->x = b;
    b += n1;
    p->dir = b;
    b += n1;
    p->par = b;
    b += np;
    p->ev_re = b;
    b += n;
    p->ev_im = b;
    b += n;
    p->uz = b;
    return ABK_OK;
}

void ae_pt_free(ae_pt *p)
{
    free(p->block);
    memset(p, 0, sizeof *p);
}

void ae_pt_copy(const struct abk_ae_ws *ws, ae_pt *dst, const ae_pt *src)
{
    if (dst == src) return;
    size_t n1 = (size_t)ws->n1, n = (size_t)ws->n, np = (size_t)ws->np;
    size_t nuz = ws->nuz > 0 ? (size_t)ws->nuz : 1;
    void *block = dst->block;
    double *x = dst->x, *dir = dst->dir, *par = dst->par, *er = dst->ev_re, *ei = dst->ev_im,
           *uz = dst->uz;
    *dst = *src;
    dst->block = block;
    dst->x = x;
    dst->dir = dir;
    dst->par = par;
    dst->ev_re = er;
    dst->ev_im = ei;
    dst->uz = uz;
    memcpy(x, src->x, n1 * sizeof(double));
    memcpy(dir, src->dir, n1 * sizeof(double));
    memcpy(par, src->par, np * sizeof(double));
    memcpy(er, src->ev_re, n * sizeof(double));
    memcpy(ei, src->ev_im, n * sizeof(double));
    memcpy(uz, src->uz, nuz * sizeof(double));
}

double ae_wdot(const struct abk_ae_ws *ws, const double *a, const double *b)
{
    double s = 0.0;
    for (int j = 0; j < ws->n1; j++) s += ws->wt[j] * a[j] * b[j];
    return s;
}

static double measure_of(const abk_work *w, const double *u)
{
    int n = w->s.ndim, ip = w->s.iplt;
    if (ip >= 1 && ip <= n) return u[ip - 1];
    if (ip <= -1 && ip >= -n) return u[-ip - 1];
    if (ip > n && ip <= 2 * n) return u[ip - n - 1];
    if (ip > 2 * n && ip <= 3 * n) return fabs(u[ip - 2 * n - 1]);
    double s = 0.0;
    for (int i = 0; i < n; i++) s += u[i] * u[i];
    return sqrt(s);
}

/* ---- spectrum ----------------------------------------------------------- */

static void spectrum(const abk_work *w, struct abk_ae_ws *ws, ae_pt *p)
{
    const int n = ws->n;
    double tr = 0.0, dsum = 0.0;
    for (int i = 0; i < n; i++) {
        tr += ws->dfdu[i + (size_t)i * n];
        dsum += fabs(ws->dfdu[i + (size_t)i * n]);
    }
    /* an even-dimensional trace-free Jacobian looks conservative: AUTO then
     * counts eigenvalues with Re <= 1e-5 as not unstable */
    double tol = (n % 2 == 0 && fabs(tr) <= 1e-10 * (1.0 + dsum)) ? 1e-5 : 0.0;
    memcpy(ws->evA, ws->dfdu, sizeof(double) * (size_t)n * n);
    int info = abk_eig(n, ws->evA, n, p->ev_re, p->ev_im, ws->evwork, ws->evlwork);
    if (info != 0) {
        /* QR did not converge: report NaNs; counts stay those of a flat spectrum */
        for (int i = 0; i < n; i++) p->ev_re[i] = p->ev_im[i] = NAN;
    }
    abk_sort_eigs(n, p->ev_re, p->ev_im);
    int nins = 0, crit = -1, nrob = 0;
    double emax = 1.0;
    for (int i = 0; i < n; i++) emax = fmax(emax, hypot(p->ev_re[i], p->ev_im[i]));
    for (int i = 0; i < n; i++) {
        if (!(p->ev_re[i] > tol)) nins++;
        if (p->ev_re[i] > 1e-9 * emax) nrob++;
        if (p->ev_im[i] != 0.0 && (crit < 0 || fabs(p->ev_re[i]) < fabs(p->ev_re[crit]))) crit = i;
    }
    p->nins = nins;
    p->nunst = n - nins;
    p->nrob = nrob;
    p->has_cpx = crit >= 0;
    p->f_hb = crit >= 0 ? p->ev_re[crit] : 0.0;
    p->omega = crit >= 0 ? fabs(p->ev_im[crit]) : 0.0;
    (void)w;
}

int ae_nunst_excluding(const struct abk_ae_ws *ws, const ae_pt *p, int kind)
{
    const int n = ws->n;
    int crit = -1;
    for (int i = 0; i < n; i++) {
        int cpx = p->ev_im[i] != 0.0;
        if (kind == AE_EV_HB ? !cpx : cpx) continue;
        if (crit < 0 || fabs(p->ev_re[i]) < fabs(p->ev_re[crit])) crit = i;
    }
    if (crit < 0) return p->nrob;
    /* the eigenvalues counted as unstable are the first nrob (sorted) */
    int m = kind == AE_EV_HB ? 2 : 1;
    int excl = 0;
    for (int i = 0; i < n; i++) {
        int same = kind == AE_EV_HB ? (p->ev_re[i] == p->ev_re[crit] && p->ev_im[i] == -p->ev_im[crit])
                                        || i == crit
                                    : i == crit;
        if (same && i < p->nrob) excl++;
    }
    if (excl > m) excl = m;
    return p->nrob - excl;
}

/* Real part of the eigenvalue with Im > 0 nearest to frequency omega (NAN if none). */
static double re_near_omega(const struct abk_ae_ws *ws, const ae_pt *p, double omega)
{
    int best = -1;
    for (int i = 0; i < ws->n; i++)
        if (p->ev_im[i] > 0 && (best < 0 || fabs(p->ev_im[i] - omega) < fabs(p->ev_im[best] - omega)))
            best = i;
    return best < 0 ? NAN : p->ev_re[best];
}

double ae_fval(const struct abk_ae_ws *ws, const ae_pt *p, int kind, int uzi)
{
    switch (kind) {
    case AE_EV_LP: return p->f_lp;
    case AE_EV_BP: return p->f_bp;
    case AE_EV_HB:
        /* follow the crossing pair by its frequency when it is known */
        if (ws->hb_track)
            return re_near_omega(ws, p, ws->hb_om0 + p->t * (ws->hb_om1 - ws->hb_om0));
        return p->has_cpx ? p->f_hb : NAN;
    default: return p->uz[uzi];
    }
}

int ae_cpx_crossings(struct abk_ae_ws *ws, const ae_pt *x, const ae_pt *y)
{
    int ncross = 0;
    for (int i = 0; i < ws->n; i++) {
        if (!(y->ev_im[i] > 0)) continue;
        int best = -1;
        double dbest = INFINITY;
        for (int j = 0; j < ws->n; j++) {
            if (!(x->ev_im[j] > 0)) continue;
            double d = hypot(y->ev_re[i] - x->ev_re[j], y->ev_im[i] - x->ev_im[j]);
            if (d < dbest) {
                dbest = d;
                best = j;
            }
        }
        if (best < 0) continue;
        if ((y->ev_re[i] > 0) != (x->ev_re[best] > 0)) {
            ncross++;
            ws->hb_om0 = x->ev_im[best];
            ws->hb_om1 = y->ev_im[i];
            ws->hb_re0 = x->ev_re[best];
            ws->hb_re1 = y->ev_re[i];
        }
    }
    return ncross;
}

/* ---- evaluation at a converged point ------------------------------------ */

int ae_nullspace(abk_work *w, struct abk_ae_ws *ws, const double *x, const double *par_base,
                 double *v1, double *v2)
{
    const int n = ws->n, n1 = ws->n1;
    int rc = ae_jacobian(w, ws, x, par_base, 2);
    if (rc != ABK_OK) return rc;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) ws->svdA[i + (size_t)j * n] = ws->dfdu[i + (size_t)j * n];
    for (int i = 0; i < n; i++) ws->svdA[i + (size_t)n * n] = ws->dfdp[i + (size_t)ws->ip * n];
    int info = abk_svd_right(n, n1, ws->svdA, n, ws->svds, ws->svdvt, ws->svdwork, ws->svdlwork);
    if (info != 0) return abk_fail(w, ABK_ERR_LAPACK, "dgesvd failed (info %d) computing a null vector", info);
    for (int j = 0; j < n1; j++) {
        v1[j] = ws->svdvt[(n1 - 1) + (size_t)j * n1];
        if (v2) v2[j] = ws->svdvt[(n1 - 2) + (size_t)j * n1];
    }
    return ABK_OK;
}

int ae_start_nullvector(abk_work *w, struct abk_ae_ws *ws, const double *x, const double *par_base,
                        double *v)
{
    const int n = ws->n, n1 = ws->n1;
    if (n < AE_NULL_LU_MIN) return ae_nullspace(w, ws, x, par_base, v, NULL);
    /* big systems: the null vector of [F_u F_p] from one LU of the matrix bordered
     * by a fixed generic row c, [F_u F_p; c^T] v = e_n+1, normalised -- the SVD's
     * vector up to sign and rounding (the callers orient it) at an O(n^3 / 3)
     * instead of a full SVD's cost; a singular bordered matrix (a branch point,
     * or c orthogonal to the null vector) falls back to the SVD */
    int rc = ae_jacobian(w, ws, x, par_base, 2);
    if (rc != ABK_OK) return rc;
    double *A = ws->A;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) A[i + (size_t)j * n1] = ws->dfdu[i + (size_t)j * n];
    for (int i = 0; i < n; i++) A[i + (size_t)n * n1] = ws->dfdp[i + (size_t)ws->ip * n];
    for (int j = 0; j < n1; j++) A[n + (size_t)j * n1] = 1.0 + 0.5 * sin(1.3 * j + 0.7);
    if (abk_lu_factor(n1, A, n1, ws->ipiv) != 0) return ae_nullspace(w, ws, x, par_base, v, NULL);
    memset(v, 0, sizeof(double) * n1);
    v[n] = 1.0;
    abk_lu_solve(n1, A, n1, ws->ipiv, v, 1);
    double s = 0.0;
    for (int j = 0; j < n1; j++) s += v[j] * v[j];
    s = sqrt(s);
    if (!(s > 0.0) || !isfinite(s)) return ae_nullspace(w, ws, x, par_base, v, NULL);
    for (int j = 0; j < n1; j++) v[j] /= s;
    return ABK_OK;
}

int ae_eval(abk_work *w, struct abk_ae_ws *ws, ae_pt *p, const double *border)
{
    const int n = ws->n, n1 = ws->n1;
    p->par[ws->ip] = p->x[n];
    int rc = ae_jacobian(w, ws, p->x, p->par, 2);
    if (rc != ABK_OK) return rc;

    double *A = ws->A;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) A[i + (size_t)j * n1] = ws->dfdu[i + (size_t)j * n];
    for (int i = 0; i < n; i++) A[i + (size_t)n * n1] = ws->dfdp[i + (size_t)ws->ip * n];
    for (int j = 0; j < n1; j++) A[n + (size_t)j * n1] = ws->wt[j] * border[j];
    int info = abk_lu_factor(n1, A, n1, ws->ipiv);
    if (info == 0) {
        int sg;
        double la;
        abk_lu_det(n1, A, n1, ws->ipiv, &sg, &la);
        p->f_bp = sg * exp(la > 700.0 ? 700.0 : la);
        double *z = p->dir;
        memset(z, 0, sizeof(double) * n1);
        z[n] = 1.0;
        abk_lu_solve(n1, A, n1, ws->ipiv, z, 1);
    } else {
        /* exactly singular (a branch point hit dead on): the SVD null vector */
        p->f_bp = 0.0;
        rc = ae_nullspace(w, ws, p->x, p->par, p->dir, NULL);
        if (rc != ABK_OK) return rc;
        if (ae_wdot(ws, p->dir, border) < 0)
            for (int j = 0; j < n1; j++) p->dir[j] = -p->dir[j];
    }
    double nz = sqrt(fabs(ae_wdot(ws, p->dir, p->dir)));
    if (!(nz > 0.0) || !isfinite(nz))
        return abk_fail(w, ABK_ERR_LAPACK, "the branch tangent at PAR(%d) = %g is not finite",
                        w->s.icp[0], p->x[n]);
    for (int j = 0; j < n1; j++) p->dir[j] = p->dir[j] / nz + 0.0;   /* + 0.0: no -0 in output */
    p->f_lp = p->dir[n];

    if (ws->ev_on) {
        spectrum(w, ws, p);
    } else {
        p->nunst = p->nins = p->nrob = 0;
        p->has_cpx = 0;
        p->f_hb = p->omega = 0.0;
    }
    /* AUTO keeps the Hopf period estimate 2 pi / omega in PAR(11) */
    if (ws->hb_on && p->has_cpx && p->omega > 0.0 && ws->np > 10 && ws->ip != 10)
        p->par[10] = 2.0 * M_PI / p->omega;

    p->measure = measure_of(w, p->x);
    if (w->prob.user->pvls) {
        rc = abk_call_pvls_equilibrium(w, n, &ws->tzero, p->x, p->dir, p->measure, p->par);
        if (rc != ABK_OK) return rc;
        p->par[ws->ip] = p->x[n];
    }
    int nuz = 0;
    abk_uz_eval(w, p->par, p->uz, &nuz);
    return ABK_OK;
}

/* ---- location ------------------------------------------------------------ */

int ae_chord_point(abk_work *w, struct abk_ae_ws *ws, const ae_pt *gx, const ae_pt *y, double t,
                   const ae_pt *pa, double ta, const ae_pt *pb, double tb, ae_pt *out)
{
    const int n1 = ws->n1;
    double *c = ws->vtmp;
    for (int j = 0; j < n1; j++) c[j] = y->x[j] - gx->x[j];
    double L = sqrt(fabs(ae_wdot(ws, c, c)));
    if (!(L > 0.0)) return AE_NOCONV;
    for (int j = 0; j < n1; j++) c[j] /= L;
    double a = tb != ta ? (t - ta) / (tb - ta) : 0.0;
    for (int j = 0; j < n1; j++) out->x[j] = pa->x[j] + a * (pb->x[j] - pa->x[j]);
    memcpy(out->par, gx->par, sizeof(double) * ws->np);
    int nit = 0;
    int rc = ae_newton(w, ws, out->x, gx->par, gx->x, c, t * L, AE_PLANE, &nit, NULL);
    if (rc != ABK_OK) return rc;
    out->niter = nit;
    out->t = t;
    return ae_eval(w, ws, out, gx->dir);
}

/* At a branch point [F_u F_p] has a two-dimensional null space and every
 * bordered system is singular, so the tangent ae_eval() solves for there is
 * dominated by the direction of the crossing branch (the closer the
 * location, the more so).  The tangent of the branch being followed comes
 * from the bracketing points a (at ta) and b (at tb) on either side: the
 * chord between them once they are close, else their own tangents (regular
 * there) interpolated to the point, which is second-order accurate.  It
 * predicts the next step, and automatic branch switching takes the second
 * direction orthogonal to it. */
static void bp_tangent(const struct abk_ae_ws *ws, ae_pt *p, const ae_pt *a, double ta, const ae_pt *b,
                       double tb, const double *ref)
{
    double *c = ws->vrow;
    if (fabs(tb - ta) <= 1e-3) {
        for (int j = 0; j < ws->n1; j++) c[j] = b->x[j] - a->x[j];
    } else {
        const double f = (p->t - ta) / (tb - ta);
        const double sa = ae_wdot(ws, a->dir, ref) < 0 ? -1.0 : 1.0;
        const double sb = ae_wdot(ws, b->dir, ref) < 0 ? -1.0 : 1.0;
        for (int j = 0; j < ws->n1; j++) c[j] = (1.0 - f) * sa * a->dir[j] + f * sb * b->dir[j];
    }
    double nz = sqrt(fabs(ae_wdot(ws, c, c)));
    if (!(nz > 0.0) || !isfinite(nz)) return;
    double sg = ae_wdot(ws, c, ref) < 0 ? -1.0 : 1.0;
    for (int j = 0; j < ws->n1; j++) p->dir[j] = sg * c[j] / nz + 0.0;
    p->f_lp = p->dir[ws->n];
}

/* Close to a branch point the hyperplane of a trial point also cuts the
 * crossing branch (at a pitchfork at a distance of only the square root of
 * the distance to the BP), and Newton may converge there.  A point on the
 * followed branch lies next to the interpolation between the bracket ends;
 * one much farther off (a quarter of the bracket) is on the other branch. */
static int jumped(const struct abk_ae_ws *ws, const ae_pt *p, const ae_pt *a, double ta, const ae_pt *b,
                  double tb, double t)
{
    const double f = tb != ta ? (t - ta) / (tb - ta) : 0.0;
    double dev = 0.0, wid = 0.0;
    for (int j = 0; j < ws->n1; j++) {
        const double d = b->x[j] - a->x[j];
        const double e = p->x[j] - (a->x[j] + f * d);
        dev += ws->wt[j] * e * e;
        wid += ws->wt[j] * d * d;
    }
    return sqrt(dev) > 0.25 * sqrt(wid) + 1e-13;
}

int ae_locate(abk_work *w, struct abk_ae_ws *ws, const ae_pt *gx, const ae_pt *dx, const ae_pt *y,
              int kind, int uzi, ae_pt *out, int *found)
{
    const abk_settings *s = &w->s;
    *found = 0;
    double fa, fb;
    if (kind == AE_EV_HB && ws->hb_track) {
        fa = ws->hb_re0;
        fb = ws->hb_re1;
    } else {
        fa = ae_fval(ws, dx, kind, uzi);
        fb = ae_fval(ws, y, kind, uzi);
    }
    if (!isfinite(fa) || !isfinite(fb) || (fa > 0) == (fb > 0)) return ABK_OK;

    abk_bracket br;
    abk_bracket_init(&br, 0.0, fa, 1.0, fb);
    ae_pt_copy(ws, &ws->la, gx);
    ae_pt_copy(ws, &ws->lb, y);
    double ta = 0.0, tb = 1.0, tprev = NAN, fprev = NAN, fbest = INFINITY;
    int have_best = 0, done = 0, met_tol = 0;
    const double tol = s->epss > 0 ? s->epss : 1e-12;   /* relative to the interval */
    const double ffloor = 1e-11 * fmax(fabs(fa), fabs(fb));
    const int maxit = (s->itmx > 0 ? s->itmx : 1) + 4;
    for (int it = 0; it < maxit && !done; it++) {
        double t = abk_bracket_next(&br);
        int rc = ae_chord_point(w, ws, gx, y, t, &ws->la, ta, &ws->lb, tb, &ws->lt);
        if (rc == AE_NOCONV) {
            t = 0.5 * (br.a + br.b);
            rc = ae_chord_point(w, ws, gx, y, t, &ws->la, ta, &ws->lb, tb, &ws->lt);
        }
        if (rc == AE_NOCONV) break;
        if (rc != ABK_OK) return rc;
        if (kind == AE_EV_BP && jumped(ws, &ws->lt, &ws->la, ta, &ws->lb, tb, t)) {
            /* this close to the BP the zero is known to the bracket */
            met_tol = have_best;
            break;
        }
        double ft = ae_fval(ws, &ws->lt, kind, uzi);
        if (!isfinite(ft)) break;   /* e.g. the complex pair turned real: no bracket here */
        if (fabs(ft) < fbest) {
            fbest = fabs(ft);
            ae_pt_copy(ws, out, &ws->lt);
            have_best = 1;
        }
        /* a determinant is only as smooth as the Newton tolerance: once it is
         * down to that noise the BP is located as well as it can be */
        if (ft == 0.0 || (kind == AE_EV_BP && fabs(ft) <= 1e-6 * fmax(fabs(fa), fabs(fb)))) {
            done = 1;
            break;
        }
        abk_bracket_update(&br, t, ft);
        if (br.side == 1) {
            ae_pt_copy(ws, &ws->lb, &ws->lt);
            tb = t;
        } else {
            ae_pt_copy(ws, &ws->la, &ws->lt);
            ta = t;
        }
        /* the root is known to within tol once the last two iterates straddle
         * it that closely (or the bracket is that small); one secant step
         * between them then lands far inside the tolerance */
        int straddle = isfinite(fprev) && (ft > 0) != (fprev > 0) && fabs(t - tprev) <= tol;
        if (straddle || fabs(br.b - br.a) <= tol) {
            double t0 = straddle ? tprev : (br.side == 1 ? br.a : br.b);
            double f0 = straddle ? fprev : (br.side == 1 ? br.fa : br.fb);
            double ts = t - ft * (t - t0) / (ft - f0);
            if (!(ts > fmin(ta, tb) && ts < fmax(ta, tb))) ts = 0.5 * (ta + tb);
            rc = ae_chord_point(w, ws, gx, y, ts, &ws->la, ta, &ws->lb, tb, &ws->lt);
            if (rc < 0) return rc;
            if (rc == ABK_OK && kind == AE_EV_BP && jumped(ws, &ws->lt, &ws->la, ta, &ws->lb, tb, ts))
                rc = AE_NOCONV;
            double fs = rc == ABK_OK ? ae_fval(ws, &ws->lt, kind, uzi) : NAN;
            met_tol = 1;
            if (isfinite(fs) && fabs(fs) <= fbest) {
                fbest = fabs(fs);
                ae_pt_copy(ws, out, &ws->lt);
            }
            /* the test function must also be down to an absolute floor (a
             * 1e-11 fraction of its values at the ends): the tolerance in t
             * alone leaves e.g. a UZ at PAR = 0 at 1e-5 after a long step */
            if (fbest <= ffloor || fabs(tb - ta) <= 1e-13 || !isfinite(fs) || fs == 0.0) {
                done = 1;
            } else {   /* the secant point narrows the bracket: go on */
                abk_bracket_update(&br, ts, fs);
                if (br.side == 1) {
                    ae_pt_copy(ws, &ws->lb, &ws->lt);
                    tb = ts;
                } else {
                    ae_pt_copy(ws, &ws->la, &ws->lt);
                    ta = ts;
                }
                t = ts;
                ft = NAN;
            }
        }
        tprev = t;
        fprev = ft;
    }
    if (done || met_tol)
        *found = 1;
    else if (have_best)
        *found = 2;   /* not converged: the best point is in out */
    if (*found && kind == AE_EV_BP) bp_tangent(ws, out, &ws->la, ta, &ws->lb, tb, gx->dir);
    return ABK_OK;
}
