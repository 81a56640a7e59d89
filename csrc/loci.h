/*
 * loci.h -- two-parameter continuation of equilibrium bifurcations (IPS = 1,
 * ISW = 2): fold curves and Hopf curves, their codimension-2 points, and
 * the first Lyapunov coefficient (lyapunov.c), which one-parameter runs use
 * at their Hopf points too.
 *
 * Unknowns x (N = m + 1 entries), stored as AUTO stores the extended state:
 *   fold:  u (n), v (n), p2              m = 2n + 1, then p1
 *   Hopf:  u (n), v (n), kappa, p2       m = 2n + 2, then p1
 * Equations (m of them), after the standard extended systems (Kuznetsov,
 * Elements of Applied Bifurcation Theory, sec. 10.2; Govaerts 2000):
 *   fold:  F(u, p) = 0,  A v = 0,                 <c1, v> = 1
 *   Hopf:  F(u, p) = 0,  (A^2 + kappa I) v = 0,   <c1, v> = 1, <c2, v> = 0
 * with A = F_u.  kappa = omega^2 on a Hopf curve; it passes through 0 at a
 * Bogdanov-Takens point and the same equations continue as a neutral
 * saddle curve (kappa < 0), so BT is a regular zero of kappa.  c1, c2 are
 * refreshed from the current v at every accepted point, so the
 * normalisation never degenerates.
 */
#ifndef ABK_LOCI_H
#define ABK_LOCI_H

#include "internal.h"

#include <math.h>

enum { LOC_FOLD = 2, LOC_HOPF = 3 };

/* codimension-2 test functions */
enum { TF_BT = 0, TF_CP, TF_ZH, TF_GH, TF_HH, TF_N };

typedef struct {
    double *x;        /* [N] */
    double *dir;      /* [N] unit tangent (weighted norm) */
    double *par;      /* [np] PAR after pvls */
    double *ev_re, *ev_im;   /* [n] eigenvalues of F_u, decreasing real part */
    double *uz;       /* [nuz] */
    double *w;        /* [n] left null vector (fold curves), continuous along the curve */
    double tf[TF_N];  /* test functions, NAN where not defined */
    double l1;        /* first Lyapunov coefficient (Hopf curves, kappa > 0), else NAN */
    double measure;
    int niter;
    double t;         /* chord parameter during location */
    void *block;
} loc_pt;

typedef struct loc_ws {
    int kind, n, m, N, np, ip1, ip2, nuz;
    double *wt;                  /* [N] arclength weights */
    double *c1, *c2;             /* [n] normalisation vectors */
    double *J;                   /* N x N, column-major */
    int *ipiv;                   /* N (and n) */
    double *r, *rp, *rm, *xw;    /* [N] scratch */
    double *f, *dfdu, *dfdp, *parw;
    double *A, *M;               /* n x n */
    double *tmp;                 /* 8n scratch */
    double *evA, *evwork;
    int evlwork;
    double *sec;                 /* [N] secant predictor */
    int have_sec;
    loc_pt cur, B, la, lb, lt, ev[TF_N + 2 * ABK_MAXLIST];
    int on[TF_N];
    abk_point out;
    int icp2[2];
    double rldot2[2];
    double tzero;
    int ibr_done;
} loc_ws;

/* lyapunov.c ------------------------------------------------------------- */
/* First Lyapunov coefficient at a Hopf point (u, par) with frequency omega,
 * in Kuznetsov's normalisation (<q, q> = 1, <p, q> = 1):
 *   l1 = Re[<p, C(q,q,qb)> - 2 <p, B(q, A^-1 B(q,qb))> + <p, B(qb, (2 i omega - A)^-1 B(q,q))>] / (2 omega)
 * B, C from central differences of F along the needed directions.
 * Negative: supercritical.  *l1 = NAN when omega <= 0 or A is singular. */
int abk_lyapunov1(abk_work *w, const double *u, const double *par, double omega, double *l1);

/* B(x, x) = d^2 F(u)[x, x] by central differences (exact for quadratics). */
int abk_quadform(abk_work *w, const double *u, const double *par, const double *x, double *out);

/* cont_loci.c ---------------------------------------------------------------- */
int abk_loci_solve(abk_work *w);   /* IPS = 0/1, ISW = 2 (and 3: BP curves) */

/* cont_bploci.c, bploci_system.c (bploci.h) ------------------------------------ */
int abk_bploci_solve(abk_work *w);   /* BP curves: ISW = 2 / 3 from a BP (or a BP-curve point) */

/* curve_tools.c: shared by the dense curve drivers (cont_loci.c, cont_bploci.c) ------ */
#define ABK_CURVE_SINGULAR (-101)   /* abk_curve_correct: the extended Jacobian is singular */
#define ABK_CURVE_NONFINITE (-102)  /* abk_curve_correct: the corrected point is not finite */
/* One pseudo-arclength Newton correction of a dense extended system of N unknowns:
 * J holds rows 0 .. N-2 of the Jacobian at x (column-major, ld N), r the residual
 * there; the last row is <x - xa, d>_W = sigma.  x is corrected in place.  Returns 1
 * converged (|dx| <= EPSL (1 + |x|) over the unknowns from ipar on, EPSU below), 0 not
 * yet, or ABK_CURVE_SINGULAR (x untouched) / ABK_CURVE_NONFINITE. */
int abk_curve_correct(const abk_settings *s, int N, double *J, int *ipiv, double *r,
                      const double *wt, const double *d, const double *xa, double sigma,
                      double *x, int ipar);
/* The zero of an event function on the chord between two converged points a (t = 0)
 * and b (t = 1), bracketed (abk_bracket): solve converges the point at t from the
 * bracket's ends into its last argument (0, noconv, or < 0 for an error that ends
 * the run), value is the event function, copy copies a driver's point; la, lb, lt
 * are scratch points.  *found: 1 located, 2 best effort, 0 none. */
typedef struct {
    void *ctx;
    int (*solve)(void *ctx, double t, const void *la, double ta, const void *lb, double tb,
                 void *lt);
    double (*value)(void *ctx, const void *p);
    void (*copy)(void *ctx, void *dst, const void *src);
    int noconv;
    void *la, *lb, *lt;
} abk_chord_locator;
int abk_curve_locate(const abk_settings *s, const abk_chord_locator *L, const void *a,
                     const void *b, void *out, int *found);

/* dR/dx (m x N) by central differences into rows 0 .. m-1 of J (ld N); xw, rp, rm
 * scratch of N, m, m.  res(ctx, x, r): the residual R(x) (ABK_OK or an error). */
typedef int (*abk_curve_residual)(void *ctx, const double *x, double *r);
int abk_curve_fd_jacobian(int m, int N, const double *x, double *xw, double *rp, double *rm,
                          double *J, abk_curve_residual res, void *ctx);
/* The abk_point of a converged curve point (one t point, extended state x, its
 * eigenvalues, the test functions NaN): the driver sets its own test functions and
 * locus, then calls abk_emit. */
typedef struct {
    int itp, new_branch, ndim, np, nfpr, nev, niter;
    const double *x, *t, *par, *rldot, *dir, *ev_re, *ev_im;
    const int *icp;
    double measure, ds;
} abk_curve_out;
void abk_curve_point(abk_work *w, const abk_curve_out *o, abk_point *q);

/* One continuation step with AUTO's retries: try_step(ctx, ds) predicts along the
 * tangent and corrects (0 converged, > 0 not converged, < 0 an error that ends the run);
 * on failure ds is halved down to DSMIN ("Retrying step").  Returns 1 with the step
 * taken (*ds its size), 0 when even DSMIN fails (MX: noted, w->any_mx set), or the error. */
typedef int (*abk_curve_try)(void *ctx, double ds);
int abk_curve_step(abk_work *w, double *ds, abk_curve_try try_step, void *ctx);

/* An event function changes sign from a to b (both finite). */
static inline int abk_curve_sign_change(double a, double b)
{
    return isfinite(a) && isfinite(b) && (a > 0) != (b > 0);
}
/* On the first step of a run: a UZ function whose start value a is no more than 0.1 % of
 * its change over the step vanishes at the start (a UZR / UZSTOP value equal to the start
 * value of its parameter).  That zero is the start's own: the re-corrected start sits a
 * roundoff away from it, on either side, and AUTO, whose start value is the exact 0, does
 * not label it (a UZSTOP there would end the curve at once). */
static inline int abk_curve_start_zero(double a, double b)
{
    return fabs(a) <= 1e-3 * fabs(b - a);
}
/* PAR(ICP(1)) = p and the measure within RL0..RL1 and A0..A1. */
int abk_curve_in_window(const abk_settings *s, double p, double measure);
/* Of the events located on one step (t[j]: their place on the chord, kinds[j] < 0:
 * taken or dropped), the next to emit: the nearest the step's start; its kind into
 * *kind, and marked taken.  -1 when none is left.  So the events go out in their
 * order along the branch. */
int abk_curve_next_event(int nloc, int *kinds, const double *t, int *kind);
/* After an event is emitted: does the run end there (its UZ entry uz >= 0 is a UZSTOP
 * one, or a STOP entry was met)? */
int abk_curve_stops_at(const abk_work *w, int uz);
/* A curve's first direction: the null vector of the m x N rows of J (ld N) by SVD,
 * into d (N), oriented so that its component ip (the principal parameter) grows, or
 * its largest one when that component vanishes.  ABK_OK, or a failure set on w. */
int abk_curve_null_direction(abk_work *w, int m, int N, const double *J, int ip, double *d);

#endif
