/*
 * cont_loci.c -- two-parameter continuation of folds and Hopf points of
 * equilibria (IPS = 0/1, ISW = 2), started from a labelled LP or HB (or a
 * point of an earlier curve), with detection and location of the
 * codimension-2 points:
 *   fold curve:  BT (-21)  <w, v> = 0, w the left null vector
 *                CP (-22)  <w, B(v, v)> = 0
 *                ZH (-23)  a pair lambda_i + lambda_j = 0 that is complex
 *   Hopf curve:  BT (-31)  kappa = omega^2 = 0
 *                GH (-32)  l1 = 0 (lyapunov.c)
 *                ZH (-33)  det(A) / kappa = 0 (a real eigenvalue crosses 0)
 *                HH (33)   a second complex pair with lambda_i + lambda_j = 0
 * (Kuznetsov, Elements, sec. 10.2.2 and 10.3; Govaerts, Numerical methods
 * for bifurcations of dynamical equilibria, ch. 4 and 6).  The extended
 * systems are in loci.h.  Continuation is pseudo-arclength with tangent
 * predictor; events are located on chords between consecutive points
 * (bracketed regula falsi on the test function) as for one-parameter runs.
 */
#include "loci.h"
#include "linalg.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define LOC_NOCONV 1
#define LOC_SAFETY 1000000

/* ---- workspace ---------------------------------------------------------- */

static int pt_alloc(loc_ws *ws, loc_pt *p)
{
    size_t N = (size_t)ws->N, n = (size_t)ws->n, np = (size_t)ws->np;
    size_t nuz = ws->nuz > 0 ? (size_t)ws->nuz : 1;
    double *b = calloc(2 * N + np + 3 * n + nuz, sizeof(double));
    memset(p, 0, sizeof *p);
    if (!b) return ABK_ERR_NOMEM;
    p->block = b;
    p->x = b;
    p->dir = b + N;
    p->par = b + 2 * N;
    p->ev_re = p->par + np;
    p->ev_im = p->ev_re + n;
    p->w = p->ev_im + n;
    p->uz = p->w + n;
    return ABK_OK;
}

static void pt_copy(const loc_ws *ws, loc_pt *d, const loc_pt *s)
{
    if (d == s) return;
    size_t N = (size_t)ws->N, n = (size_t)ws->n, np = (size_t)ws->np;
    size_t nuz = ws->nuz > 0 ? (size_t)ws->nuz : 1;
    loc_pt keep = *d;
    *d = *s;
    d->block = keep.block;
    d->x = keep.x;
    d->dir = keep.dir;
    d->par = keep.par;
    d->ev_re = keep.ev_re;
    d->ev_im = keep.ev_im;
    d->w = keep.w;
    d->uz = keep.uz;
    memcpy(d->block, s->block, (2 * N + np + 3 * n + nuz) * sizeof(double));
}

static loc_pt *all_pts(loc_ws *ws, int k)
{
    loc_pt *fixed[] = {&ws->cur, &ws->B, &ws->la, &ws->lb, &ws->lt};
    if (k < 5) return fixed[k];
    return &ws->ev[k - 5];
}
#define NPTS(ws) (5 + TF_N + (ws)->nuz)

static void ws_free(loc_ws *ws)
{
    if (!ws) return;
    for (int k = 0; k < NPTS(ws); k++) free(all_pts(ws, k)->block);
    free(ws->wt); free(ws->c1); free(ws->c2); free(ws->J); free(ws->ipiv); free(ws->r);
    free(ws->rp); free(ws->rm); free(ws->xw); free(ws->f); free(ws->dfdu); free(ws->dfdp);
    free(ws->parw); free(ws->A); free(ws->M); free(ws->tmp); free(ws->evA); free(ws->evwork);
    free(ws->sec);
    free(ws);
}

static loc_ws *ws_alloc(abk_work *w, int kind)
{
    const abk_settings *s = &w->s;
    loc_ws *ws = calloc(1, sizeof *ws);
    if (!ws) return NULL;
    int n = s->ndim;
    ws->kind = kind;
    ws->n = n;
    ws->m = kind == LOC_FOLD ? 2 * n + 1 : 2 * n + 2;
    ws->N = ws->m + 1;
    ws->np = w->npar_alloc;
    ws->ip1 = s->icp[0] - 1;
    ws->ip2 = s->icp[1] - 1;
    ws->nuz = s->nuzr + s->nuzstop;
    if (ws->nuz > 2 * ABK_MAXLIST) ws->nuz = 2 * ABK_MAXLIST;
    size_t N = (size_t)ws->N, sn = (size_t)n, np = (size_t)ws->np;
    ws->wt = calloc(N, sizeof(double));
    ws->c1 = calloc(sn, sizeof(double));
    ws->c2 = calloc(sn, sizeof(double));
    ws->J = calloc(N * N, sizeof(double));
    ws->ipiv = calloc(N, sizeof(int));
    ws->r = calloc(N, sizeof(double));
    ws->rp = calloc(N, sizeof(double));
    ws->rm = calloc(N, sizeof(double));
    ws->xw = calloc(N, sizeof(double));
    ws->f = calloc(sn, sizeof(double));
    ws->dfdu = calloc(sn * sn, sizeof(double));
    ws->dfdp = calloc(sn * np, sizeof(double));
    ws->parw = calloc(np, sizeof(double));
    ws->A = calloc(sn * sn, sizeof(double));
    ws->M = calloc(N * N, sizeof(double));
    ws->tmp = calloc(8 * sn + 8, sizeof(double));
    ws->evlwork = abk_eig_lwork(n);
    ws->evA = calloc(sn * sn, sizeof(double));
    ws->evwork = calloc((size_t)ws->evlwork, sizeof(double));
    ws->sec = calloc(N, sizeof(double));
    int ok = ws->wt && ws->c1 && ws->c2 && ws->J && ws->ipiv && ws->r && ws->rp && ws->rm && ws->xw &&
             ws->f && ws->dfdu && ws->dfdp && ws->parw && ws->A && ws->M && ws->tmp && ws->evA &&
             ws->evwork && ws->sec;
    for (int k = 0; ok && k < NPTS(ws); k++)
        if (pt_alloc(ws, all_pts(ws, k)) != ABK_OK) ok = 0;
    if (!ok) {
        ws_free(ws);
        return NULL;
    }
    for (int j = 0; j < ws->N; j++) ws->wt[j] = 1.0;
    for (int k = 0; k < s->nthu; k++) ws->wt[s->thu[k].index - 1] = s->thu[k].value;
    for (int k = 0; k < s->nthl; k++) {
        if (s->thl[k].index - 1 == ws->ip1) ws->wt[ws->m] = s->thl[k].value;
        if (s->thl[k].index - 1 == ws->ip2) ws->wt[ws->m - 1] = s->thl[k].value;
    }
    ws->on[TF_BT] = 1;
    ws->on[TF_CP] = kind == LOC_FOLD;
    ws->on[TF_ZH] = n >= (kind == LOC_FOLD ? 3 : 3);
    ws->on[TF_GH] = kind == LOC_HOPF;
    ws->on[TF_HH] = kind == LOC_HOPF && n >= 4;
    return ws;
}

static double wdot(const loc_ws *ws, const double *a, const double *b)
{
    double s = 0.0;
    for (int j = 0; j < ws->N; j++) s += ws->wt[j] * a[j] * b[j];
    return s;
}

static double vdot(int n, const double *a, const double *b)
{
    double s = 0.0;
    for (int i = 0; i < n; i++) s += a[i] * b[i];
    return s;
}

/* ---- the extended system ---------------------------------------------------- */

static void set_par(loc_ws *ws, const double *x, const double *base)
{
    memcpy(ws->parw, base, sizeof(double) * ws->np);
    ws->parw[ws->ip1] = x[ws->m];
    ws->parw[ws->ip2] = x[ws->m - 1];
}

/* F and A = F_u at (x, par) into ws->f, ws->A.  The residual contains A, so
 * without user derivatives (JAC = 0) A gets central differences with the
 * step that balances truncation and rounding per column (eps^(1/3)), about
 * 1e-11 relative instead of the 1e-9 of the kernel's usual 1e-7 steps. */
static int jac_u(abk_work *w, loc_ws *ws, const double *x, const double *par)
{
    const int n = ws->n;
    if (w->s.jac != 0) return abk_call_func(w, x, par, 1, ws->f, ws->A, NULL);
    int rc = abk_call_func(w, x, par, 0, ws->f, NULL, NULL);
    if (rc != ABK_OK) return rc;
    double *up = ws->tmp + 4 * n, *f1 = ws->tmp + 5 * n, *f2 = ws->tmp + 6 * n;
    memcpy(up, x, sizeof(double) * n);
    for (int j = 0; j < n; j++) {
        double h = 6e-6 * (1.0 + fabs(x[j]));
        up[j] = x[j] + h;
        rc = abk_call_func(w, up, par, 0, f1, NULL, NULL);
        if (rc != ABK_OK) return rc;
        up[j] = x[j] - h;
        rc = abk_call_func(w, up, par, 0, f2, NULL, NULL);
        if (rc != ABK_OK) return rc;
        up[j] = x[j];
        for (int i = 0; i < n; i++) ws->A[i + (size_t)j * n] = (f1[i] - f2[i]) / (2.0 * h);
    }
    return ABK_OK;
}

/* R(x) (m values); leaves F_u in ws->A */
static int residual(abk_work *w, loc_ws *ws, const double *x, const double *base, double *R)
{
    const int n = ws->n;
    set_par(ws, x, base);
    int rc = jac_u(w, ws, x, ws->parw);
    if (rc != ABK_OK) return rc;
    const double *v = x + n, *A = ws->A;
    double *Av = ws->tmp;
    for (int i = 0; i < n; i++) {
        double s = 0.0;
        for (int j = 0; j < n; j++) s += A[i + (size_t)j * n] * v[j];
        Av[i] = s;
    }
    memcpy(R, ws->f, sizeof(double) * n);
    if (ws->kind == LOC_FOLD) {
        memcpy(R + n, Av, sizeof(double) * n);
        R[2 * n] = vdot(n, ws->c1, v) - 1.0;
    } else {
        double kap = x[2 * n];
        for (int i = 0; i < n; i++) {
            double s = 0.0;
            for (int j = 0; j < n; j++) s += A[i + (size_t)j * n] * Av[j];
            R[n + i] = s + kap * v[i];
        }
        R[2 * n] = vdot(n, ws->c1, v) - 1.0;
        R[2 * n + 1] = vdot(n, ws->c2, v);
    }
    return ABK_OK;
}

typedef struct { abk_work *w; loc_ws *ws; const double *base; } res_ctx;

static int res_at(void *ctx, const double *x, double *r)
{
    res_ctx *c = ctx;
    return residual(c->w, c->ws, x, c->base, r);
}

/* dR/dx (m x N) into rows 0..m-1 of ws->J (leading dimension N), central differences */
static int jacobian(abk_work *w, loc_ws *ws, const double *x, const double *base)
{
    res_ctx c = {w, ws, base};
    return abk_curve_fd_jacobian(ws->m, ws->N, x, ws->xw, ws->rp, ws->rm, ws->J, res_at, &c);
}

/* Newton on R = 0, <x - xa, d>_W = sigma.  x: predictor in, solution out. */
static int newton(abk_work *w, loc_ws *ws, double *x, const double *base, const double *xa,
                  const double *d, double sigma, int *nit)
{
    const abk_settings *s = &w->s;
    const int N = ws->N;   /* rows 0 .. N-2: the extended system, row N-1: the arclength */
    int maxit = s->itnw + 3;
    *nit = 0;
    for (int it = 1; it <= maxit; it++) {
        int rc = jacobian(w, ws, x, base);
        if (rc == ABK_OK) rc = residual(w, ws, x, base, ws->r);
        if (rc != ABK_OK) return rc;
        const int c = abk_curve_correct(s, N, ws->J, ws->ipiv, ws->r, ws->wt, d, xa, sigma, x,
                                        N - 2);
        if (c == ABK_CURVE_SINGULAR) return LOC_NOCONV;
        *nit = it;
        if (c == ABK_CURVE_NONFINITE) return LOC_NOCONV;
        if (c == 1) return ABK_OK;
    }
    return LOC_NOCONV;
}

/* ---- evaluation ---------------------------------------------------------------- */

/* Product of (lambda_i + lambda_j), i < j, over the eigenvalues not excluded
 * (real because they come in conjugate pairs); *cpx: the factor nearest 0
 * comes from a complex pair (a genuine Hopf-type crossing). */
static double pair_product(const loc_ws *ws, const double *re, const double *im, const int *excl,
                           int *cpx)
{
    double pr = 1.0, pi = 0.0, best = INFINITY;
    *cpx = 0;
    for (int i = 0; i < ws->n; i++) {
        if (excl[i]) continue;
        for (int j = i + 1; j < ws->n; j++) {
            if (excl[j]) continue;
            double a = re[i] + re[j], b = im[i] + im[j];
            double nr = pr * a - pi * b, ni = pr * b + pi * a;
            pr = nr;
            pi = ni;
            double mag = hypot(a, b);
            if (mag < best) {
                best = mag;
                *cpx = im[i] != 0.0 && fabs(im[i] + im[j]) <= 1e-9 * (1.0 + fabs(im[i]));
            }
        }
    }
    return pr;
}

static double measure_of(const abk_work *w, const double *u)
{
    int n = w->s.ndim, ip = w->s.iplt;
    if (ip >= 1 && ip <= n) return u[ip - 1];
    if (ip <= -1 && ip >= -n) return u[-ip - 1];
    double s = 0.0;
    for (int i = 0; i < n; i++) s += u[i] * u[i];
    return sqrt(s);
}

/* Everything at a converged p->x: tangent (oriented along border), eigenvalues,
 * test functions (ref: the neighbouring point whose left null vector orients
 * this one's), l1, PAR after pvls, UZ functions. */
static int eval(abk_work *w, loc_ws *ws, loc_pt *p, const double *border, const loc_pt *ref)
{
    const int n = ws->n, m = ws->m, N = ws->N;
    const double *base = p->par;
    int rc = jacobian(w, ws, p->x, base);
    if (rc != ABK_OK) return rc;
    for (int j = 0; j < N; j++) ws->J[m + (size_t)j * N] = ws->wt[j] * border[j];
    memset(p->dir, 0, sizeof(double) * N);
    p->dir[m] = 1.0;
    if (abk_lu_factor(N, ws->J, N, ws->ipiv) != 0)
        return abk_fail(w, ABK_ERR_LAPACK, "singular extended system on the %s curve at PAR(%d) = %g",
                        ws->kind == LOC_FOLD ? "fold" : "Hopf", ws->ip1 + 1, p->x[m]);
    abk_lu_solve(N, ws->J, N, ws->ipiv, p->dir, 1);
    double nz = sqrt(fabs(wdot(ws, p->dir, p->dir)));
    if (!(nz > 0) || !isfinite(nz)) return abk_fail(w, ABK_ERR_LAPACK, "non-finite tangent on a locus");
    if (wdot(ws, p->dir, border) < 0) nz = -nz;
    for (int j = 0; j < N; j++) p->dir[j] = p->dir[j] / nz + 0.0;

    rc = residual(w, ws, p->x, base, ws->r);   /* F_u at the point into ws->A */
    if (rc != ABK_OK) return rc;
    memcpy(p->par, ws->parw, sizeof(double) * ws->np);
    memcpy(ws->evA, ws->A, sizeof(double) * (size_t)n * n);
    if (abk_eig(n, ws->evA, n, p->ev_re, p->ev_im, ws->evwork, ws->evlwork) != 0)
        for (int i = 0; i < n; i++) p->ev_re[i] = p->ev_im[i] = NAN;
    abk_sort_eigs(n, p->ev_re, p->ev_im);
    for (int k = 0; k < TF_N; k++) p->tf[k] = NAN;
    p->l1 = NAN;
    int excl[ABK_MAXLIST * 8];
    int *ex = n <= (int)(sizeof excl / sizeof excl[0]) ? excl : NULL;
    const double *v = p->x + n;
    double *t = ws->tmp + n;   /* tmp[0..n) is residual scratch */
    if (ws->kind == LOC_FOLD) {
        /* left null vector: [A^T v; wref^T 0] [w; s] = [0; 1] (wref from ref, or v) */
        const double *wref = ref ? ref->w : v;
        int n1 = n + 1;
        double *Mb = ws->M;
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) Mb[i + (size_t)j * n1] = ws->A[j + (size_t)i * n];
        for (int i = 0; i < n; i++) {
            Mb[i + (size_t)n * n1] = v[i];
            Mb[n + (size_t)i * n1] = wref[i];
        }
        Mb[n + (size_t)n * n1] = 0.0;
        double *z = t;
        memset(z, 0, sizeof(double) * n1);
        z[n] = 1.0;
        if (abk_lu_factor(n1, Mb, n1, ws->ipiv) == 0) {
            abk_lu_solve(n1, Mb, n1, ws->ipiv, z, 1);
            double wn = sqrt(vdot(n, z, z)), vn = sqrt(vdot(n, v, v));
            for (int i = 0; i < n; i++) p->w[i] = z[i] / wn;
            p->tf[TF_BT] = vdot(n, p->w, v) / vn;
            double *vh = z, *bvv = t + n1;
            for (int i = 0; i < n; i++) vh[i] = v[i] / vn;
            rc = abk_quadform(w, p->x, p->par, vh, bvv);
            if (rc != ABK_OK) return rc;
            p->tf[TF_CP] = vdot(n, p->w, bvv);
        }
        if (ex && ws->on[TF_ZH]) {
            int k0 = 0;
            for (int i = 1; i < n; i++)
                if (hypot(p->ev_re[i], p->ev_im[i]) < hypot(p->ev_re[k0], p->ev_im[k0])) k0 = i;
            for (int i = 0; i < n; i++) ex[i] = i == k0;
            int cpx;
            p->tf[TF_ZH] = pair_product(ws, p->ev_re, p->ev_im, ex, &cpx);
        }
    } else {
        double kap = p->x[2 * n];
        p->tf[TF_BT] = kap;
        if (n >= 3) {
            memcpy(ws->M, ws->A, sizeof(double) * (size_t)n * n);
            if (abk_lu_factor(n, ws->M, n, ws->ipiv) == 0) {
                int sg;
                double la;
                abk_lu_det(n, ws->M, n, ws->ipiv, &sg, &la);
                p->tf[TF_ZH] = sg * exp(la > 700 ? 700 : la) / kap;
            } else {
                p->tf[TF_ZH] = 0.0;
            }
        }
        if (kap > 0) {
            double om = sqrt(kap);
            rc = abk_lyapunov1(w, p->x, p->par, om, &p->l1);
            if (rc != ABK_OK) return rc;
            p->tf[TF_GH] = p->l1;
            if (ex && ws->on[TF_HH]) {
                /* exclude the pair +-i omega */
                int k1 = -1, k2 = -1;
                for (int i = 0; i < n; i++) {
                    double d = hypot(p->ev_re[i], fabs(p->ev_im[i]) - om);
                    if (p->ev_im[i] > 0 && (k1 < 0 || d < hypot(p->ev_re[k1], p->ev_im[k1] - om))) k1 = i;
                    if (p->ev_im[i] < 0 && (k2 < 0 || d < hypot(p->ev_re[k2], -p->ev_im[k2] - om))) k2 = i;
                }
                for (int i = 0; i < n; i++) ex[i] = i == k1 || i == k2;
                int cpx;
                p->tf[TF_HH] = pair_product(ws, p->ev_re, p->ev_im, ex, &cpx);
            }
            if (ws->np > 10 && ws->ip1 != 10 && ws->ip2 != 10) p->par[10] = 2.0 * M_PI / om;
        }
    }
    p->measure = measure_of(w, p->x);
    if (w->prob.user->pvls) {
        rc = abk_call_pvls_equilibrium(w, n, &ws->tzero, p->x, p->dir, p->measure, p->par);
        if (rc != ABK_OK) return rc;
        p->par[ws->ip1] = p->x[m];
        p->par[ws->ip2] = p->x[m - 1];
    }
    int nuz = 0;
    double uzv[4 * ABK_MAXLIST];
    abk_uz_eval(w, p->par, uzv, &nuz);
    for (int i = 0; i < ws->nuz && i < nuz; i++) p->uz[i] = uzv[i];
    return ABK_OK;
}

/* Re-centre the normalisation on the point's own v: the point still solves
 * the system, and the conditions stay well away from degenerate. */
static void renormalise(loc_ws *ws, const loc_pt *p)
{
    const int n = ws->n;
    const double *v = p->x + n;
    double vv = vdot(n, v, v);
    for (int i = 0; i < n; i++) ws->c1[i] = v[i] / vv;
    if (ws->kind == LOC_HOPF) {
        double *Av = ws->c2;
        for (int i = 0; i < n; i++) {
            double s = 0.0;
            for (int j = 0; j < n; j++) s += ws->A[i + (size_t)j * n] * v[j];
            Av[i] = s;
        }
        double c = vdot(n, Av, v) / vv;
        for (int i = 0; i < n; i++) Av[i] -= c * v[i];
    }
}

/* ---- events --------------------------------------------------------------------- */

static double fval(const loc_ws *ws, const loc_pt *p, int k)
{
    (void)ws;
    return k < TF_N ? p->tf[k] : p->uz[k - TF_N];
}

static int event_itp(const loc_ws *ws, int k)
{
    if (k >= TF_N) return -4 - 10 * ws->kind;
    if (ws->kind == LOC_FOLD) return k == TF_BT ? -21 : k == TF_CP ? -22 : -23;
    switch (k) {
    case TF_BT: return -31;
    case TF_GH: return -32;
    case TF_ZH: return -33;
    default: return 33;   /* HH: a Hopf point on the Hopf curve (AUTO has no code for it) */
    }
}

static int chord_point(abk_work *w, loc_ws *ws, const loc_pt *a, const loc_pt *b, double t,
                       const loc_pt *pa, double ta, const loc_pt *pb, double tb, loc_pt *out)
{
    const int N = ws->N;
    double *c = ws->sec;   /* scratch: the secant is rebuilt after every step */
    for (int j = 0; j < N; j++) c[j] = b->x[j] - a->x[j];
    double L = sqrt(fabs(wdot(ws, c, c)));
    if (!(L > 0)) return LOC_NOCONV;
    for (int j = 0; j < N; j++) c[j] /= L;
    double f = tb != ta ? (t - ta) / (tb - ta) : 0.0;
    for (int j = 0; j < N; j++) out->x[j] = pa->x[j] + f * (pb->x[j] - pa->x[j]);
    memcpy(out->par, a->par, sizeof(double) * ws->np);
    int nit = 0;
    double cc[4 * ABK_MAXLIST + 8];
    double *cd = N <= (int)(sizeof cc / sizeof cc[0]) ? cc : NULL;
    if (!cd) return LOC_NOCONV;
    memcpy(cd, c, sizeof(double) * N);
    int rc = newton(w, ws, out->x, a->par, a->x, cd, t * L, &nit);
    if (rc != ABK_OK) return rc;
    out->niter = nit;
    out->t = t;
    return eval(w, ws, out, a->dir, a);
}

/* the chord-bracket location of curve_tools.c, on this driver's points */
typedef struct { abk_work *w; loc_ws *ws; const loc_pt *a, *b; int k; } chord_ctx;

static int chord_solve(void *ctx, double t, const void *la, double ta, const void *lb, double tb,
                       void *lt)
{
    chord_ctx *c = ctx;
    return chord_point(c->w, c->ws, c->a, c->b, t, la, ta, lb, tb, lt);
}

static double chord_value(void *ctx, const void *p)
{
    chord_ctx *c = ctx;
    return fval(c->ws, p, c->k);
}

static void chord_copy(void *ctx, void *dst, const void *src)
{
    chord_ctx *c = ctx;
    pt_copy(c->ws, dst, src);
}

/* Locate the zero of test function k between a and b; *found = 1 on success. */
static int locate(abk_work *w, loc_ws *ws, const loc_pt *a, const loc_pt *b, int k, loc_pt *out,
                  int *found)
{
    chord_ctx c = {w, ws, a, b, k};
    abk_chord_locator L = {&c, chord_solve, chord_value, chord_copy, LOC_NOCONV,
                           &ws->la, &ws->lb, &ws->lt};
    return abk_curve_locate(&w->s, &L, a, b, out, found);
}

/* ---- emission --------------------------------------------------------------------- */

static int emit(abk_work *w, loc_ws *ws, const loc_pt *p, int itp, int new_branch, double ds)
{
    abk_point *q = &ws->out;
    ws->icp2[0] = w->s.icp[0];
    ws->icp2[1] = w->s.icp[1];
    ws->rldot2[0] = p->dir[ws->m];
    ws->rldot2[1] = p->dir[ws->m - 1];
    const abk_curve_out o = {itp, new_branch, ws->m, ws->np, 2, ws->n, p->niter, p->x, &ws->tzero,
                             p->par, ws->rldot2, p->dir, p->ev_re, p->ev_im, ws->icp2,
                             p->measure, ds};
    abk_curve_point(w, &o, q);
    q->fn_bt = p->tf[TF_BT];
    q->fn_cp = ws->kind == LOC_FOLD ? p->tf[TF_CP] : NAN;
    q->fn_zh = p->tf[TF_ZH];
    q->fn_hh = p->tf[TF_HH];
    q->l1 = p->l1;
    q->locus = ws->kind;
    return abk_emit(w, q);
}

/* ---- start ------------------------------------------------------------------------- */

/* Build the extended start x from the restart record: a point of an earlier
 * curve of the same kind (its extended state), or a one-parameter LP / HB. */
static int build_start(abk_work *w, loc_ws *ws, loc_pt *p)
{
    const abk_solution *st = w->start;
    const int n = ws->n, m = ws->m;
    memset(p->x, 0, sizeof(double) * ws->N);
    int np = st->npar < ws->np ? st->npar : ws->np;
    memcpy(p->par, st->par, sizeof(double) * (size_t)np);
    p->x[m] = p->par[ws->ip1];
    p->x[m - 1] = p->par[ws->ip2];
    if (st->ndim == m) {
        memcpy(p->x, st->u, sizeof(double) * (size_t)(m - 1));
        p->x[m - 1] = st->u[m - 1];
        p->par[ws->ip2] = p->x[m - 1];
        return ABK_OK;
    }
    if (st->ndim != n)
        return abk_fail(w, ABK_ERR_START,
                        "ISW = 2: the restart record (label %d) has %d values per point; expected NDIM = %d "
                        "(a one-parameter LP/HB) or %d (a point of a %s curve)",
                        st->lab, st->ndim, n, m, ws->kind == LOC_FOLD ? "fold" : "Hopf");
    memcpy(p->x, st->u, sizeof(double) * n);
    set_par(ws, p->x, p->par);
    int rc = jac_u(w, ws, p->x, ws->parw);
    if (rc != ABK_OK) return rc;
    double *v = p->x + n;
    if (ws->kind == LOC_FOLD) {
        /* v: the right singular vector of the smallest singular value of A */
        int lw = abk_svd_lwork(n, n);
        double *a = calloc((size_t)n * n * 2 + n + (lw > 1 ? lw : 1), sizeof(double));
        if (!a) return abk_fail(w, ABK_ERR_NOMEM, "out of memory");
        double *vt = a + (size_t)n * n, *sv = vt + (size_t)n * n, *wk = sv + n;
        memcpy(a, ws->A, sizeof(double) * (size_t)n * n);
        int info = abk_svd_right(n, n, a, n, sv, vt, wk, lw);
        for (int j = 0; j < n; j++) v[j] = vt[(n - 1) + (size_t)j * n];
        free(a);
        if (info != 0) return abk_fail(w, ABK_ERR_LAPACK, "SVD failed at the fold start");
    } else {
        /* kappa = omega^2 of the pair nearest the axis; v in the kernel of A^2 + kappa I */
        memcpy(ws->evA, ws->A, sizeof(double) * (size_t)n * n);
        abk_eig(n, ws->evA, n, p->ev_re, p->ev_im, ws->evwork, ws->evlwork);
        int k = -1;
        for (int i = 0; i < n; i++)
            if (p->ev_im[i] > 0 && (k < 0 || fabs(p->ev_re[i]) < fabs(p->ev_re[k]))) k = i;
        if (k < 0)
            return abk_fail(w, ABK_ERR_START,
                            "ISW = 2 from label %d: the Jacobian there has no complex pair, so it is not a "
                            "Hopf point", st->lab);
        double kap = p->ev_im[k] * p->ev_im[k];
        p->x[2 * n] = kap;
        int lw = abk_svd_lwork(n, n);
        double *a = calloc((size_t)n * n * 2 + n + (lw > 1 ? lw : 1), sizeof(double));
        if (!a) return abk_fail(w, ABK_ERR_NOMEM, "out of memory");
        double *vt = a + (size_t)n * n, *sv = vt + (size_t)n * n, *wk = sv + n;
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                double s = 0.0;
                for (int l = 0; l < n; l++) s += ws->A[i + (size_t)l * n] * ws->A[l + (size_t)j * n];
                a[i + (size_t)j * n] = s + (i == j ? kap : 0.0);
            }
        int info = abk_svd_right(n, n, a, n, sv, vt, wk, lw);
        for (int j = 0; j < n; j++) v[j] = vt[(n - 1) + (size_t)j * n];
        free(a);
        if (info != 0) return abk_fail(w, ABK_ERR_LAPACK, "SVD failed at the Hopf start");
    }
    double vn = sqrt(vdot(n, v, v));
    for (int j = 0; j < n; j++) v[j] /= vn;
    return ABK_OK;
}

/* ---- the run ------------------------------------------------------------------------- */

static int window_ok(const abk_work *w, const loc_ws *ws, const loc_pt *p)
{
    return abk_curve_in_window(&w->s, p->x[ws->m], p->measure);
}

/* Locate every event between cur and B and emit the genuine ones in order.
 * Returns 1 in *stop when a UZSTOP / STOP entry ends the run. */
static int analyse(abk_work *w, loc_ws *ws, double ds, int first, int *nemit, int *stop)
{
    const int nk = TF_N + ws->nuz;
    int kinds[TF_N + 2 * ABK_MAXLIST], nloc = 0, bt = 0;
    *nemit = 0;
    *stop = 0;
    for (int k = 0; k < nk; k++) {
        if (k < TF_N && !ws->on[k]) continue;
        if (first && k >= TF_N && abk_curve_start_zero(fval(ws, &ws->cur, k), fval(ws, &ws->B, k)))
            continue;
        if (!abk_curve_sign_change(fval(ws, &ws->cur, k), fval(ws, &ws->B, k))) continue;
        loc_pt *e = &ws->ev[nloc];
        int found = 0;
        int rc = locate(w, ws, &ws->cur, &ws->B, k, e, &found);
        if (rc != ABK_OK) return rc;
        if (!found) {
            abk_msg(w, 1, "Possible special point (%s) could not be located",
                    k >= TF_N ? "UZ" : (const char *[]){"BT", "CP", "ZH", "GH", "HH"}[k]);
            continue;
        }
        /* a sum lambda_i + lambda_j = 0 of two real eigenvalues is a neutral
         * saddle, not a bifurcation */
        if (k == TF_ZH && ws->kind == LOC_FOLD) {
            int ex[8 * ABK_MAXLIST], k0 = 0, cpx = 0;
            for (int i = 1; i < ws->n; i++)
                if (hypot(e->ev_re[i], e->ev_im[i]) < hypot(e->ev_re[k0], e->ev_im[k0])) k0 = i;
            for (int i = 0; i < ws->n; i++) ex[i] = i == k0;
            pair_product(ws, e->ev_re, e->ev_im, ex, &cpx);
            if (!cpx) continue;
        }
        if (k == TF_HH) {
            int cpx = 0, ex[8 * ABK_MAXLIST];
            double om = sqrt(fmax(e->x[2 * ws->n], 0.0));
            int k1 = -1, k2 = -1;
            for (int i = 0; i < ws->n; i++) {
                if (e->ev_im[i] > 0 && (k1 < 0 || fabs(e->ev_im[i] - om) < fabs(e->ev_im[k1] - om))) k1 = i;
                if (e->ev_im[i] < 0 && (k2 < 0 || fabs(-e->ev_im[i] - om) < fabs(-e->ev_im[k2] - om))) k2 = i;
            }
            for (int i = 0; i < ws->n; i++) ex[i] = i == k1 || i == k2;
            pair_product(ws, e->ev_re, e->ev_im, ex, &cpx);
            if (!cpx) continue;
        }
        /* l1 through a pole (omega -> 0 or a resonance) is not a GH point */
        if (k == TF_GH && !(fabs(e->l1) <= 1e-3 * (fabs(ws->cur.l1) + fabs(ws->B.l1)))) continue;
        if (k == TF_BT) bt = 1;
        kinds[nloc++] = k;
    }
    /* at a BT the eigenvalue nearest 0 changes identity: the fold curve's ZH
     * product jumps there */
    for (int i = 0; i < nloc && bt && ws->kind == LOC_FOLD; i++)
        if (kinds[i] == TF_ZH) kinds[i] = -1;
    double ts[TF_N + 2 * ABK_MAXLIST];
    for (int j = 0; j < nloc; j++) ts[j] = ws->ev[j].t;
    for (int best, k; (best = abk_curve_next_event(nloc, kinds, ts, &k)) >= 0;) {
        loc_pt *e = &ws->ev[best];
        if (!window_ok(w, ws, e)) continue;
        int rc = emit(w, ws, e, event_itp(ws, k), 0, ds);
        if (rc != ABK_OK) return rc;
        (*nemit)++;
        if ((*stop = abk_curve_stops_at(w, k - TF_N))) return ABK_OK;
    }
    return ABK_OK;
}

/* a step from cur with size ds into B: tangent predictor, corrector on the plane
 * normal to the tangent, then the evaluation (for abk_curve_step) */
typedef struct { abk_work *w; loc_ws *ws; loc_pt *cur, *B; } step_ctx;

static int try_step(void *ctx, double ds)
{
    step_ctx *c = ctx;
    loc_ws *ws = c->ws;
    loc_pt *cur = c->cur, *B = c->B;
    for (int j = 0; j < ws->N; j++) B->x[j] = cur->x[j] + ds * cur->dir[j];
    memcpy(B->par, cur->par, sizeof(double) * ws->np);
    int nit = 0;
    int rc = newton(c->w, ws, B->x, cur->par, cur->x, cur->dir, ds, &nit);
    if (rc != ABK_OK) return rc;
    B->niter = nit;
    return eval(c->w, ws, B, cur->dir, cur);
}

static int run(abk_work *w, loc_ws *ws)
{
    const abk_settings *s = &w->s;
    const int N = ws->N, m = ws->m;
    loc_pt *cur = &ws->cur, *B = &ws->B;
    int rc = build_start(w, ws, cur);
    if (rc != ABK_OK) return rc;
    /* normalisation from the start's v (for the Hopf c2 we need A there) */
    set_par(ws, cur->x, cur->par);
    rc = jac_u(w, ws, cur->x, ws->parw);
    if (rc != ABK_OK) return rc;
    renormalise(ws, cur);
    /* correct with PAR(ICP(1)) fixed, then with PAR(ICP(2)) fixed */
    int nit = 0;
    memcpy(ws->rp, cur->x, sizeof(double) * N);
    for (int tryp = 0; tryp < 2; tryp++) {
        double *d = ws->sec;
        memset(d, 0, sizeof(double) * N);
        d[tryp == 0 ? m : m - 1] = 1.0 / ws->wt[tryp == 0 ? m : m - 1];
        double *x0 = ws->M;   /* scratch copy of the uncorrected start */
        memcpy(x0, cur->x, sizeof(double) * N);
        rc = newton(w, ws, cur->x, cur->par, x0, d, 0.0, &nit);
        if (rc < 0) return rc;
        if (rc == ABK_OK) break;
        memcpy(cur->x, x0, sizeof(double) * N);
    }
    if (rc != ABK_OK)
        return abk_fail(w, ABK_ERR_START,
                        "ISW = 2: the extended %s system does not converge at the start (label %d); is it "
                        "a %s point?", ws->kind == LOC_FOLD ? "fold" : "Hopf", w->start->lab,
                        ws->kind == LOC_FOLD ? "fold" : "Hopf");
    cur->par[ws->ip1] = cur->x[m];
    cur->par[ws->ip2] = cur->x[m - 1];
    /* first direction: the null vector of dR/dx, PAR(ICP(1)) increasing */
    rc = jacobian(w, ws, cur->x, cur->par);
    if (rc != ABK_OK) return rc;
    rc = abk_curve_null_direction(w, m, N, ws->J, m, B->dir);   /* B is free until the first step */
    if (rc != ABK_OK) return rc;
    rc = eval(w, ws, cur, B->dir, NULL);
    if (rc != ABK_OK) return rc;
    rc = jac_u(w, ws, cur->x, cur->par);
    if (rc != ABK_OK) return rc;
    renormalise(ws, cur);

    w->ntot = 0;
    w->nbranches++;
    w->info.nbranches = w->nbranches;
    double ds = abk_clamp_ds(s, s->ds);
    rc = emit(w, ws, cur, 0, 1, ds);
    if (rc != ABK_OK || w->stop_requested) return rc;
    const int ep = 9 + 10 * ws->kind, mx = -9 - 10 * ws->kind, rg = 4 + 10 * ws->kind;
    for (long step = 0; step < LOC_SAFETY; step++) {
        step_ctx sc = {w, ws, cur, B};
        rc = abk_curve_step(w, &ds, try_step, &sc);
        if (rc < 0) return rc;
        if (rc == 0) return emit(w, ws, cur, mx, 0, ds);
        double ds_next = s->iads > 0 ? abk_adapt_ds(s, ds, B->niter) : ds;
        int nemit = 0, stop = 0;
        rc = analyse(w, ws, ds, step == 0, &nemit, &stop);
        if (rc != ABK_OK || stop) return rc;
        if (!window_ok(w, ws, B)) return emit(w, ws, B, ep, 0, ds_next);
        int itp = 0;
        if (s->nmx > 0 && w->ntot + 1 >= s->nmx)
            itp = ep;
        else if (s->npr > 0 && (w->ntot + 1) % s->npr == 0)
            itp = rg;
        rc = emit(w, ws, B, itp, 0, ds_next);
        if (rc != ABK_OK) return rc;
        pt_copy(ws, cur, B);
        rc = jac_u(w, ws, cur->x, cur->par);
        if (rc != ABK_OK) return rc;
        renormalise(ws, cur);
        ds = ds_next;
        if (itp == ep || w->stop_requested) return ABK_OK;
    }
    return ABK_OK;
}

int abk_loci_solve(abk_work *w)
{
    const abk_settings *s = &w->s;
    if (!w->start)
        return abk_fail(w, ABK_ERR_SETTINGS,
                        "ISW = 2 needs a restart point (IRS = the label of an LP or HB point)");
    if (s->nicp < 2)
        return abk_fail(w, ABK_ERR_SETTINGS, "ISW = 2 needs two continuation parameters in ICP (got %d)",
                        s->nicp);
    if (s->icp[0] == s->icp[1])
        return abk_fail(w, ABK_ERR_SETTINGS, "ISW = 2: ICP lists PAR(%d) twice", s->icp[0]);
    int base = s->start_type % 10, tens = abs(s->start_type) / 10;
    /* a BP, or a point of a BP curve (types 11..19, -14, -19): cont_bploci.c */
    if (base == ABK_TY_BP || tens == 1 || s->isw == 3) return abk_bploci_solve(w);
    int kind = 0;
    if (base == ABK_TY_LP || (s->start_type < 0 && tens == 2) || s->start_type == 29 || s->start_type == -29)
        kind = LOC_FOLD;
    else if (base == ABK_TY_HB || (s->start_type < 0 && tens == 3) || s->start_type == 39 ||
             s->start_type == -39)
        kind = LOC_HOPF;
    /* a plain point of an earlier curve: its extended state tells the kind */
    if (!kind && w->start->ndim == 2 * s->ndim + 1) kind = LOC_FOLD;
    if (!kind && w->start->ndim == 2 * s->ndim + 2) kind = LOC_HOPF;
    if (!kind)
        return abk_fail(w, ABK_ERR_START,
                        "ISW = 2 with IPS = %d starts from an LP (fold curve), HB (Hopf curve) or BP "
                        "(branch-point curve) label, or a point of such a curve; label %d has type %d",
                        s->ips, w->start->lab, s->start_type);
    loc_ws *ws = ws_alloc(w, kind);
    if (!ws) return abk_fail(w, ABK_ERR_NOMEM, "out of memory for the locus workspace");
    int rc = run(w, ws);
    ws_free(ws);
    if (rc < 0) return rc;
    if (w->info.message[0] == 0)
        snprintf(w->info.message, sizeof w->info.message, "%s",
                 w->any_mx ? "MX: no convergence at DSMIN" : w->stop_requested ? "stopped" : "normal end");
    return w->any_mx ? ABK_MX : ABK_OK;
}
