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

#endif
