/*
 * abk.h -- public API of the bundled AUTO-style continuation kernel.
 *
 * Shape (after OSQP): a settings struct with defaults, setup / solve /
 * cleanup, integer exit flags, no globals, no printing except through the
 * message callback, never exit() or abort().
 *
 *   abk_settings s;  abk_default_settings(&s);  ... fill from a constants file ...
 *   abk_work *w = NULL;
 *   int rc = abk_setup(&w, &problem, &s, start_or_NULL, &callbacks);
 *   if (rc == ABK_OK) rc = abk_solve(w);
 *   abk_info info = *abk_get_info(w);   (valid whatever rc is)
 *   abk_cleanup(w);
 *
 * Every computed point is handed to callbacks.point as it is accepted, so a
 * caller that writes files as points arrive keeps everything computed before
 * a failure.  Python parses constants files; the kernel receives the
 * *effective* constants (AUTO's INIT adjustments already applied by the
 * caller: DS*(1+1e-7), effective NPAR, THL {11:0} for IPS=2, ...).
 *
 * Indexing follows AUTO: parameter indices in icp/thl/uzr/... are 1-based
 * (PAR(1) is par[0]); state indices in thu are 1-based.
 */
#ifndef ABK_H
#define ABK_H

#include <stddef.h>

/* The kernel library is compiled with -fvisibility=hidden (build.py): only what this
 * header declares -- the abk_* API and getp() of auto_f2c.h, which user files call --
 * is exported, so a user function named like an internal one (ae_eval, ...) cannot
 * replace it, nor can the kernel's internals capture a user's symbol. */
#pragma GCC visibility push(default)

#define ABK_KERNEL_SIDE
#include "auto_f2c.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- exit flags ------------------------------------------------------ */
enum abk_status {
    ABK_OK = 0,              /* the run ended normally (EP, UZSTOP, STOP, NMX, ...) */
    ABK_MX = 1,              /* the run ended in MX: no convergence at DSMIN; points kept */
    ABK_ERR_SETTINGS = -1,   /* inconsistent or out-of-range settings; see info.message */
    ABK_ERR_NOMEM = -2,
    ABK_ERR_NONFINITE = -3,  /* NaN/Inf from a user routine; see info.message */
    ABK_ERR_START = -4,      /* no start: the starting point did not converge, is singular,
                                or the record is not a start for these constants */
    ABK_ERR_USER = -5,       /* a user routine returned non-zero, or a callback aborted */
    ABK_ERR_UNSUPPORTED = -6,/* IPS/ISW combination not implemented */
    ABK_ERR_LAPACK = -7,     /* a LAPACK routine reported failure */
    ABK_ERR_IO = -8          /* an output file could not be opened or written; see info.message */
};

/* ---- AUTO type codes (ITP base values) ------------------------------- */
enum abk_type {
    ABK_TY_NONE = 0, ABK_TY_BP = 1, ABK_TY_LP = 2, ABK_TY_HB = 3, ABK_TY_RG = 4,
    ABK_TY_UZ = -4, ABK_TY_LPC = 5, ABK_TY_BPC = 6, ABK_TY_PD = 7, ABK_TY_TR = 8,
    ABK_TY_EP = 9, ABK_TY_MX = -9
};

#define ABK_MAXLAB 9999 /* the widest label of AUTO's b./s. files */
#define ABK_MAXLIST 64 /* entries in ICP/THL/THU/UZR/UZSTOP/SP/STOP lists */

typedef struct { int index; double value; } abk_indexed; /* {i: v} dict entry */
typedef struct { int type; int count; } abk_spec;        /* SP/STOP entry: 'HB3' -> {3,3}, 'LP0' -> {2,0} */

/* ---- settings: AUTO constants, effective values ---------------------- */
typedef struct {
    int ndim, ips, ilp, isw, isp, iplt, nbc, nint;
    int ntst, ncol, iad;
    int nmx, npr, mxbf, iis, iid, itmx, itnw, nwtn, jac, iads;
    int npar;                 /* effective NPAR: length of PAR written/returned */
    double rl0, rl1, a0, a1;
    double epsl, epsu, epss;
    double ds, dsmin, dsmax;
    int nicp; int icp[ABK_MAXLIST];          /* 1-based parameter indices */
    int nthl; abk_indexed thl[ABK_MAXLIST];  /* parameter weights */
    int nthu; abk_indexed thu[ABK_MAXLIST];  /* state weights */
    int nuzr; abk_indexed uzr[ABK_MAXLIST];  /* negative index: stop there */
    int nuzstop; abk_indexed uzstop[ABK_MAXLIST];
    int nsp; abk_spec sp[ABK_MAXLIST];
    int nstop; abk_spec stop[ABK_MAXLIST];
    int ibr;        /* branch number of the first branch (caller applies NEWLAB rules) */
    int ibr_next;   /* branch number given to the next switched branch (max BR in restart + 1) */
    int lab0;       /* last label already used (labels continue from lab0 + 1) */
    int start_type; /* type of the restart point (TY override or its ITP); 0 for stpnt */
    int start_labelled; /* 1: label the first point (IRS=0 start), 0: write TY=0 LAB=0 */
} abk_settings;

void abk_default_settings(abk_settings *s);

/* ---- a starting solution (a restart record, already selected) -------- */
typedef struct {
    int itp;            /* ITP of the record (HB, BP, LP, ...) */
    int ibr, lab;
    int ntst, ncol;     /* 0, 0 for algebraic records */
    int ntpl;           /* number of t points (1 for AE) */
    int ndim;           /* values per t point in u/udot */
    const double *t;    /* [ntpl] */
    const double *u;    /* [ntpl][ndim], row-major */
    int npar; const double *par; /* PAR(1..npar), overrides already applied */
    int nfpr;           /* 0 when no direction is stored */
    const int *icp;     /* [nfpr] */
    const double *rldot;/* [nfpr] */
    const double *udot; /* [ntpl][ndim] or NULL */
} abk_solution;

/* ---- the problem: the user's routines ------------------------------- */
typedef struct {
    const user_function_list *user;
} abk_problem;

/* ---- what the kernel reports per accepted point --------------------- */
typedef struct {
    int ibr;            /* branch number (positive; the b. writer negates it for periodic) */
    int ntot;           /* point number on the branch, 1-based, unsigned */
    int stable;         /* 1 stable, 0 unstable, -1 not computed (IPS=0, first point from HB, ...) */
    int itp, lab;       /* AUTO type code (base + 10*ITPST) and label; 0, 0 on plain points */
    int new_branch;     /* 1 on the first point of a new branch section */
    int ips;
    int ndim;           /* values per t point */
    int ntst, ncol, ntpl;
    const double *t;    /* [ntpl] */
    const double *u;    /* [ntpl][ndim] row-major */
    int npar; const double *par;  /* after pvls */
    int nfpr; const int *icp;
    const double *rldot;          /* [nfpr], branch direction, parameter part */
    const double *udot;           /* [ntpl][ndim], branch direction, state part */
    double measure;     /* b. column 2 per IPLT (L2-norm by default) */
    const double *umax; /* [ndim]: U(i) for AE, MAX U(i) over the orbit for periodic */
    const double *umin; /* [ndim]: equal to umax for AE */
    /* stability data: eigenvalues (IPS=1) or Floquet multipliers (IPS=2) */
    int nev;
    const double *ev_re, *ev_im;  /* may be +-inf for overflowing multipliers */
    const double *ev_logabs;      /* log|mu| (multipliers) or NULL: always finite */
    int nins;           /* AUTO's "Stable:" count */
    /* diagnostics for d. */
    int niter;          /* Newton iterations used */
    double ds_next;     /* the step size to be tried next */
    double fn_lp, fn_bp, fn_hb;   /* test-function values (NAN when not evaluated) */
    double fn_pd, fn_tr;
    /* two-parameter loci (ISW = 2) and Hopf points: NAN when not evaluated */
    int locus;          /* 0 one-parameter branch, 1 BP curve, 2 fold curve, 3 Hopf curve */
    double fn_bt, fn_cp, fn_zh, fn_hh;  /* codimension-2 test functions */
    double l1;          /* first Lyapunov coefficient (Kuznetsov's normalisation) */
} abk_point;

/* Return 0 to continue; non-zero aborts the run with ABK_ERR_USER. */
typedef int (*abk_point_cb)(void *ctx, const abk_point *p);
/* Progress and notes ("Retrying step", "Possible special point", ...). level: 0 info, 1 note,
 * 2 warning.  The text carries no "NOTE:" tag: the d. writers add it to levels >= 1 (level 0
 * never reaches the d. file). */
typedef void (*abk_msg_cb)(void *ctx, int level, int ibr, int ntot, const char *msg);

/* ---- optional file output in the kernel (csrc/output.c) -------------
 * The caller decides WHAT goes into the b./s./d. files (header text, the
 * b. columns, the flags below, all from the same rules as its own writers);
 * the kernel only formats numbers and writes, as each point is accepted.
 * The files are opened by abk_setup (failure: ABK_ERR_IO with the path in
 * info.message), flushed at every labelled point and closed by abk_cleanup.
 * Strings and arrays are copied by abk_setup. */
enum abk_col_kind {      /* what one b./screen column holds */
    ABK_COL_PAR = 0,     /* PAR(index) (NaN when index > npar) */
    ABK_COL_MEASURE = 1, /* abk_point.measure (IPLT's choice) */
    ABK_COL_U = 2        /* umax[index - 1]: U(i) for AE, MAX U(i) for periodic */
};
#define ABK_MAXCOLS 64

typedef struct {
    const char *b_path, *s_path, *d_path;  /* NULL: that file is not written */
    const char *b_header;   /* full header of the first b. section, newline-terminated */
    const char *b_titles;   /* section repeat: "   0\n" + the column-title line + "\n" */
    const char *d_title;    /* the screen title line of d. blocks, newline-terminated */
    int ncols;              /* b./screen columns, at most ABK_MAXCOLS */
    int col_kind[ABK_MAXCOLS];  /* abk_col_kind */
    int col_index[ABK_MAXCOLS]; /* 1-based PAR / U index */
    int show_stability;     /* PT carries the stability sign (b. and d. rows) */
    int negate_br;          /* BR printed negative (periodic problems) */
    int ae;                 /* algebraic problem: s. t = 0, d. eigenvalue layout */
    int iis;                /* IIS: which labelled points store their direction in s. */
    int isw;                /* ISW written in s. headers */
    int npar;               /* effective NPAR: PAR values per s. record */
    int ndimu;              /* the user's NDIM (s. header field NDIMU) */
    int npari;              /* internal parameters after the user's NPAR (s. header NPARI):
                               2 / 1 on LPC / PD, TR curves of cycles, else 0 */
    char ty_names[199][4];  /* d. row TY letters of ITP -99..99 (index itp + 99), "" = blank */
} abk_output;

/* Which user routine is running (abk_callbacks.user_routine): a caller that
 * runs the kernel in a child process reads it from shared memory after a
 * crash, to name the routine that crashed. */
enum abk_routine {
    ABK_ROUTINE_NONE = 0,    /* the kernel itself (or no run) */
    ABK_ROUTINE_FUNC = 1,
    ABK_ROUTINE_STPNT = 2,
    ABK_ROUTINE_PVLS = 3
};

typedef struct {
    void *ctx;
    abk_point_cb point;
    abk_msg_cb message;
    const abk_output *output;   /* NULL: the kernel writes no files */
    int point_cb_labelled_only; /* 1: call `point` only for labelled points (lab > 0) */
    volatile int *user_routine; /* NULL, or set to the abk_routine being called (0 after it) */
} abk_callbacks;

typedef struct {
    int status;          /* the abk_status of the last solve */
    int npoints;         /* accepted points over all branches */
    int nlabels;
    int nbranches;
    double solve_seconds;   /* wall time of abk_setup + abk_solve (CLOCK_MONOTONIC), callbacks included */
    char message[512];   /* human-readable cause on error, or the end reason */
} abk_info;

typedef struct abk_work abk_work;

int abk_setup(abk_work **work, const abk_problem *prob, const abk_settings *settings,
              const abk_solution *start, const abk_callbacks *cb);
int abk_solve(abk_work *work);
const abk_info *abk_get_info(const abk_work *work);
void abk_cleanup(abk_work *work);

/* One point as a flat byte record (csrc/record.c: layout there), for a caller that
 * moves points to another process.  Returns the record's size in bytes; writes it to
 * buf only when it fits in cap (call with cap 0 to ask the size). */
#define ABK_RECORD_NARRAYS 11
size_t abk_point_record(const abk_point *p, void *buf, size_t cap);

/* A point callback (abk_callbacks.point, ctx = an abk_record_pipe) that writes every
 * point to fd as one frame: uint32 length of the rest, the tag byte, the record.
 * It ends the run (non-zero return) when *stop becomes non-zero (stopped = 1) or a
 * write fails (err = errno).  buf/cap: the caller's buffer; a bigger one is
 * allocated when a record needs it (heap), freed by abk_record_pipe_release. */
typedef struct {
    int fd;
    int tag;
    volatile int *stop;
    char *buf;
    size_t cap;
    char *heap;
    int stopped;
    int err;
} abk_record_pipe;
int abk_record_pipe_cb(void *ctx, const abk_point *p);
void abk_record_pipe_release(abk_record_pipe *rp);

/* Version string of the kernel. */
const char *abk_version(void);

#ifdef __cplusplus
}
#endif

#pragma GCC visibility pop
#endif /* ABK_H */
