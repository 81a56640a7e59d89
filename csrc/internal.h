/*
 * internal.h -- what the kernel's translation units share.  Not installed,
 * not seen by Python.  The run state lives in one abk_work; nothing is
 * global, so two runs in one process never interfere.
 *
 * Ownership: work.c (setup/solve/cleanup, dispatch on IPS, user-call
 * wrappers, messages, emission, labels, SP/STOP/UZR bookkeeping) is shared by
 * the algebraic driver (cont_ae.c) and the periodic driver (cont_bvp.c).
 */
#ifndef ABK_INTERNAL_H
#define ABK_INTERNAL_H

#include "abk.h"
#include <stddef.h>

#define ABK_NPARX 36       /* AUTO's NPARX: par arrays are at least this long */
#define ABK_MAXTYPES 10    /* type bases 0..9 tracked for SP/STOP counts */

struct abk_work {
    abk_problem prob;
    abk_settings s;
    abk_callbacks cb;
    abk_info info;

    /* deep copy of the starting solution (NULL: use stpnt) */
    abk_solution *start;
    double *start_store;   /* backing storage for start arrays */
    int *start_istore;

    int npar_alloc;        /* length of every par array = max(npar, ABK_NPARX) */

    /* run bookkeeping shared by both drivers */
    int ibr;               /* current branch number */
    int next_ibr;          /* branch number for the next switched branch */
    int ntot;              /* point counter on the current branch */
    int lab;               /* last label used */
    int type_count[ABK_MAXTYPES];  /* how many of each base type were labelled */
    int npoints_total;
    int stop_requested;    /* set when a STOP/UZSTOP/SP-stop condition fired */

    /* scratch for finite-difference Jacobians */
    double *fd_f0, *fd_f1, *fd_u, *fd_par;
    int fd_n;

    /* appended by the AE kernel (work.c / events.c / cont_ae.c) */
    struct abk_ae_ws *ae;  /* algebraic-continuation workspace (cont_ae.c), NULL for IPS=2 */
    int uz_count;          /* UZ labels so far (type -4 has no slot in type_count) */
    int nbranches;         /* branch sections started */
    int any_mx;            /* some branch ended in MX */
    double *fd_dummy;      /* ndim x max(ndim, npar_alloc): arrays handed to func when the caller has none */

    /* appended for the kernel's file output (output.c) */
    struct abk_out *out;   /* open b./s./d. files, NULL when cb.output is NULL */

    double setup_seconds;  /* abk_setup's wall time, counted in info.solve_seconds */
};

/* ---- messages and errors -------------------------------------------- */
void abk_msg(abk_work *w, int level, const char *fmt, ...);
/* Record an error: sets info.status and info.message, returns status. */
int abk_fail(abk_work *w, int status, const char *fmt, ...);

/* ---- user routine wrappers: finite checks, FD Jacobians (JAC=0) ------ */
/* f = F(u, par); if ijac >= 1 also dfdu [ndim x ndim] column-major,
 * if ijac >= 2 also dfdp [ndim x npar_alloc] column-major (all columns).
 * Uses the user's derivatives when settings.jac asks for them, otherwise
 * central/forward differences.  Returns ABK_OK, ABK_ERR_NONFINITE or
 * ABK_ERR_USER (with info.message set). */
int abk_call_func(abk_work *w, const double *u, const double *par, int ijac,
                  double *f, double *dfdu, double *dfdp);
int abk_call_stpnt(abk_work *w, double t, double *u, double *par);
int abk_call_pvls(abk_work *w, const double *u, double *par);

/* ---- labels, SP / STOP / UZR ----------------------------------------- */
/* Is detection of this base type active (ILP for LP, ISP for BP/HB/..., SP list)? */
int abk_detect_enabled(const abk_work *w, int type_base);
/* Allocate the next label for a point of type itp; counts it for SP/STOP;
 * sets stop_requested when a STOP/SP entry says to stop at this occurrence. */
int abk_new_label(abk_work *w, int itp);
/* UZR/UZSTOP test functions: value i is PAR(index_i) - value_i.
 * n returned in *n; vals must hold ABK_MAXLIST*2 entries. */
void abk_uz_eval(const abk_work *w, const double *par, double *vals, int *n);
/* 1 if the i-th UZ entry (as numbered by abk_uz_eval) stops the run. */
int abk_uz_stops(const abk_work *w, int i);
/* The 0-based parameter index of the i-th UZ entry (as numbered by abk_uz_eval), or -1. */
int abk_uz_param(const abk_work *w, int i);

/* ---- emission -------------------------------------------------------- */
/* Fill in ibr/ntot bookkeeping fields and hand the point to the callback.
 * Returns ABK_OK or ABK_ERR_USER if the callback asked to abort. */
int abk_emit(abk_work *w, abk_point *p);

/* ---- drivers ---------------------------------------------------------- */
int abk_ae_solve(abk_work *w);    /* IPS = 0, 1 (cont_ae.c) */
int abk_bvp_solve(abk_work *w);   /* IPS = 2 (cont_bvp.c) */

/* ---- the current-solution context that getp() reads ------------------ */
typedef struct {
    int ndim, ntst, ncol, ntpl;
    const double *t, *u, *udot;   /* as in abk_point */
    double measure;
} abk_getp_ctx;
/* getp() in the user interface has no context argument; the kernel sets a
 * thread-local pointer around pvls calls. */
void abk_set_getp_ctx(const abk_getp_ctx *ctx);
/* pvls at an equilibrium point (one time point t), with getp() reading that point:
 * the one call of the algebraic branches and of the fold/Hopf curves. */
int abk_call_pvls_equilibrium(abk_work *w, int ndim, const double *t, const double *u,
                              const double *udot, double measure, double *par);

/* ---- appended by the AE kernel ---------------------------------------- */
/* abk_call_func with dfdp restricted to the listed 0-based parameter
 * columns (cols[0..ncols-1]); with finite differences only those columns
 * are computed, the other columns of dfdp are unspecified.  dfdp is still
 * ndim x npar_alloc.  abk_call_func(...) == all columns. */
int abk_call_func_cols(abk_work *w, const double *u, const double *par, int ijac,
                       double *f, double *dfdu, double *dfdp, int ncols, const int *cols);

/* AE workspace: allocated once by abk_setup for IPS 0/1, freed by abk_cleanup. */
int abk_ae_alloc(abk_work *w);
void abk_ae_free(abk_work *w);

/* Step-size adaptation from the Newton iteration count (stepctl.c), as
 * AUTO-07p does it: nit <= 1 doubles, nit = 2 multiplies by 1.5, nit = 3 by
 * 1.1 when ITNW >= 6, nit >= ITNW halves, otherwise keeps; the result keeps
 * the sign of ds and is clamped to [DSMIN, DSMAX] in magnitude. */
double abk_adapt_ds(const abk_settings *s, double ds, int nit);
/* |ds| clamped to [DSMIN, DSMAX], sign kept. */
double abk_clamp_ds(const abk_settings *s, double ds);

/* A bracketing root finder (Anderson-Bjorck regula falsi) on t in
 * [a, b] with f(a) f(b) < 0; the caller evaluates f at abk_bracket_next()
 * and reports it with abk_bracket_update().  Used for special-point
 * location (LP/BP/HB/UZ, and whatever the periodic driver wants). */
typedef struct { double a, fa, b, fb; int side; } abk_bracket;
void abk_bracket_init(abk_bracket *br, double a, double fa, double b, double fb);
double abk_bracket_next(const abk_bracket *br);
void abk_bracket_update(abk_bracket *br, double t, double ft);

#endif
