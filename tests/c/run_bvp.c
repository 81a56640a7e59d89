/*
 * run_bvp.c -- known-answer harness for the periodic-orbit (IPS = 2) part of
 * the bundled kernel.  Linked with every csrc C file and ONE user file:
 *
 *   hopf_nf.c : run_bvp selftest | hopf | bp | pd | tr | errors | bench
 *   ab.c      : run_bvp ab [NTST]          (c.ab.2 from the HB of s.ab.1)
 *   lor.c     : run_bvp lor                (c.lor.2 from the HB of s.lor.1)
 *
 * Truths: analytic orbits and multipliers (hopf_nf.c), dense LAPACK solves
 * and synthetic matrix products (selftest), AUTO-07p's published labelled
 * points (ab, lor; AUTO_FORMATS.md "Known answers").  Exit status 0 iff all
 * checks pass.  tests/c/run_bvp.sh builds and runs everything.
 */
#define _GNU_SOURCE
#include "abk.h"
#include "collocation.h"
#include "condense.h"
#include "floquet.h"
#include "mesh.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

extern const user_function_list user;   /* defined by the user file */

/* the reference dense solver (LAPACK) */
void dgetrf_(const int *m, const int *n, double *a, const int *lda, int *ipiv, int *info);
void dgetrs_(const char *tr, const int *n, const int *nrhs, const double *a, const int *lda,
             const int *ipiv, double *b, const int *ldb, int *info, size_t ltr);

static int g_fail = 0;

static void check(int ok, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void check(int ok, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    printf("%s ", ok ? "PASS" : "FAIL");
    vprintf(fmt, ap);
    printf("\n");
    va_end(ap);
    if (!ok) g_fail = 1;
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* ------------------------------------------------------------ s. reader */

typedef struct {
    int ibr, ntot, itp, lab, nfpr, ntpl, nar, ntst, ncol, npar, ndim;
    double *t, *u, *udot, *rldot, *par;
    int *icp;
} srec;

static void srec_free(srec *r)
{
    free(r->t); free(r->u); free(r->udot); free(r->rldot); free(r->par); free(r->icp);
}

/* Read the record with label lab from an AUTO s. file; 0 on success. */
static int read_s(const char *path, int lab, srec *out)
{
    FILE *fp = fopen(path, "r");
    if (!fp) { printf("cannot open %s\n", path); return -1; }
    char *line = NULL;
    size_t cap = 0;
    int rc = -1;
    while (getline(&line, &cap, fp) > 0) {
        int h[16], k = 0;
        char *p = line, *e;
        while (k < 16) {
            long v = strtol(p, &e, 10);
            if (e == p) break;
            h[k++] = (int)v;
            p = e;
        }
        if (k < 12) continue;
        const int ntpl = h[6], nar = h[7], nrow = h[8], ntst = h[9], ncol = h[10], npar = h[11];
        double *vals = malloc(sizeof(double) * (size_t)(nrow * 8 + 8));
        int nv = 0;
        for (int r = 0; r < nrow && getline(&line, &cap, fp) > 0; r++) {
            p = line;
            for (;;) {
                double v = strtod(p, &e);
                if (e == p) break;
                vals[nv++] = v;
                p = e;
            }
        }
        if (h[3] != lab) { free(vals); continue; }
        memset(out, 0, sizeof *out);
        out->ibr = h[0]; out->ntot = h[1]; out->itp = h[2]; out->lab = h[3]; out->nfpr = h[4];
        out->ntpl = ntpl; out->nar = nar; out->ntst = ntst; out->ncol = ncol; out->npar = npar;
        out->ndim = nar - 1;
        const int nd = nar - 1;
        out->t = malloc(sizeof(double) * ntpl);
        out->u = malloc(sizeof(double) * ntpl * nd);
        out->par = malloc(sizeof(double) * npar);
        int q = 0;
        for (int j = 0; j < ntpl; j++) {
            out->t[j] = vals[q++];
            for (int c = 0; c < nd; c++) out->u[j * nd + c] = vals[q++];
        }
        const int nfpr = h[4];
        const int with_dir = nv == ntpl * nar + npar + 2 * nfpr + ntpl * nd;
        if (with_dir) {
            out->icp = malloc(sizeof(int) * nfpr);
            out->rldot = malloc(sizeof(double) * nfpr);
            out->udot = malloc(sizeof(double) * ntpl * nd);
            for (int i = 0; i < nfpr; i++) out->icp[i] = (int)vals[q++];
            for (int i = 0; i < nfpr; i++) out->rldot[i] = vals[q++];
            for (int i = 0; i < ntpl * nd; i++) out->udot[i] = vals[q++];
        } else {
            out->nfpr = 0;
        }
        for (int i = 0; i < npar; i++) out->par[i] = vals[q++];
        free(vals);
        rc = 0;
        break;
    }
    free(line);
    fclose(fp);
    if (rc) printf("label %d not found in %s\n", lab, path);
    return rc;
}

static abk_solution srec_solution(const srec *r)
{
    abk_solution s;
    memset(&s, 0, sizeof s);
    s.itp = r->itp; s.ibr = r->ibr; s.lab = r->lab;
    s.ntst = r->ntst; s.ncol = r->ncol; s.ntpl = r->ntpl; s.ndim = r->ndim;
    s.t = r->t; s.u = r->u; s.npar = r->npar; s.par = r->par;
    s.nfpr = r->nfpr; s.icp = r->icp; s.rldot = r->rldot; s.udot = r->udot;
    return s;
}

/* ------------------------------------------------------------ running */

#define MAXKEEP 8
typedef struct {
    int npts, nlab, ndim;
    int verbose;
    /* per-point checks */
    void (*each)(void *ctx, const abk_point *p);
    void *each_ctx;
    /* labelled points */
    int lab_itp[256], lab_ntot[256];
    double lab_p1[256], lab_T[256], lab_meas[256];
    int nlabs;
    int stable_count, unstable_count, unknown_count;
    double last_p1, last_T, max_T;
    /* a kept copy of the first point of type keep_type (full solution) */
    int keep_type;
    srec keep;
    int have_keep;
    int pd_count, tr_count, bp_count, lp_count, uz_count;
    int max_niter;
    double min_abs_dsnext;
} collect;

static int on_point(void *ctx, const abk_point *p)
{
    collect *c = ctx;
    c->npts++;
    if (p->stable == 1) c->stable_count++;
    else if (p->stable == 0) c->unstable_count++;
    else c->unknown_count++;
    c->last_p1 = p->par[p->icp[0] - 1];
    c->last_T = p->par[10];
    if (p->par[10] > c->max_T) c->max_T = p->par[10];
    const int base = p->itp % 10;
    if (base == 5) c->lp_count++;
    if (base == 6) c->bp_count++;
    if (base == 7) c->pd_count++;
    if (base == 8) c->tr_count++;
    if (base == -4) c->uz_count++;
    if (p->niter > c->max_niter) c->max_niter = p->niter;
    if (p->lab > 0 && c->nlabs < 256) {
        c->lab_itp[c->nlabs] = p->itp;
        c->lab_ntot[c->nlabs] = p->ntot;
        c->lab_p1[c->nlabs] = p->par[p->icp[0] - 1];
        c->lab_T[c->nlabs] = p->par[10];
        c->lab_meas[c->nlabs] = p->measure;
        c->nlabs++;
        if (c->verbose)
            printf("   BR %3d PT %5d TY %3d LAB %3d  PAR(%d) %.10e  L2 %.6e  PERIOD %.8e  %s\n", p->ibr,
                   p->ntot, p->itp, p->lab, p->icp[0], p->par[p->icp[0] - 1], p->measure, p->par[10],
                   p->stable == 1 ? "S" : p->stable == 0 ? "U" : "-");
    }
    if (c->keep_type && !c->have_keep && p->itp % 10 == c->keep_type) {
        srec *k = &c->keep;
        memset(k, 0, sizeof *k);
        k->ibr = p->ibr; k->ntot = p->ntot; k->itp = p->itp; k->lab = p->lab;
        k->ntpl = p->ntpl; k->ndim = p->ndim; k->nar = p->ndim + 1;
        k->ntst = p->ntst; k->ncol = p->ncol; k->npar = p->npar; k->nfpr = p->nfpr;
        k->t = malloc(sizeof(double) * p->ntpl);
        k->u = malloc(sizeof(double) * p->ntpl * p->ndim);
        k->udot = malloc(sizeof(double) * p->ntpl * p->ndim);
        k->par = malloc(sizeof(double) * p->npar);
        k->rldot = malloc(sizeof(double) * p->nfpr);
        k->icp = malloc(sizeof(int) * p->nfpr);
        memcpy(k->t, p->t, sizeof(double) * p->ntpl);
        memcpy(k->u, p->u, sizeof(double) * p->ntpl * p->ndim);
        memcpy(k->udot, p->udot, sizeof(double) * p->ntpl * p->ndim);
        memcpy(k->par, p->par, sizeof(double) * p->npar);
        memcpy(k->rldot, p->rldot, sizeof(double) * p->nfpr);
        memcpy(k->icp, p->icp, sizeof(int) * p->nfpr);
        c->have_keep = 1;
    }
    if (c->each) c->each(c->each_ctx, p);
    if (getenv("BVP_TRACE") && p->nev > 1)
        printf("   pt %4d ty %3d p1 %.12f T %12.5f lp % .3e bp % .3e mu1 %.6f logmu2 % .4e nins %d it %d ds %.4g\n",
               p->ntot, p->itp, p->par[p->icp[0] - 1], p->par[10], p->fn_lp, p->fn_bp, p->ev_re[0],
               p->ev_logabs[1], p->nins, p->niter, p->ds_next);
    if (c->npts == 1 || fabs(p->ds_next) < c->min_abs_dsnext) c->min_abs_dsnext = fabs(p->ds_next);
    return 0;
}

static void on_msg(void *ctx, int level, int ibr, int ntot, const char *msg)
{
    collect *c = ctx;
    if (c->verbose > 1 || (c->verbose && level >= 2)) printf("   [%d %d] %s\n", ibr, ntot, msg);
}

static int solve(const abk_settings *s, const abk_solution *start, collect *c, double *secs,
                 abk_info *info_out)
{
    abk_problem prob = {&user};
    abk_callbacks cb = {.ctx = c, .point = on_point, .message = on_msg};
    abk_work *w = NULL;
    double t0 = now();
    int rc = abk_setup(&w, &prob, s, start, &cb);
    if (rc == ABK_OK) rc = abk_solve(w);
    if (secs) *secs = now() - t0;
    if (info_out && w) *info_out = *abk_get_info(w);
    if (rc != ABK_OK && rc != ABK_MX && c->verbose)
        printf("   status %d: %s\n", rc, w ? abk_get_info(w)->message : "");
    abk_cleanup(w);
    return rc;
}

static void periodic_settings(abk_settings *s, int ndim)
{
    abk_default_settings(s);
    s->ndim = ndim;
    s->ips = 2;
    s->ilp = 1;
    s->isp = 2;
    s->isw = 1;
    s->ntst = 20;
    s->ncol = 4;
    s->iad = 3;
    s->nicp = 2;
    s->icp[0] = 1;
    s->icp[1] = 11;
    s->nthl = 1;
    s->thl[0].index = 11;
    s->thl[0].value = 0.0;
    s->npar = 12;
    s->itmx = 8;
    s->itnw = 5;
    s->nwtn = 3;
    s->jac = 0;
    s->epsl = 1e-7;
    s->epsu = 1e-7;
    s->epss = 1e-5;
    s->iads = 1;
}

/* ------------------------------------------------------------ selftest */

static double rnd(void) { return 2.0 * rand() / RAND_MAX - 1.0; }

static void selftest_condense(int n, int m, int N, int np)
{
    abk_bsys *S = abk_bsys_new(n, m, N, np);
    const int nx = S->nx, nr = S->nr, nc = S->nc;
    double *D = calloc((size_t)nx * nx, sizeof(double)), *b = calloc(nx, sizeof(double));
    double *x = calloc(nx, sizeof(double)), *xb = calloc(nx, sizeof(double));
    int *ip = calloc(nx, sizeof(int));
    for (int j = 0; j < N; j++)
        for (int c = 0; c < nc; c++)
            for (int r = 0; r < nr; r++) {
                double v = rnd();
                if (c >= n && c < n * m && r / n == (c - n) / n) v += 3.0;
                S->blk[(size_t)j * nr * nc + (size_t)c * nr + r] = v;
                const int col = c < n * (m + 1) ? j * m * n + c : S->ntpl * n + c - n * (m + 1);
                D[j * nr + r + (size_t)col * nx] = v;
            }
    for (int r = 0; r < n; r++)
        for (int c = 0; c < n; c++) {
            S->bca[r + c * n] = D[N * nr + r + (size_t)c * nx] = rnd();
            S->bcb[r + c * n] = D[N * nr + r + (size_t)(N * m * n + c) * nx] = rnd();
        }
    for (int r = 0; r < n; r++)
        for (int c = 0; c < np; c++) S->bcp[r + c * n] = D[N * nr + r + (size_t)(S->ntpl * n + c) * nx] = rnd();
    for (int q = 0; q < np; q++)
        for (int c = 0; c < nx; c++) S->brd[(size_t)q * nx + c] = D[N * nr + n + q + (size_t)c * nx] = rnd();
    for (int i = 0; i < nx; i++) xb[i] = b[i] = rnd();
    int f = abk_bsys_factor(S, 1);
    abk_bsys_solve(S, b, b + N * nr, b + N * nr + n, x);
    int info = 0, one = 1;
    dgetrf_(&nx, &nx, D, &nx, ip, &info);
    dgetrs_("N", &nx, &one, D, &nx, ip, xb, &nx, &info, 1);   /* LAPACK as the reference */
    double lg = 0.0, err = 0.0, xn = 0.0;
    for (int i = 0; i < nx; i++) {
        lg += log(fabs(D[i + (size_t)i * nx]));
        err = fmax(err, fabs(x[i] - xb[i]));
        xn = fmax(xn, fabs(xb[i]));
    }
    check(f == 0 && err <= 1e-11 * (1 + xn) && fabs(lg - S->det_log) <= 1e-9 * (1 + fabs(lg)),
          "condense n=%d m=%d N=%d np=%d: |x - x_dense| = %.2e, log|det| %.10f vs dense %.10f", n, m, N,
          np, err, S->det_log, lg);
    abk_bsys_free(S);
    free(D); free(b); free(x); free(xb); free(ip);
}

typedef struct { int n, N; double *S, *Si, *D; } prodctx;
static void mm(int n, const double *A, const double *B, double *C)
{
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = 0;
            for (int k = 0; k < n; k++) s += A[i + k * n] * B[k + j * n];
            C[i + j * n] = s;
        }
}
static int prod_apply(void *c_, int j, const double *Q, double *Y)
{
    prodctx *c = c_;
    const int n = c->n;
    double T1[64], T2[64];
    mm(n, c->Si + j * n * n, Q, T1);
    mm(n, c->D + j * n * n, T1, T2);
    mm(n, c->S + ((j + 1) % c->N) * n * n, T2, Y);
    return 0;
}

/* Phi_j = S_j+1 D_j S_j^-1 (S_N = S_0): the product's eigenvalues are the
 * products of the D_j blocks.  D_j = diag(e^a, e^b) + rotation block r R(th). */
static void selftest_floquet(int N, double a, double b, double lr, double th)
{
    const int n = 4;
    prodctx c = {n, N, calloc(16 * N, 8), calloc(16 * N, 8), calloc(16 * N, 8)};
    for (int j = 0; j < N; j++) {
        double *S = c.S + 16 * j, *Si = c.Si + 16 * j, *D = c.D + 16 * j;
        for (int k = 0; k < 16; k++) S[k] = 0.3 * rnd();
        for (int k = 0; k < 4; k++) S[k + 4 * k] += 1.0;
        int ip[4], info, lw = 64;
        double wk[64];
        memcpy(Si, S, sizeof(double) * 16);
        dgetrf_(&n, &n, Si, &n, ip, &info);
        extern void dgetri_(const int *, double *, const int *, const int *, double *, const int *, int *);
        dgetri_(&n, Si, &n, ip, wk, &lw, &info);
        D[0] = exp(a);
        D[5] = exp(b);
        const double r = exp(lr);
        D[10] = r * cos(th); D[11] = r * sin(th); D[14] = -r * sin(th); D[15] = r * cos(th);
    }
    abk_floquet_ws *ws = abk_floquet_new(n, N);
    double re[4], im[4], lg[4];
    int rc = abk_floquet_product(ws, N, prod_apply, &c, re, im, lg);
    /* expected: logs N a, N b, N lr (pair), angle N th */
    double want[3] = {N * a, N * b, N * lr};
    double err = 0.0;
    for (int e = 0; e < 3; e++) {
        double best = INFINITY;
        for (int k = 0; k < 4; k++) best = fmin(best, fabs(lg[k] - want[e]));
        err = fmax(err, best / (1.0 + fabs(want[e])));
    }
    int finite = 1;
    for (int k = 0; k < 4; k++) finite &= isfinite(lg[k]);
    double angle_err = INFINITY;
    const double wa = remainder(N * th, 2 * M_PI);
    for (int k = 0; k < 4; k++)
        if (fabs(im[k]) > 0 && isfinite(im[k]) && isfinite(re[k]))
            angle_err = fmin(angle_err, fabs(fabs(atan2(im[k], re[k])) - fabs(wa)));
    check(rc == 0 && finite && err < 1e-10 && (fabs(N * lr) > 700 || angle_err < 1e-8),
          "floquet product N=%d: logs (%.6g, %.6g, %.6g) relative error %.2e, pair angle error %.1e", N,
          want[0], want[1], want[2], err, angle_err);
    abk_floquet_free(ws);
    free(c.S); free(c.Si); free(c.D);
}

static void selftest(void)
{
    srand(7);
    selftest_condense(2, 4, 20, 2);
    selftest_condense(3, 3, 7, 2);
    selftest_condense(1, 2, 1, 1);
    selftest_condense(4, 7, 13, 0);
    selftest_condense(5, 2, 3, 3);
    selftest_floquet(400, 5.0, -3.0, 1e-4, 0.3);          /* e^2000, e^-1200, pair on the circle */
    selftest_floquet(1047, 1.9, -0.002, -1e-6, 0.3);      /* ABHV-like: e^(1.9*1047) */
    selftest_floquet(20, 0.001, -0.0005, 0.0, 0.3);       /* all near the unit circle */
    selftest_floquet(100, 0.02, 0.0199, -0.5, 1.0);       /* two close real ones */
    /* Gauss-Legendre and the interval quadrature */
    for (int m = 2; m <= 7; m++) {
        abk_colloc c;
        abk_colloc_init(&c, m);
        double sw = 0.0, sq = 0.0, mom = 0.0;
        for (int i = 0; i < m; i++) {
            sw += c.gw[i];
            mom += c.gw[i] * pow(c.z[i], 2 * m - 1);
        }
        for (int k = 0; k <= m; k++) sq += c.wq[k];
        check(fabs(sw - 1) < 1e-14 && fabs(sq - 1) < 1e-14 && fabs(mom - 1.0 / (2 * m)) < 1e-14,
              "Gauss-Legendre NCOL=%d: weights sum %.16f, exact for degree %d", m, sw, 2 * m - 1);
    }
    /* mesh interpolation reproduces polynomials of degree NCOL exactly */
    {
        const int N = 7, m = 3, N2 = 11, m2 = 5;
        double tm[8], tm2[12], t[22], u[22], out[56], tb[56];
        for (int j = 0; j <= N; j++) tm[j] = pow((double)j / N, 1.3);
        for (int j = 0; j <= N2; j++) tm2[j] = (double)j / N2;
        abk_mesh_tpoints(N, m, tm, t);
        for (int q = 0; q <= N * m; q++) u[q] = 1 + t[q] - 2 * t[q] * t[q] + 0.5 * pow(t[q], 3);
        abk_mesh_interp(1, N, m, tm, u, N2, m2, tm2, out, tb);
        double err = 0.0;
        for (int q = 0; q <= N2 * m2; q++)
            err = fmax(err, fabs(out[q] - (1 + tb[q] - 2 * tb[q] * tb[q] + 0.5 * pow(tb[q], 3))));
        check(err < 1e-13, "mesh interpolation of a cubic between meshes: error %.2e", err);
    }
}

/* ------------------------------------------------------------ Hopf NF */

typedef struct {
    double max_r_err, max_T_err, max_mu_err, max_ev_imag;
    int n_checked, unstable;
} hopf_chk;

static void hopf_each(void *ctx, const abk_point *p)
{
    hopf_chk *h = ctx;
    const double mu = p->par[0];
    if (p->ntot == 1 || mu <= 0) return;   /* the HB itself */
    const double r = sqrt(mu);
    for (int q = 0; q < p->ntpl; q++) {
        const double x = p->u[q * 2], y = p->u[q * 2 + 1];
        h->max_r_err = fmax(h->max_r_err, fabs(sqrt(x * x + y * y) - r));
    }
    h->max_T_err = fmax(h->max_T_err, fabs(p->par[10] - 2 * M_PI));
    if (p->nev == 2) {
        const double want = exp(-4 * M_PI * mu);
        h->max_mu_err = fmax(h->max_mu_err, fabs(p->ev_re[1] - want));
        h->max_ev_imag = fmax(h->max_ev_imag, fabs(p->ev_im[1]) + fabs(p->ev_re[0] - 1.0));
    }
    if (p->stable == 0) h->unstable++;
    h->n_checked++;
}

static abk_solution hopf_hb_record(double *u, double *par, double *t)
{
    memset(par, 0, sizeof(double) * 36);
    u[0] = u[1] = 0.0;
    par[10] = 2 * M_PI;
    t[0] = 0.0;
    abk_solution s;
    memset(&s, 0, sizeof s);
    s.itp = 3; s.ibr = 1; s.lab = 1; s.ntpl = 1; s.ndim = 2;
    s.t = t; s.u = u; s.npar = 36; s.par = par;
    return s;
}

static void hopf_settings(abk_settings *s)
{
    periodic_settings(s, 2);
    s->nmx = 40;
    s->rl0 = -1.0;
    s->rl1 = 0.8;
    s->ds = 0.01;
    s->dsmin = 1e-4;
    s->dsmax = 0.05;
    s->epsl = 1e-9;
    s->epsu = 1e-9;
    s->npr = 10;
}

static void run_hopf(void)
{
    double u[2], par[36], t[1];
    abk_solution hb = hopf_hb_record(u, par, t);
    for (int jac = 0; jac <= 1; jac++) {
        abk_settings s;
        hopf_settings(&s);
        s.jac = jac;
        collect c;
        memset(&c, 0, sizeof c);
        hopf_chk h;
        memset(&h, 0, sizeof h);
        c.each = hopf_each;
        c.each_ctx = &h;
        c.keep_type = 4;   /* keep the first RG point for the restart test */
        double secs = 0;
        int rc = solve(&s, &hb, &c, &secs, NULL);
        check(rc == ABK_OK && c.npts == 40 && h.n_checked == c.npts - 1,
              "hopf NF from HB (JAC=%d): status %d, %d points (%d checked), last mu = %.4f (%.3f s)", jac, rc,
              c.npts, h.n_checked, c.last_p1, secs);
        check(h.max_r_err < 1e-8, "hopf NF (JAC=%d): max |radius - sqrt(mu)| over all mesh points = %.2e",
              jac, h.max_r_err);
        check(h.max_T_err < 1e-8, "hopf NF (JAC=%d): max |period - 2 pi| = %.2e", jac, h.max_T_err);
        check(h.max_mu_err < 1e-8 && h.max_ev_imag < 1e-8,
              "hopf NF (JAC=%d): max |mu_2 - exp(-4 pi mu)| = %.2e (|mu_1 - 1| + |Im mu_2| <= %.1e)", jac,
              h.max_mu_err, h.max_ev_imag);
        check(h.unstable == 0 && c.unknown_count == 1 && c.lp_count + c.bp_count + c.pd_count + c.tr_count == 0,
              "hopf NF (JAC=%d): all orbits stable, only the HB point without stability, no bifurcations",
              jac);
        if (jac == 1 && c.have_keep) {
            /* restart from a labelled periodic record on a different mesh */
            hopf_chk h2;
            memset(&h2, 0, sizeof h2);
            collect c2;
            memset(&c2, 0, sizeof c2);
            c2.each = hopf_each;
            c2.each_ctx = &h2;
            abk_settings s2;
            hopf_settings(&s2);
            s2.ntst = 31;
            s2.ncol = 3;
            s2.nmx = 10;
            s2.start_labelled = 0;
            abk_solution r = srec_solution(&c.keep);
            rc = solve(&s2, &r, &c2, NULL, NULL);
            check(rc == ABK_OK && c2.npts == 10 && h2.max_r_err < 1e-6 && h2.max_mu_err < 1e-7 &&
                      c2.unknown_count == 0,
                  "hopf NF restart from PT %d (NTST 20 NCOL 4 -> NTST 31 NCOL 3, stored direction): "
                  "status %d, radius err %.1e, multiplier err %.1e", c.keep.ntot, rc, h2.max_r_err,
                  h2.max_mu_err);
            /* the same without the stored direction, DS < 0 */
            r.nfpr = 0;
            memset(&c2, 0, sizeof c2);
            memset(&h2, 0, sizeof h2);
            c2.each = hopf_each;
            c2.each_ctx = &h2;
            s2.ds = -0.01;
            rc = solve(&s2, &r, &c2, NULL, NULL);
            check(rc == ABK_OK && c2.npts == 10 && c2.last_p1 < c.keep.par[0] && h2.max_r_err < 1e-6,
                  "hopf NF restart without direction, DS < 0: status %d, mu %.4f -> %.4f", rc,
                  c.keep.par[0], c2.last_p1);
        }
        if (c.have_keep) srec_free(&c.keep);
    }
    /* UZR: a user point at mu = 0.1, a stopping one at mu = 0.2 (negative
     * index); IPLT = 1: the measure is max x = sqrt(mu) */
    {
        abk_settings s;
        hopf_settings(&s);
        s.nuzr = 2;
        s.uzr[0].index = 1;
        s.uzr[0].value = 0.1;
        s.uzr[1].index = -1;
        s.uzr[1].value = 0.2;
        s.iplt = 1;
        s.npr = 0;
        s.start_labelled = 0;
        collect c;
        memset(&c, 0, sizeof c);
        c.verbose = 1;
        int rc = solve(&s, &hb, &c, NULL, NULL);
        const int ok = rc == ABK_OK && c.nlabs == 2 && c.lab_itp[0] == -4 && c.lab_itp[1] == -4 &&
                       fabs(c.lab_p1[0] - 0.1) < 1e-10 && fabs(c.lab_p1[1] - 0.2) < 1e-10 &&
                       fabs(c.lab_meas[0] - sqrt(0.1)) < 1e-8 && fabs(c.lab_meas[1] - sqrt(0.2)) < 1e-8 &&
                       c.last_p1 == c.lab_p1[1];
        check(ok, "hopf NF UZR {1: 0.1, -1: 0.2}: UZ at mu = %.12f and %.12f (stop), IPLT=1 measure "
              "%.10f / %.10f (sqrt: %.10f / %.10f)", c.nlabs > 0 ? c.lab_p1[0] : NAN,
              c.nlabs > 1 ? c.lab_p1[1] : NAN, c.nlabs > 0 ? c.lab_meas[0] : NAN,
              c.nlabs > 1 ? c.lab_meas[1] : NAN, sqrt(0.1), sqrt(0.2));
    }
    /* IRS = 0: stpnt on the mesh (radius 1/2 at mu = 1/4) */
    {
        abk_settings s;
        hopf_settings(&s);
        s.nmx = 15;
        s.ds = -0.01;
        collect c;
        memset(&c, 0, sizeof c);
        hopf_chk h;
        memset(&h, 0, sizeof h);
        c.each = hopf_each;
        c.each_ctx = &h;
        int rc = solve(&s, NULL, &c, NULL, NULL);
        check(rc == ABK_OK && c.npts == 15 && c.nlabs == 3 && c.lab_itp[0] == 9 && h.max_r_err < 1e-8 &&
                  c.last_p1 < 0.25,
              "hopf NF from stpnt (IRS=0): status %d, %d labels, first TY %d, mu -> %.4f, radius err %.1e", rc,
              c.nlabs, c.nlabs ? c.lab_itp[0] : -1, c.last_p1, h.max_r_err);
    }
}

/* ------------------------------------------------------------ errors */

static void run_errors(void)
{
    double u[2], par[36], t[1];
    abk_solution hb = hopf_hb_record(u, par, t);
    abk_settings s;
    collect c;
    abk_info info;
    /* func returns NaN beyond mu = 0.1 */
    hopf_settings(&s);
    par[1] = 0.1;
    memset(&c, 0, sizeof c);
    int rc = solve(&s, &hb, &c, NULL, &info);
    check(rc == ABK_ERR_NONFINITE && strstr(info.message, "non-finite") != NULL && c.last_p1 <= 0.1,
          "NaN from func: status %d (want %d), message \"%s\", last mu %.5f", rc, ABK_ERR_NONFINITE,
          info.message, c.last_p1);
    /* NaN right at the start */
    par[1] = 1e-12;
    par[0] = 0.5;
    memset(&c, 0, sizeof c);
    rc = solve(&s, &hb, &c, NULL, &info);
    check(rc == ABK_ERR_NONFINITE, "NaN at the start point: status %d, \"%s\"", rc, info.message);
    par[0] = 0.0;
    par[1] = 0.0;
    /* an equilibrium that is not a Hopf point (real eigenvalues) */
    u[0] = 0.0;
    par[0] = 0.0;
    {
        abk_settings s2;
        periodic_settings(&s2, 4);
        double u4[4] = {1, 0, 0, 0}, p4[36] = {0};
        abk_solution e = hb;
        e.ndim = 4;
        e.u = u4;
        e.par = p4;
        e.itp = 2;
        memset(&c, 0, sizeof c);
        rc = solve(&s2, &e, &c, NULL, &info);
        check(rc == ABK_ERR_START, "IPS=2 from a non-HB equilibrium record: status %d, \"%s\"", rc,
              info.message);
    }
    /* a periodic record that is no solution at all: the correction must fail cleanly */
    {
        const int N = 20, m = 4, ntpl = N * m + 1;
        double tt[81], uu[162], pp[36] = {0};
        for (int q = 0; q < ntpl; q++) {
            tt[q] = (double)q / (ntpl - 1);
            uu[2 * q] = 3.0 + sin(2 * M_PI * tt[q]);      /* far from any orbit */
            uu[2 * q + 1] = 2.0 * cos(6 * M_PI * tt[q]);
        }
        pp[0] = 0.2;
        pp[10] = 0.5;
        abk_solution r;
        memset(&r, 0, sizeof r);
        r.itp = 4; r.lab = 3; r.ntst = N; r.ncol = m; r.ntpl = ntpl; r.ndim = 2;
        r.t = tt; r.u = uu; r.npar = 36; r.par = pp;
        hopf_settings(&s);
        s.itnw = 3;
        memset(&c, 0, sizeof c);
        rc = solve(&s, &r, &c, NULL, &info);
        check(rc == ABK_ERR_START && c.npts == 0, "garbage periodic record: status %d, \"%s\"", rc,
              info.message);
    }
    /* bad settings */
    hopf_settings(&s);
    s.ncol = 9;
    memset(&c, 0, sizeof c);
    rc = solve(&s, &hb, &c, NULL, &info);
    check(rc == ABK_ERR_SETTINGS, "NCOL = 9: status %d, \"%s\"", rc, info.message);
    hopf_settings(&s);
    s.isw = 2;
    memset(&c, 0, sizeof c);
    rc = solve(&s, &hb, &c, NULL, &info);
    /* loci of cycles (ISW = 2) start at an LP / PD / TR / BP of cycles: a Hopf record is refused
     * with a message saying what is needed */
    check(rc == ABK_ERR_START && strstr(info.message, "LP, PD, TR or BP") != NULL,
          "ISW = 2 from a Hopf record: status %d, \"%s\"", rc, info.message);
    /* MX: a tiny ITNW makes every step fail -> MX with the points so far */
    hopf_settings(&s);
    s.itnw = 1;
    s.nwtn = 1;
    memset(&c, 0, sizeof c);
    rc = solve(&s, &hb, &c, NULL, &info);
    check(rc == ABK_MX && c.npts == 2 && c.lab_itp[c.nlabs - 1] == -9,
          "ITNW = 1 (no step can converge): status %d (MX = 1), %d points, last TY %d", rc, c.npts,
          c.nlabs ? c.lab_itp[c.nlabs - 1] : 0);
}

/* ------------------------------------------------------------ PD, TR */

typedef struct {
    double max_amp_err, max_T_err;
    int n;
} pd_chk;

static void pd2_each(void *ctx, const abk_point *p)
{
    pd_chk *h = ctx;
    const double lam = p->par[0];
    if (p->ntot == 1) return;
    for (int q = 0; q < p->ntpl; q++) {
        const double a = p->u[q * 4 + 2], b = p->u[q * 4 + 3];
        h->max_amp_err = fmax(h->max_amp_err, fabs(a * a + b * b - lam));
    }
    h->max_T_err = fmax(h->max_T_err, fabs(p->par[10] - 4 * M_PI));
    h->n++;
}

/* The BP / PD / TR models (NDIM 3 / 4 / 5) share one run: lambda = PAR(1) from
 * -0.5 through the bifurcation at 0, NMX steps.  Returns the status; *lab_p1
 * is PAR(1) at the last label of type ty (NAN if none); *s keeps the settings. */
static int run_cycle_model(abk_settings *s, int ndim, int nmx, collect *c, int ty, double *lab_p1)
{
    periodic_settings(s, ndim);
    s->nmx = nmx;
    s->ds = 0.05;
    s->dsmax = 0.1;
    s->dsmin = 1e-4;
    s->rl1 = 1.0;
    s->epss = 1e-7;
    s->npr = 0;
    c->verbose = 1;
    int rc = solve(s, NULL, c, NULL, NULL);
    *lab_p1 = NAN;
    for (int i = 0; i < c->nlabs; i++)
        if (c->lab_itp[i] == ty) *lab_p1 = c->lab_p1[i];
    return rc;
}

static void run_pd(void)
{
    collect c;
    memset(&c, 0, sizeof c);
    c.keep_type = 7;
    abk_settings s;
    double lpd;
    int rc = run_cycle_model(&s, 4, 30, &c, 7, &lpd);
    check(rc == ABK_OK && c.pd_count == 1 && fabs(lpd) < 1e-6 && c.bp_count == 0 && c.lp_count == 0 &&
              c.tr_count == 0,
          "PD model: one PD at lambda = %.3e (exact 0), no other bifurcation; status %d", lpd, rc);
    check(c.stable_count > 0 && c.unstable_count > 0,
          "PD model: stable before, unstable after (%d stable, %d unstable points)", c.stable_count,
          c.unstable_count);
    /* STOP = ['PD1']: the run ends at the first PD */
    {
        abk_settings s3 = s;
        s3.nstop = 1;
        s3.stop[0].type = 7;
        s3.stop[0].count = 1;
        collect c3;
        memset(&c3, 0, sizeof c3);
        rc = solve(&s3, NULL, &c3, NULL, NULL);
        check(rc == ABK_OK && c3.nlabs == 2 && c3.lab_itp[1] == 7 && c3.npts == c3.lab_ntot[1],
              "STOP = PD1: the run ends at the PD (PT %d, %d points)", c3.nlabs > 1 ? c3.lab_ntot[1] : -1,
              c3.npts);
    }
    if (!c.have_keep) return;
    /* plain restart (ISW = 1) at the PD record: the PD is not found again */
    {
        abk_settings s4 = s;
        s4.nmx = 6;
        s4.start_labelled = 0;
        s4.start_type = 7;
        collect c4;
        memset(&c4, 0, sizeof c4);
        abk_solution r4 = srec_solution(&c.keep);
        rc = solve(&s4, &r4, &c4, NULL, NULL);
        check(rc == ABK_OK && c4.npts == 6 && c4.pd_count == 0 && c4.last_p1 > 0.1,
              "restart at the PD record (ISW = 1): %d points, %d PD, lambda -> %.3f", c4.npts,
              c4.pd_count, c4.last_p1);
    }
    /* branch switching: the doubled orbit */
    abk_settings s2 = s;
    s2.isw = -1;
    s2.ntst = 40;   /* the doubled orbit winds twice */
    s2.nmx = 15;
    s2.ds = 0.02;
    s2.start_labelled = 0;
    s2.start_type = 7;
    collect c2;
    memset(&c2, 0, sizeof c2);
    pd_chk h;
    memset(&h, 0, sizeof h);
    c2.each = pd2_each;
    c2.each_ctx = &h;
    abk_solution r = srec_solution(&c.keep);
    rc = solve(&s2, &r, &c2, NULL, NULL);
    check(rc == ABK_OK && c2.npts == 15 && h.n == 14 && h.max_amp_err < 1e-8 && h.max_T_err < 1e-8 &&
              c2.last_p1 > 0.05,
          "PD switch (ISW=-1): period-doubled orbits a^2+b^2 = lambda to %.1e, period 4 pi to %.1e, "
          "lambda -> %.4f, %d stable", h.max_amp_err, h.max_T_err, c2.last_p1, c2.stable_count);
    srec_free(&c.keep);
}

typedef struct { double angle_err; int found; } tr_chk;
static void tr_each(void *ctx, const abk_point *p)
{
    tr_chk *h = ctx;
    if (p->itp % 10 == 8) {
        h->found++;
        const double want = remainder(2 * M_PI * 0.3, 2 * M_PI);
        h->angle_err = fabs(fabs(p->par[11]) - fabs(want));
    }
}

static void run_tr(void)
{
    collect c;
    memset(&c, 0, sizeof c);
    tr_chk h = {0, 0};
    c.each = tr_each;
    c.each_ctx = &h;
    abk_settings s;
    double ltr;
    int rc = run_cycle_model(&s, 5, 25, &c, 8, &ltr);
    check(rc == ABK_OK && c.tr_count == 1 && fabs(ltr) < 1e-6 && c.pd_count + c.bp_count + c.lp_count == 0 &&
              h.angle_err < 1e-6,
          "TR model: one TR at lambda = %.3e (exact 0), PAR(12) = torus angle to %.1e; status %d", ltr,
          h.angle_err, rc);
}

static void run_bp(void)
{
    collect c;
    memset(&c, 0, sizeof c);
    abk_settings s;
    double lbp;
    int rc = run_cycle_model(&s, 3, 25, &c, 6, &lbp);
    check(rc == ABK_OK && c.bp_count == 1 && fabs(lbp) < 1e-6 && c.pd_count + c.tr_count + c.lp_count == 0,
          "BP model (pitchfork of cycles): one BP at lambda = %.3e (exact 0), no other bifurcation; "
          "status %d", lbp, rc);
    check(c.stable_count > 0 && c.unstable_count > 0,
          "BP model: stable before, unstable after (%d stable, %d unstable points)", c.stable_count,
          c.unstable_count);
}

/* ------------------------------------------------------------ benchmark */

static void run_bench(void)
{
    const int ntsts[5] = {25, 50, 100, 200, 400};
    double per[5];
    printf("   NTST   steps   seconds   ms/step\n");
    for (int k = 0; k < 5; k++) {
        abk_settings s;
        periodic_settings(&s, 4);
        s.ntst = ntsts[k];
        s.nmx = 40;
        s.ds = 0.02;
        s.dsmax = 0.02;
        s.iad = 3;
        s.rl1 = 10.0;
        collect c;
        memset(&c, 0, sizeof c);
        double secs = 0;
        solve(&s, NULL, &c, &secs, NULL);
        per[k] = secs / (c.npts > 1 ? c.npts - 1 : 1);
        printf("   %4d   %5d   %7.3f   %7.3f\n", ntsts[k], c.npts, secs, 1e3 * per[k]);
    }
    /* printed only: timing is for make bench, never a check */
    printf("   cost per step NTST 400 / NTST 25 = %.1f\n", per[4] / per[0]);
}

/* ------------------------------------------------------------ ab, lor */

/* AUTO-07p's own runs: $ABK_GOLDEN_DIR, else the checkout's tests/data/auto07p
 * (run_bvp.sh compiles that path in as ABK_GOLDEN_DIR). */
#ifndef ABK_GOLDEN_DIR
#define ABK_GOLDEN_DIR "tests/data/auto07p"
#endif
static const char *golden_dir(void)
{
    const char *d = getenv("ABK_GOLDEN_DIR");
    return d && *d ? d : ABK_GOLDEN_DIR;
}

static void run_ab(int ntst)
{
    char path[512];
    snprintf(path, sizeof path, "%s/ab/s.ab.1", golden_dir());
    srec hb;
    if (read_s(path, 4, &hb) != 0) { check(0, "read HB label 4 of %s", path); return; }
    abk_solution st = srec_solution(&hb);
    abk_settings s;
    periodic_settings(&s, 2);   /* c.ab.2 */
    s.ntst = ntst;
    s.ncol = 4;
    s.iad = 3;
    s.isp = 2;
    s.nmx = 150;
    s.rl0 = 0.0;
    s.rl1 = 0.15;
    s.a0 = 0.0;
    s.a1 = 100.0;
    s.npr = 50;
    s.itmx = 8;
    s.itnw = 5;
    s.nwtn = 3;
    s.epsl = 1e-6;
    s.epsu = 1e-6;
    s.epss = 1e-4;
    s.ds = 0.01 * (1 + 1e-7);
    s.dsmin = 0.005;
    s.dsmax = 0.5;
    s.iads = 1;
    s.npar = 12;
    s.lab0 = 5;
    s.ibr = 4;
    s.start_type = 3;
    s.start_labelled = 0;
    collect c;
    memset(&c, 0, sizeof c);
    c.verbose = 1;
    double secs = 0;
    int rc = solve(&s, &st, &c, &secs, NULL);
    double lp = NAN, lpT = NAN;
    for (int i = 0; i < c.nlabs; i++)
        if (c.lab_itp[i] == 5 && isnan(lp)) { lp = c.lab_p1[i]; lpT = c.lab_T[i]; }
    printf("   ab NTST %d: status %d, %d points in %.3f s, last p1 %.10f, max period %.2f, LPs %d, BPs %d, "
           "PDs %d, TRs %d\n", ntst, rc, c.npts, secs, c.last_p1, c.max_T, c.lp_count, c.bp_count,
           c.pd_count, c.tr_count);
    if (ntst == 20) {
        /* truth: the mesh-converged fold p1 = 0.10550707004 (AUTO at NTST = 100, golden
         * b.ab.2n100, known to 1e-9).  At NTST 20 the fold lies on a stretch where p1 moves
         * by < 3e-6 over periods 22-30, so where the steps locate it moves p1: 1.2e-6 with
         * this harness's steps (2e-8 through the Python runner); bound 2x that */
        check(fabs(lp / 0.10550707004 - 1) < 2.5e-6,
              "ab c.ab.2 (NTST 20): LP of cycles at p1 = %.11f (converged 0.10550707004, rel. %.1e <= 2.5e-6), "
              "period %.3f", lp, fabs(lp / 0.10550707004 - 1), lpT);
    } else {
        check(c.max_T > 1000 && fabs(c.last_p1 / 0.10550707004 - 1) < 1e-8,
              "ab c.ab.2 (NTST %d): climbs to period %.1f at p1 = %.11f (homoclinic limit 0.10550707004, "
              "rel 1e-8)", ntst, c.max_T, c.last_p1);
    }
    check(c.unstable_count == 0 && c.bp_count == 0 && c.pd_count == 0 && c.tr_count == 0,
          "ab (NTST %d): all %d orbits stable (supercritical Hopf), no BP/PD/TR", ntst, c.stable_count);
    srec_free(&hb);
}

static void run_lor(void)
{
    char path[512];
    snprintf(path, sizeof path, "%s/lor/s.lor.1", golden_dir());
    srec hb;
    if (read_s(path, 3, &hb) != 0) { check(0, "read HB label 3 of %s", path); return; }
    abk_solution st = srec_solution(&hb);
    abk_settings s;
    periodic_settings(&s, 3);   /* c.lor.2 */
    s.nmx = 200;
    s.rl0 = 10.0;
    s.rl1 = 30.0;
    s.a0 = 0.0;
    s.a1 = 1000.0;
    s.npr = 50;
    s.itmx = 8;
    s.itnw = 7;
    s.nwtn = 3;
    s.epsl = 1e-7;
    s.epsu = 1e-7;
    s.epss = 1e-5;
    s.ds = 0.1 * (1 + 1e-7);
    s.dsmin = 0.001;
    s.dsmax = 0.5;
    s.npar = 12;
    s.nuzstop = 1;
    s.uzstop[0].index = 11;
    s.uzstop[0].value = 40.0;
    s.lab0 = 4;
    s.ibr = 3;
    s.start_type = 3;
    s.start_labelled = 0;
    collect c;
    memset(&c, 0, sizeof c);
    c.verbose = 1;
    double secs = 0;
    int rc = solve(&s, &st, &c, &secs, NULL);
    double r40 = NAN, T40 = NAN;
    for (int i = 0; i < c.nlabs; i++)
        if (c.lab_itp[i] == -4) { r40 = c.lab_p1[i]; T40 = c.lab_T[i]; }
    printf("   lor: status %d, %d points in %.3f s, LPs %d BPs %d PDs %d TRs %d\n", rc, c.npts, secs,
           c.lp_count, c.bp_count, c.pd_count, c.tr_count);
    /* truth: r of the mesh-converged period-40 orbit, 13.926557408 (stock AUTO at NTST 400
     * and 200, EPSS 1e-9); NTST = 20 leaves ours 7.4e-7 below it; PERIOD to 1e-11 */
    check(rc == ABK_OK && fabs(r40 / 13.926557408 - 1) < 7.5e-6 && fabs(T40 - 40) < 4e-10 &&
              c.lab_itp[c.nlabs - 1] == -4,
          "lor c.lor.2: UZSTOP PERIOD = %.11f at r = %.10f (converged 13.926557408, rel %.1e <= 7.5e-6)",
          T40, r40, fabs(r40 / 13.926557408 - 1));
    srec_free(&hb);
}

int main(int argc, char **argv)
{
    const char *what = argc > 1 ? argv[1] : "selftest";
    setvbuf(stdout, NULL, _IOLBF, 0);
    if (!strcmp(what, "selftest")) selftest();
    else if (!strcmp(what, "hopf")) run_hopf();
    else if (!strcmp(what, "errors")) run_errors();
    else if (!strcmp(what, "pd")) run_pd();
    else if (!strcmp(what, "tr")) run_tr();
    else if (!strcmp(what, "bp")) run_bp();
    else if (!strcmp(what, "bench")) run_bench();
    else if (!strcmp(what, "ab")) run_ab(argc > 2 ? atoi(argv[2]) : 20);
    else if (!strcmp(what, "lor")) run_lor();
    else {
        printf("unknown test %s\n", what);
        return 2;
    }
    printf("%s: %s\n", what, g_fail ? "FAILED" : "all checks passed");
    return g_fail ? 1 : 0;
}
