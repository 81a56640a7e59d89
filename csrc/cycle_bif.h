/*
 * cycle_bif.h -- the periodic-orbit (IPS = 2) solver's state, shared by
 * cont_bvp.c (the continuation driver) and cycle_bif.c (special points of
 * cycles: location, and branch switching at a BP of cycles).
 */
#ifndef ABK_CYCLE_BIF_H
#define ABK_CYCLE_BIF_H

#include "internal.h"
#include "collocation.h"
#include "condense.h"
#include "floquet.h"

#define BVP_NP 5                 /* room for free parameters: 2 on a periodic orbit, 3-5 on a locus */
#define BVP_SAFETY_STEPS 200000  /* NMX = 0 means unlimited: keep the loop bounded anyway */
#define BVP_EV_TOL 5e-2          /* |mu_1 - 1| beyond this: multipliers inaccurate (AUTO) */

enum { EV_LP = 0, EV_BP, EV_PD, EV_TR, EV_UZ0 };
#define BVP_MAXEV (EV_UZ0 + 2 * ABK_MAXLIST)

enum { ARC_STEP = 0, ARC_FIXP = 1 };   /* arclength row: pseudo-arclength / principal parameter fixed */

typedef struct {
    double *u;        /* ntpl x n */
    double *par;      /* npar_alloc */
    double *upold;    /* ntpl x n: T f(u) on the mesh (phase condition of steps from here) */
    double *tau;      /* nx: unit tangent (mesh part, then the free parameters) */
    double *ev_re, *ev_im, *ev_log;   /* n Floquet multipliers, sorted */
    int have_ev, nins, stable, ev_bad;
    double fn[BVP_MAXEV];
    int bp_sign;
    double bp_log;
    double tr_angle;
    int niter;
} bvp_pt;

typedef struct {
    abk_work *w;
    const abk_settings *s;
    int n, m, N, np, ntpl, nx, nr, nuz, npa;
    int ifree[BVP_NP];   /* 0-based indices of the free parameters */
    int icp_out[BVP_NP];
    int nfdc, fdcols[BVP_NP];   /* free parameters other than the period: FD/user dfdp columns */
    abk_colloc col;
    double *tm, *t, *wq, *thu, thl[BVP_NP];
    abk_bsys *S;
    abk_floquet_ws *fw;
    /* scratch */
    double *res, rbc_[64], rb[BVP_NP], *dx, *cscr, *f, *dfdu, *dfdp, *zero_rc;
    double *rbc;
    const double *cur_par;      /* parameters of the current rhs evaluations */
    int rhs_np;                 /* parameter columns the rhs evaluations fill (np, or 0) */
    double trace_int;           /* int_0^1 trace(T f_u) dt of the last Jacobian (Liouville) */
    /* points */
    bvp_pt cur, nxt, trial, keep;
    bvp_pt la, lb;      /* location: the iterates bracketing the zero */
    double loc_s;       /* arclength of the located point from the step's start */
    int loc_direct;     /* it was solved for directly (a UZ of a free parameter) */
    /* mesh adaption */
    double *tm2, *mscr, *ubuf, *tbuf;
    /* emission */
    double *pout, *umax, *umin;
    int isp;
    /* the event located at the current point: its far-side value stands in
     * for the (vanishing) value there at the next comparison */
    int far_ev, far_sign;
    double far_fn, far_log;
    /* the vertical-stretch test of folds of cycles (cont_bvp.c): the principal
     * parameter and the period at the last fold (or the branch start), and the
     * largest distance of the principal parameter from it since */
    double fold_p, fold_T, fold_dp;
    /* saved non-finite diagnosis */
    int nonfinite;
    char nf_msg[512];
    /* whether bvp_newton's last iteration refactored (its factors are X's) */
    int newton_fresh;
    /* ISW = 2: a locus of LPC / PD / TR (cont_cycloci.c); lk = 0 on a plain periodic branch */
    int lk;             /* ABK_TY_LPC, ABK_TY_PD or ABK_TY_TR */
    int nu;             /* the user's NDIM; n = 2 nu (LPC, PD) or 3 nu (TR) */
    int stage;          /* 1: generating the starting data (ISW = -2 in the files), 2: the curve */
    int ip_th, ip_nrm, ip_ang;   /* 0-based PAR slots of theta (LPC), the norm, the angle (TR) */
    double *cyw;        /* scratch of the extended right-hand side */
    abk_floquet_ws *cfw;  /* the multipliers of u on a locus (n = nu), and their scratch */
    double *cfs;
} bvp;

typedef struct {
    const double *u, *par, *tau;   /* base point and direction of the arclength row */
    double ds;
    int mode;                      /* ARC_STEP or ARC_FIXP */
    int fixl;                      /* ARC_FIXP: the free parameter (slot) held at par + ds */
} arc_t;

/* cont_bvp.c */
int bvp_newton(bvp *B, bvp_pt *X, const bvp_pt *base, const arc_t *arc, int *niter);
int bvp_analyse(bvp *B, bvp_pt *X, const arc_t *arc, int want_ev);
int bvp_analyse_newton(bvp *B, bvp_pt *X, const bvp_pt *base, const arc_t *arc, int want_ev);
void bvp_multipliers(bvp *B, bvp_pt *X);
double bvp_event_value(const bvp_pt *X, int ev, double bpref);
double bvp_bp_value(const bvp_pt *X, double ref);
double bvp_wdot(const bvp *B, const double *a, const double *b);
int bvp_wnormalize(const bvp *B, double *v);
int bvp_eval_upold(bvp *B, bvp_pt *X);
int bvp_user_error(bvp *B, int rc);
void bvp_pt_copy(const bvp *B, bvp_pt *d, const bvp_pt *s);
void bvp_take_solution(bvp *B, int rn, int rm, const double *rtm, const double *ru, double *u);
int bvp_record_direction(bvp *B, const abk_solution *st, int rn, int rm, const double *rtm,
                         double *tau);
double bvp_arclength(const bvp *B, const double *u, const double *par, const arc_t *arc);
void bvp_arclength_row(const bvp *B, const arc_t *arc, double *ra);
void bvp_periodic_bc(bvp *B);
int bvp_slot(const bvp *B, int idx);
int bvp_build(bvp *B, const double *u, const double *par, const double *ph_u,
              const double *ph_up, const arc_t *arc, int jac);

int bvp_record_mesh(bvp *B, const abk_solution *st, int *rn, int *rm, double **rtm);
/* emit X as an accepted point without stability data */
int bvp_emit_point(bvp *B, const bvp_pt *X, int itp, int lab, int new_branch, double ds_next);

/* cont_cycbp.c: ISW = 2, loci of BPs of cycles of a symmetric problem (stage 2) */
int bvp_cbp_setup(bvp *B, int ip2);
int bvp_cbp_rhs(bvp *B, const double *U, double *g, double *dgdu, double *dgdp);
int bvp_cbp_rows(bvp *B, const double *u, const double *par, const double *ph_u,
                 const double *ph_up, const arc_t *arc, int jac);
int bvp_cbp_narrow(bvp *B, const abk_solution *st, abk_solution *out, double **ubuf, double **dbuf);

/* cont_cycloci.c: ISW = 2, loci of folds (LPC), period doublings (PD) and tori (TR) of cycles */
int bvp_cyl_setup(bvp *B);
int bvp_cyl_rhs(bvp *B, const double *U, double *g, double *dgdu, double *dgdp);
int bvp_cyl_rows(bvp *B, const double *u, const double *par, const double *ph_u,
                 const double *ph_up, const arc_t *arc, int jac);
int bvp_cyl_start1(bvp *B);
int bvp_cyl_stage1(bvp *B);
void bvp_cyl_multipliers(bvp *B, bvp_pt *X);

/* cycle_bif.c */
/* Locate event ev between A (s = 0) and E (s = ds); *found = 1: B->trial, at B->loc_s. */
int bvp_locate(bvp *B, int ev, const bvp_pt *A, const bvp_pt *E, double ds, int *found);
/* The Newton iterations AUTO's last location solve takes (the step adaptation after it). */
int bvp_location_iterations(bvp *B, const bvp_pt *A, const bvp_pt *E, double ds_back, int *niter);
/* ISW = -1 at a BP of cycles: B->cur = the BP orbit, B->cur.tau = the crossing direction. */
int bvp_start_from_bpc(bvp *B, const abk_solution *st, int rn, int rm, const double *rtm);

#endif
