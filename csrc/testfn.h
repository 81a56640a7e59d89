/*
 * testfn.h -- what the algebraic-continuation files (cont_ae.c, newton.c,
 * testfn.c) share: the per-point record, the AE workspace, the Newton
 * solver, point evaluation (tangent, test functions, eigenvalues) and
 * special-point location.
 *
 * Unknowns: x = (U(1..n), PAR(ICP(1))), n1 = n + 1 entries.  Directions are
 * unit vectors in the weighted norm |x|^2 = sum THU(i) u_i^2 + THL p^2, and
 * follow AUTO's convention: the step is x + ds * dir with a signed ds, so
 * the travel direction is sign(ds) * dir.
 */
#ifndef ABK_TESTFN_H
#define ABK_TESTFN_H

#include "internal.h"

#define AE_MAXDEPTH 8      /* bisection levels when a step hides several events */
#define AE_NOCONV 1        /* Newton did not converge (not an error) */

/* ae_newton modes */
enum { AE_PLANE = 0, AE_FIXP = 1, AE_SPHERE = 2 };

/* Event kinds for location. */
enum { AE_EV_LP = 0, AE_EV_BP = 1, AE_EV_HB = 2, AE_EV_UZ = 3 };

typedef struct {
    double *x;        /* [n1] */
    double *dir;      /* [n1] unit tangent (AUTO orientation) */
    double *par;      /* [np] PAR after pvls (and the Hopf period estimate) */
    double *ev_re, *ev_im;   /* [n] eigenvalues, decreasing real part (IPS = 1) */
    double *uz;       /* [nuz] UZR/UZSTOP functions */
    double f_lp;      /* p-component of the tangent */
    double f_bp;      /* det of [F_u F_p; border^T] (sign is what matters) */
    double f_hb;      /* real part of the complex pair nearest the imaginary axis */
    double omega;     /* its imaginary part (> 0) */
    int has_cpx;      /* a complex pair exists: f_hb, omega valid */
    int nunst;        /* eigenvalues with Re > tol (AUTO's count: the stability flag) */
    int nrob;         /* eigenvalues with Re > 1e-9 max(1, |lambda|max): the count the
                       * event analysis compares, blind to structural zeros */
    int nins;         /* AUTO's "Stable:" count: Re <= tol */
    int niter;        /* Newton iterations that produced the point */
    double t;         /* chord parameter in its location interval */
    double measure;
    void *block;      /* the one allocation behind the arrays */
} ae_pt;

typedef struct {
    ae_pt pt;
    int lab;
    int nunst_after;   /* unstable count just past the BP on its branch */
} ae_bp_entry;

struct abk_ae_ws {
    int n, n1, ip, np, nuz;
    int lp_on, bp_on, hb_on, ev_on;
    double *wt;                 /* [n1] arclength weights */
    /* linear algebra scratch */
    double *A;                  /* n1 x n1 */
    int *ipiv;                  /* n1 */
    double *rhs;                /* n1 */
    double *f, *dfdu, *dfdp;    /* n, n*n, n*np */
    double *evA, *evwork;
    int evlwork;
    double *svdA, *svds, *svdvt, *svdwork;
    int svdlwork;
    double *parw;               /* np */
    double *vtmp;               /* n1 */
    double *vrow;               /* n1: Newton's constraint row (sphere) */
    double *sec;                /* n1: secant of the last regular step (predictor) */
    int have_sec;
    /* point records */
    ae_pt cur;                  /* where the next step starts (geometry) */
    ae_pt eff;                  /* test-function data valid just after cur */
    ae_pt B;                    /* the new step point */
    ae_pt pre;                  /* AUTO's hidden first step */
    ae_pt last;                 /* the last located point emitted in this step */
    ae_pt mid[AE_MAXDEPTH + 1];
    ae_pt la, lb, lt;           /* locator bracket ends and trial */
    ae_pt *evs;                 /* located events of one interval */
    int *evs_kind, *evs_uzi;
    /* the Hopf pair being located (see ae_fval) */
    int refine_budget;          /* midpoints still allowed in this step */
    int hb_track;
    double hb_om0, hb_om1, hb_re0, hb_re1;
    int nevs_cap;
    /* branch points queued for automatic switching */
    ae_bp_entry *bpq;
    int nbpq, bpq_cap;
    /* the record handed to the callback */
    abk_point out;
    double tzero;
};

/* ---- points ------------------------------------------------------------ */
int ae_pt_alloc(struct abk_ae_ws *ws, ae_pt *p);
void ae_pt_free(ae_pt *p);
void ae_pt_copy(const struct abk_ae_ws *ws, ae_pt *dst, const ae_pt *src);

/* ---- newton.c ----------------------------------------------------------- */
/* F and dF/d(u, PAR(ICP(1))) at x; PAR taken from par_base with the
 * principal parameter replaced by x[n].  Results in ws->f, ws->dfdu and
 * column ip of ws->dfdp. */
int ae_jacobian(abk_work *w, struct abk_ae_ws *ws, const double *x, const double *par_base, int ijac);
/* Newton / chord on F = 0 plus <x - xa, d>_W = sigma (AE_PLANE), or
 * |x - xa|_W = |sigma| (AE_SPHERE, d unused), or F = 0 with the parameter
 * fixed (AE_FIXP).  x: predictor in, solution out.  Returns ABK_OK,
 * AE_NOCONV, or a negative error.  *singular is set when a Jacobian
 * factorisation found an exactly zero pivot. */
int ae_newton(abk_work *w, struct abk_ae_ws *ws, double *x, const double *par_base,
              const double *xa, const double *d, double sigma, int mode, int *nit, int *singular);

/* ---- testfn.c ----------------------------------------------------------- */
double ae_wdot(const struct abk_ae_ws *ws, const double *a, const double *b);
/* Evaluate everything at the converged p->x: tangent (oriented by border),
 * fold / BP / Hopf test functions, eigenvalues and counts, PAR after pvls
 * (p->par must hold the branch PAR on entry), UZ functions, measure. */
int ae_eval(abk_work *w, struct abk_ae_ws *ws, ae_pt *p, const double *border);
/* Null space of [F_u F_p] at x (SVD): the two right singular vectors of the
 * smallest singular values, as rows v1 (exact null direction) and v2. */
int ae_nullspace(abk_work *w, struct abk_ae_ws *ws, const double *x, const double *par_base,
                 double *v1, double *v2);
/* The null vector of [F_u F_p] at x for a start (v, n+1 entries, unit length, sign
 * arbitrary): ae_nullspace's v1, from a bordered LU for NDIM >= AE_NULL_LU_MIN. */
#define AE_NULL_LU_MIN 32
int ae_start_nullvector(abk_work *w, struct abk_ae_ws *ws, const double *x, const double *par_base,
                        double *v);
/* Count of eigenvalues with Re > tol excluding the critical one(s) of an
 * event kind (LP/BP: the real eigenvalue nearest 0; HB: the complex pair
 * nearest the axis). */
int ae_nunst_excluding(const struct abk_ae_ws *ws, const ae_pt *p, int kind);
/* The test-function value of an event kind (UZ: entry uzi).  For HB with
 * ws->hb_track set: the real part of the pair whose frequency is nearest
 * hb_om0 + t (hb_om1 - hb_om0), t the point's chord parameter. */
double ae_fval(const struct abk_ae_ws *ws, const ae_pt *p, int kind, int uzi);
/* Complex pairs of y matched to those of x (nearest eigenvalue) whose real
 * part changed sign: the number of Hopf crossings the pair structure shows.
 * The last crossing pair's frequencies / real parts go to ws->hb_om0/1,
 * hb_re0/1. */
int ae_cpx_crossings(struct abk_ae_ws *ws, const ae_pt *x, const ae_pt *y);
/* Point at chord fraction t between gx and y (predictor interpolated from
 * pa at ta and pb at tb); evaluated with border gx->dir. */
int ae_chord_point(abk_work *w, struct abk_ae_ws *ws, const ae_pt *gx, const ae_pt *y, double t,
                   const ae_pt *pa, double ta, const ae_pt *pb, double tb, ae_pt *out);
/* Locate the zero of an event kind's function between gx (geometry) / dx
 * (data: its sign and value on the side towards y) and y.  On success
 * *found = 1 and out holds the located point (out->t its chord parameter). */
int ae_locate(abk_work *w, struct abk_ae_ws *ws, const ae_pt *gx, const ae_pt *dx, const ae_pt *y,
              int kind, int uzi, ae_pt *out, int *found);

#endif
